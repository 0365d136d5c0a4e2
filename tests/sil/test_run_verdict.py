"""The runner's verdict on a run that ran all its steps (docs/running.md, "Exit reasons"):
`completed` only when the ECU drove the vehicle and was not left disengaged for good because
the controller's commands stopped."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gateway.ecu_rules import EcuOutput
from sil.plant_node import StepRecord
from sil.runner import (
    DISENGAGED_STOP_S,
    RunConfig,
    RunContext,
    RunHooks,
    end_verdict,
    run_sil,
)

TS = 0.1


def _records(*ecu: tuple[str, str]) -> list[StepRecord]:
    """One step record per (ECU state, exit code); v_f 0 when not engaged."""
    out = []
    for k, (state, code) in enumerate(ecu):
        v_f = 1.0 if state == "engaged" else 0.0
        applied = EcuOutput(v_f, 0.0, 0.0, state, code)
        zero = np.zeros(6)
        out.append(StepRecord(k, k * TS, zero, {}, zero, applied, True))
    return out


ENGAGED = ("engaged", "none")
LOST = ("off", "remote_command_timeout")


@pytest.mark.parametrize(
    ("ecu", "verdict"),
    [
        ([("off", "none"), ENGAGED, ENGAGED], "completed"),
        ([("off", "none")] * 3, "never_engaged"),
        ([("armed", "none"), ("off", "sequence_error")], "never_engaged"),
        ([ENGAGED, ENGAGED, LOST], "remote_command_timeout"),  # lost at the very last step
        ([ENGAGED, LOST, LOST, LOST], "remote_command_timeout"),
        ([ENGAGED, LOST, ("armed", "remote_command_timeout"), ENGAGED], "completed"),  # back
        ([ENGAGED, ("armed", "remote_command_timeout")], "remote_command_timeout"),
        ([ENGAGED, ("fault", "can_timeout")], "completed"),  # the ECU's own rules: link counts
        ([ENGAGED, ("off", "commanded_off")], "completed"),
    ],
)
def test_verdict_rule(ecu: list[tuple[str, str]], verdict: str) -> None:
    assert end_verdict(_records(*ecu)) == verdict


class ControllerStops(RunHooks):
    """Stops the in-process controller at the first engaged step at or after `after`."""

    def __init__(self, after: int) -> None:
        self.after = after
        self.stopped_at: int | None = None

    def on_step(self, k: int, context: RunContext, record: StepRecord) -> bool:
        if self.stopped_at is None and k >= self.after and record.applied.engaged:
            context.components.stop_controller()
            self.stopped_at = k
        return True


def test_a_run_whose_controller_stops_answering_is_not_completed(tmp_path: Path) -> None:
    """The run ends 1.2 s after the controller went: before the 2 s at rest that end a run
    early, so only the end-of-run verdict can tell."""
    after, tail = 6, 12
    assert tail * TS < DISENGAGED_STOP_S
    hooks = ControllerStops(after)
    config = RunConfig(out=tmp_path / "run", steps=after + tail, deadline_s=0.3, progress=False)
    result = run_sil(config, hooks)
    assert hooks.stopped_at is not None, "the ECU never engaged"
    assert hooks.stopped_at + tail >= config.steps - 1  # the run went on without it
    assert result.exit_reason == "remote_command_timeout"
    assert result.metrics["exit"] == {
        "reason": "remote_command_timeout",
        "ecu_state": result.metrics["exit"]["ecu_state"],
        "ecu_exit_code": "remote_command_timeout",
    }
    assert result.metrics["exit"]["ecu_state"] != "engaged"
    assert result.metrics["steps"] == config.steps  # every step ran and is kept
    assert (result.out / "trajectory.csv").exists() and (result.out / "run.mcap").exists()
