"""Exit code 1 on real failures (docs/running.md, "Exit reasons"): a run that ended early, a fault
row that failed; for run, faults and plant. Everything written until then is kept, and metrics.json / faults.json say why.

The failure is the plant's own: a scenario whose plant allows a hitch angle of only 0.02 rad,
started 1 m off the path, so the FMU refuses a step (jackknife) within the first second."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from sil.cli import main
from sil.ports import free_loopback_ports

STEPS = 40
JACKKNIFE_SCENARIO = """\
name = "jackknife"
[path]
points = [[0, 0], [30, 0]]
crs = "local"
v_straight = 1.5
[start]
offset_m = 1.0
[plant]
parameters = { beta_max = 0.02 }
[controller]
reference = "time"  # it swings the trailer out joining the path: the jackknife comes early
"""


@pytest.fixture(scope="module")
def jackknife(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("scenario") / "jackknife.toml"
    path.write_text(JACKKNIFE_SCENARIO)
    return path


def test_run_exits_1_when_the_fmu_refuses_mid_run_and_keeps_its_outputs(
    tmp_path: Path, jackknife: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "run"
    args = ["run", "--scenario", str(jackknife), "--steps", str(STEPS), "--no-progress"]
    assert main([*args, "--out", str(out)]) == 1
    metrics = json.loads((out / "metrics.json").read_text())
    reason = metrics["exit"]["reason"]
    assert reason.startswith("fmu_error: fmi2DoStep failed") and "jackknife" in reason, reason
    steps = metrics["steps"]
    assert 0 < steps < STEPS  # ended early, at the refused step
    assert len((out / "trajectory.csv").read_text().splitlines()) == steps + 1  # + header
    for name in ("run.mcap", "can.log", "can.blf", "report.md"):
        assert (out / name).stat().st_size > 0, name
    assert "fmu_error" in (out / "report.md").read_text()
    assert json.loads(capsys.readouterr().out.splitlines()[-1])["exit"]["reason"] == reason


def test_faults_exits_1_when_a_row_fails_and_says_why(tmp_path: Path, jackknife: Path) -> None:
    """fmu-bad-input expects the FMU to refuse its NaN at step 25; on this plant the FMU refuses
    a jackknife before that, so the row fails for a reason faults.json shows."""
    out = tmp_path / "faults"
    args = ["faults", "--scenario", str(jackknife), "--only", "fmu-bad-input"]
    assert main([*args, "--out", str(out)]) == 1
    [row] = json.loads((out / "faults.json").read_text())
    assert row["passed"] is False
    assert "jackknife" in row["observed"]["run_exit"] and row["observed"]["steps_kept"] < 25
    assert row["observed"]["metrics_written"] is True


def _started(argv: list[str], ready: str, stream: str = "stderr") -> subprocess.Popen[str]:
    """A component process, returned once it printed its ready line (or failed if it exits)."""
    pipe = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE}
    process = subprocess.Popen(
        [sys.executable, *argv],
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        **{stream: pipe[stream]},
    )
    lines = []
    for line in getattr(process, stream):  # ends when the process exits
        lines.append(line)
        if ready in line:
            return process
    process.wait()
    raise AssertionError(f"{argv[2]} exited {process.returncode} before ready: {''.join(lines)}")


def test_plant_exits_1_when_its_fmu_refuses_mid_run(tmp_path: Path, jackknife: Path) -> None:
    """The three-process layout (docs/running.md): controller, gateway, plant on a tcphub bus."""
    plant_port, controller_port, gateway_port, hub_port = free_loopback_ports(4)
    channel = f"127.0.0.1:{hub_port}"
    scenario = ["--scenario", str(jackknife)]
    processes = []
    try:
        processes.append(
            _started(["-m", "can_tcp.hub", "--port", str(hub_port)], "ready", "stdout")
        )
        controller = ["-m", "sil.cli", "controller", "--listen", str(controller_port)]
        controller += ["--connect", str(plant_port), "--solver", "fast", *scenario]
        processes.append(_started(controller, "serving"))
        gateway = ["-m", "sil.cli", "gateway", "--listen", str(gateway_port)]
        gateway += ["--connect", str(plant_port), "--connect", str(controller_port)]
        gateway += ["--interface", "tcphub", "--channel", channel, "--clock", "lockstep"]
        processes.append(_started(gateway, "Ctrl-C to stop"))
        out = tmp_path / "plant"
        plant = ["plant", "--listen", str(plant_port), "--can-interface", "tcphub"]
        plant += ["--can-channel", channel, *scenario, "--steps", str(STEPS), "--no-progress"]
        assert main([*plant, "--out", str(out)]) == 1
    finally:
        for process in reversed(processes):
            process.send_signal(signal.SIGTERM)
            process.wait(60)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["exit"]["reason"].startswith("fmu_error") and 0 < metrics["steps"] < STEPS
    assert len((out / "trajectory.csv").read_text().splitlines()) == metrics["steps"] + 1
    assert (out / "run.mcap").stat().st_size > 0


def test_closed_loop_exits_1_when_the_fmu_refuses_mid_run_and_keeps_its_outputs(
    tmp_path: Path, jackknife: Path
) -> None:
    out = tmp_path / "closed"
    args = ["closed-loop", "--scenario", str(jackknife), "--steps", str(STEPS), "--solver", "fast"]
    assert main([*args, "--out", str(out)]) == 1
    metrics = json.loads((out / "metrics.json").read_text())
    reason = metrics["exit"]["reason"]
    assert reason.startswith("fmu_error") and "jackknife" in reason, reason
    assert 0 < metrics["steps"] < STEPS
    assert json.loads((out / "run.json").read_text())["exit"] == reason
    assert len((out / "trajectory.csv").read_text().splitlines()) == metrics["steps"] + 1
