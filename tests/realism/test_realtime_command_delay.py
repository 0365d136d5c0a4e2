"""Real time adds one cycle between a state and its command taking effect: the plant applies
what the ECU holds as it publishes the state (it never waits for the answer, lockstep does), so
the robust controller must predict one Ts further than in lockstep. Without it the real-time
loop chattered mid-row (omega_phi std 0.15 rad/s, at its rate limit 11 % of the time, against
0.07 rad/s in lockstep; docs/realism.md "Real time")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scenario.scenario import load_scenario
from sil.cli import main
from sil.commands.controller import _with_command_delay
from sil.runner import RunConfig, _realism, run_sil

SCENARIO = "paper-field-realistic"
BAD_DELAYS = ("nan", "inf", "-0.1", "1e9")


@pytest.mark.parametrize(("mode", "delay_s"), [("lockstep", 0.1), ("realtime", 0.2)])
def test_the_robust_controller_predicts_one_cycle_further_in_real_time(
    mode: str, delay_s: float, tmp_path: Path
) -> None:
    scenario = load_scenario(SCENARIO)
    nmpc = scenario.nmpc_config()
    realism = _realism(RunConfig(out=tmp_path, scenario=SCENARIO, mode=mode), scenario, nmpc)
    assert realism.sensing is not None
    assert realism.sensing.command_delay_s == pytest.approx(delay_s)
    assert realism.clock_delay_s == pytest.approx(0.4)  # the metrics' reference clock: unchanged


def test_today_s_controller_in_real_time_has_no_sensing_to_shift(tmp_path: Path) -> None:
    scenario = load_scenario(SCENARIO)
    config = RunConfig(out=tmp_path, scenario=SCENARIO, mode="realtime", robust=False)
    assert _realism(config, scenario, scenario.nmpc_config()).sensing is None


def test_the_controller_command_takes_the_delay_of_the_run_that_starts_it() -> None:
    scenario = load_scenario(SCENARIO)
    sensing = _realism(
        RunConfig(out=Path("unused"), scenario=SCENARIO), scenario, scenario.nmpc_config()
    ).sensing
    assert _with_command_delay(sensing, None) is sensing
    assert _with_command_delay(sensing, 0.25).command_delay_s == 0.25  # type: ignore[union-attr]


REFUSED = "--command-delay is for the robust controller"
OUT_OF_RANGE = "command_delay_s must be in [0, 2] s"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--scenario", "curved-track", "--command-delay", "0.2"], REFUSED),
        (["--scenario", SCENARIO, "--robust", "off", "--command-delay", "0.2"], REFUSED),
        *((["--scenario", SCENARIO, "--command-delay", d], OUT_OF_RANGE) for d in BAD_DELAYS),
    ],
)
def test_a_command_delay_the_controller_cannot_use_exits_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["controller", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
@pytest.mark.sweep
def test_the_real_time_loop_steers_as_calmly_as_lockstep(tmp_path: Path) -> None:
    """15 s of the first row in real time (not in CI: wall-clock paced)."""
    config = RunConfig(
        out=tmp_path / "r", scenario=SCENARIO, mode="realtime", steps=160, progress=False
    )
    metrics = run_sil(config).metrics
    assert metrics["exit"]["reason"] == "completed"
    d = np.load(tmp_path / "r" / "trajectory.npz")
    row = (d["time"] > 8.0) & (d["time"] < 16.0)
    assert np.std(d["u"][row, 2]) < 0.1  # omega_phi, rad/s: 0.07 now, 0.15 without the cycle
    assert metrics["tracking"]["world"]["ey_straight_mid_max"] < 0.01
