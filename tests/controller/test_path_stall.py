"""The path formulation's stall stop, provoked for real: a plant whose speed cannot follow the
command (the FMU's speed lag tau_v set to hours) ends in a controlled stop with its reason;
an operator hold longer than the stall time does not."""

from __future__ import annotations

import numpy as np
import pytest

from controller.config import NmpcConfig
from controller.fast import FastSolver
from controller.guidance import STALL_S, STALL_V, Guidance
from controller.model import STATE_NAMES
from controller.reference import paper_field
from sil.closed_loop import run_closed_loop, start_state
from sil.fmu_plant import FmuPlant
from sil.operator_events import OperatorStop

REF = paper_field()
CONFIG = NmpcConfig(solver="fast", reference="path")


@pytest.fixture(scope="module")
def solver() -> FastSolver:
    return FastSolver(CONFIG)  # compiled once (seconds); each Guidance resets it


def _loop(
    solver: FastSolver, params: dict, steps: int | None, stops: tuple = ()
) -> tuple[dict, Guidance]:
    initial = dict(zip(STATE_NAMES, map(float, start_state(CONFIG, REF)), strict=True))
    guidance = Guidance(CONFIG, REF, solver=solver)
    with FmuPlant(initial=initial, params=params) as plant:
        log = run_closed_loop(CONFIG, REF, plant, steps=steps, guidance=guidance, stops=stops)
    return log.arrays(), guidance


def test_a_vehicle_that_does_not_follow_its_speed_command_is_stopped_with_a_reason(
    solver: FastSolver,
) -> None:
    a, guidance = _loop(solver, {"tau_v": 36000.0}, None)  # the run ends itself after the stop
    modes = a["mode"]
    first_stop = int(np.argmax(modes == "stop"))
    assert guidance.stopping and first_stop > 0 and set(modes[:first_stop]) == {"nmpc"}
    assert "stalled at s = 0.0 m" in guidance.stop_reason
    assert "not moving" in guidance.stop_reason  # driven, not a standing plan
    # driven all along, then stopped after STALL_S (within a sample) and ramped down to rest
    assert np.all(a["applied"][5:first_stop, 0] >= STALL_V)
    assert abs(a["time"][first_stop] - STALL_S) <= 2 * CONFIG.Ts
    assert a["applied"][-1, 0] == 0.0 and set(modes[first_stop:]) == {"stop"}
    assert len(a["time"]) < first_stop + 30  # closed-loop ends soon after the controlled stop


def test_an_operator_hold_longer_than_the_stall_time_is_not_a_stall(solver: FastSolver) -> None:
    hold = OperatorStop(at_s=2.0, stop_for_s=STALL_S + 2.0)
    steps = round((hold.at_s + hold.stop_for_s + 2.0) / CONFIG.Ts)
    a, guidance = _loop(solver, {}, steps, (hold,))
    assert not guidance.stopping and set(a["mode"]) == {"nmpc"}
    assert a["progress"][-1] > a["progress"][round(13.5 / CONFIG.Ts)] + 0.5  # moving again
