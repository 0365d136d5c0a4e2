"""Exit codes of the commands (0 done, 1 the run or a row failed, 2 refused input), and what a
successful `run` / `compare` writes: a report and figures that show what they claim."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from sil.cli import main
from sil.faults.matrix import ROWS
from sil.ports import free_loopback_ports

STEPS = 12


def _nothing_written(path: Path) -> bool:
    return not path.exists()


def _png_with_content(path: Path) -> None:
    image = mpimg.imread(path)
    assert image.shape[0] > 200 and image.shape[1] > 200, path
    assert float(np.std(image[..., :3])) > 0.01, f"{path} is blank"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "run"
    assert main(["run", "--steps", str(STEPS), "--out", str(out), "--no-progress"]) == 0
    return out


def test_run_exits_0_with_a_report_that_matches_its_metrics(run_dir: Path) -> None:
    metrics = json.loads((run_dir / "metrics.json").read_text())
    report = (run_dir / "report.md").read_text()
    assert metrics["exit"]["reason"] == "completed" and metrics["steps"] == STEPS
    assert f"{STEPS} steps; exit: **completed**" in report
    ey = metrics["tracking"]["world"]["ey_straight_max"]
    assert f"| ey_straight_max | {100 * ey:.2f} cm |" in report
    assert f"non-tracking commands: {metrics['timing']['failures']};" in report
    first = metrics["engagement"]["first_engaged_s"]
    assert f"ECU: engaged from {first:.2f} s, never left engaged." in report
    for name in ("trajectory.png", "errors.png", "angles.png", "inputs.png"):
        assert f"[{name}]({name})" in report
        _png_with_content(run_dir / name)


def test_run_timing_figures_are_what_they_say(run_dir: Path) -> None:
    timing = json.loads((run_dir / "metrics.json").read_text())["timing"]
    # The real-time factor is simulated time over wall time, both of this run.
    assert timing["wall_s"] > 0
    assert timing["realtime_factor"] == pytest.approx(STEPS * 0.1 / timing["wall_s"], rel=1e-9)
    assert timing["failures"] == 0  # a nominal run: every command a tracking one
    data = np.load(run_dir / "trajectory.npz")
    assert data["state"].shape == (STEPS, 6) and data["u"].shape == (STEPS, 3)
    solve = timing["solve_ms"]
    assert 0 < solve["median"] <= solve["p95"] <= solve["p99"] <= solve["max"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--steps", "0"], "steps"),
        (["--horizon", "0"], "N must be"),
        (["--noise", "-1", "0"], "noise"),
        (["--noise", "nan", "0"], "noise"),
        (["--noise", "0", "inf"], "noise"),
        (["--latency-steps", "-1"], "latency"),
    ],
)
def test_run_refuses_bad_input_with_exit_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture, args: list[str], message: str
) -> None:
    out = tmp_path / "refused"
    assert main(["run", *args, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert _nothing_written(out)


def test_run_refuses_a_missing_can_channel_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    args = ["--can-interface", "socketcan", "--can-channel", "tsilnone0", "--steps", "3"]
    assert main(["run", *args, "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "socketcan" in err.lower() and err.count("\n") == 1, err


def test_run_refuses_an_output_path_that_is_a_file(tmp_path: Path) -> None:
    target = tmp_path / "file"
    target.write_text("keep me")
    assert main(["run", "--steps", "3", "--out", str(target), "--no-progress"]) == 2
    assert target.read_text() == "keep me"


def test_compare_exits_0_with_table_figure_and_summary(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    assert main(["compare", "--steps", "8", "--out", str(out), "--no-progress"]) == 0
    summary = json.loads((out / "compare.json").read_text())
    table = (out / "compare.md").read_text()
    for model in ("tractor", "trailer"):
        assert summary[model]["exit"]["reason"] == "completed"
    ey = [summary[m]["tracking"]["world"]["ey_straight_max"] for m in ("tractor", "trailer")]
    assert f"| ey_straight_max | {100 * ey[0]:.1f} cm | {100 * ey[1]:.1f} cm |" in table
    _png_with_content(out / "compare.png")


def test_compare_refuses_bad_input_with_exit_2(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    assert main(["compare", "--steps", "0", "--out", str(out), "--no-progress"]) == 2
    assert _nothing_written(out)


def test_faults_exit_codes(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["faults", "--list", "--out", str(tmp_path / "l")]) == 0
    assert capsys.readouterr().out.split() == list(ROWS)
    assert main(["faults", "--only", "no-such-row", "--out", str(tmp_path / "u")]) == 2
    assert "unknown row" in capsys.readouterr().err and _nothing_written(tmp_path / "u")
    (tmp_path / "f").write_text("")
    assert main(["faults", "--only", "fmu-bad-parameter", "--out", str(tmp_path / "f")]) == 2
    out = tmp_path / "ok"
    assert main(["faults", "--only", "fmu-bad-parameter", "--out", str(out)]) == 0
    rows = json.loads((out / "faults.json").read_text())
    assert [r["passed"] for r in rows] == [True] and "L_f" in rows[0]["observed"]["error"]


def test_controller_refuses_bad_options_with_exit_2(capsys: pytest.CaptureFixture) -> None:
    assert main(["controller", "--horizon", "0"]) == 2
    assert "N must be" in capsys.readouterr().err
    assert main(["controller", "--router", "tcp/192.0.2.1:7447"]) == 2  # off loopback
    assert capsys.readouterr().err.count("\n") == 1


def test_plant_refuses_bad_options_with_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "plant"
    virtual = ["--can-interface", "virtual", "--out", str(out), "--no-progress"]
    assert main(["plant", "--router", "tcp/192.0.2.1:7447", *virtual]) == 2
    assert main(["plant", "--deadline", "-1", *virtual]) == 2
    assert main(["plant", "--steps", "0", *virtual]) == 2
    assert _nothing_written(out)
    capsys.readouterr()
    # No such CAN channel (a fresh network namespace has none): one clear line, exit 2.
    assert main(["plant", "--can-channel", "tsilnone0", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "socketcan" in err.lower() and err.count("\n") == 1, err


def test_controller_serves_until_sigterm_and_exits_0() -> None:
    cmd = [sys.executable, "-m", "sil.cli", "controller", "--solver", "baseline", "--horizon", "10"]
    proc = subprocess.Popen(
        [*cmd, "--listen", str(free_loopback_ports(1)[0])],
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        assert proc.stderr is not None
        started = time.monotonic()
        line = proc.stderr.readline()
        while line and "serving" not in line:
            line = proc.stderr.readline()
        assert "serving" in line, f"no 'serving' line after {time.monotonic() - started:.1f} s"
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
