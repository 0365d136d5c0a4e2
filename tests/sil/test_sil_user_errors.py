"""The runner and the commands as a user meets them when things go wrong (issue 13): a run that
went badly still writes everything with the error in `exit`; a run that never engaged is not
`completed`; one-line errors with rc 2 instead of tracebacks; SIGTERM behaves like Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import sil.runner
from sil.cli import main
from sil.runner import RunConfig, RunContext, RunHooks, run_sil

ROOT = Path(__file__).resolve().parents[2]


def test_any_metrics_error_still_writes_every_output(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def window_error(*args: object, **kwargs: object) -> dict:
        raise ValueError("nearest: some points have no path part within the window")

    monkeypatch.setattr(sil.runner, "compute_metrics", window_error)
    out = tmp_path / "run"
    assert main(["run", "--steps", "15", "--out", str(out), "--no-progress"]) == 1
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["exit"]["reason"].startswith("metrics_error: ValueError: nearest")
    assert metrics["link"]["commands_missing"] == 0  # the rest of the metrics is kept
    assert len((out / "trajectory.csv").read_text().splitlines()) == 16
    assert (out / "run.mcap").stat().st_size > 0


class GatewayGone(RunHooks):
    def on_start(self, context: RunContext) -> None:
        context.components.stop_gateway()  # no command ever reaches the ECU


def test_a_run_that_never_engaged_is_not_completed(tmp_path: Path) -> None:
    config = RunConfig(out=tmp_path / "run", steps=8, deadline_s=0.1, progress=False)
    result = run_sil(config, GatewayGone())
    assert result.exit_reason == "never_engaged"
    assert result.metrics["exit"]["ecu_state"] != "engaged"


def _listening_port() -> tuple[socket.socket, int]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    sock.listen()
    return sock, int(sock.getsockname()[1])


def test_controller_on_a_busy_port_is_a_one_line_error(
    capsys: pytest.CaptureFixture[str],
) -> None:
    sock, port = _listening_port()
    try:
        assert main(["controller", "--listen", str(port)]) == 2
    finally:
        sock.close()
    err = capsys.readouterr().err.strip()
    assert err.startswith("tractor-sil controller:") and "Address already in use" in err
    assert "\n" not in err and "Traceback" not in err


def test_plant_before_its_can_hub_is_a_one_line_error_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sock, port = _listening_port()
    sock.close()  # nobody listens there now: the hub is not up
    out = tmp_path / "plant-run"
    argv = ["plant", "--can-interface", "tcphub", "--can-channel", f"127.0.0.1:{port}"]
    assert main([*argv, "--steps", "5", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tractor-sil plant:") and "\n" not in err
    assert not out.exists()  # a refused command writes nothing


def test_auth_file_without_the_user_is_refused(tmp_path: Path, capsys) -> None:
    auth = tmp_path / "credentials.txt"
    auth.write_text("plant:secret\n")
    argv = ["controller", "--listen", "1", "--auth-file", str(auth)]
    assert main(argv) == 2
    assert "user 'controller' has no password" in capsys.readouterr().err


def test_sigterm_ends_a_run_like_ctrl_c_with_outputs_written(tmp_path: Path) -> None:
    out = tmp_path / "run"
    argv = [sys.executable, "-m", "sil.cli", "run", "--out", str(out), "--no-progress"]
    process = subprocess.Popen(
        argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env={**os.environ}
    )
    mcap = out / "run.mcap"
    deadline = time.monotonic() + 240.0
    # Steps are running once the MCAP grows (the whole scenario takes minutes).
    while not (mcap.exists() and mcap.stat().st_size > 200_000):
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "the run did not start"
        time.sleep(0.2)
    process.send_signal(signal.SIGTERM)
    stdout, stderr = process.communicate(timeout=120.0)
    assert process.returncode == 1, stderr.decode()[-2000:]
    assert b"Traceback" not in stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["exit"]["reason"] == "interrupted"
    assert (out / "trajectory.csv").exists() and (out / "report.md").exists()
    assert b'"reason": "interrupted"' in stdout
