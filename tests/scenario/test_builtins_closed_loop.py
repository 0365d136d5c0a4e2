"""Every built-in through the closed loop (slow: whole fields). Bands: the paper's where the
scenario is like the paper's; the measured figures of docs/scenarios.md, with margin, elsewhere."""

from __future__ import annotations

import numpy as np
import pytest

from controller.guidance import Guidance
from scenario import load_scenario
from sil.closed_loop import metrics_for, run_closed_loop, start_state
from sil.fmu_plant import FmuPlant

# name: (mid-row e_y, turn e_y, settled e_x) upper bounds in m
BANDS = {
    "paper-field": (0.01, 0.12, 0.16),
    "curved-track": (0.01, 0.12, 0.16),
    "pond-field": (0.01, 0.12, 0.30),
    "narrow-rows": (0.01, 0.30, 0.30),
}


def _closed_loop(name: str, steps: int | None = None) -> tuple[dict, np.ndarray]:
    scenario = load_scenario(name)
    config = scenario.nmpc_config(reference="time")  # the bands are time-indexed (world e_y, e_x)
    reference = scenario.reference(config.Ts)
    x0 = start_state(config, reference, scenario.start_offset)
    names = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")
    initial = dict(zip(names, map(float, x0), strict=True))
    with FmuPlant(None, params=scenario.plant_params(), initial=initial) as plant:
        log = run_closed_loop(
            config, reference, plant, steps=steps, guidance=Guidance(config, reference)
        )
    return metrics_for(log, reference), np.array(log.state)


@pytest.mark.slow
@pytest.mark.sweep
@pytest.mark.parametrize("name", sorted(BANDS))
def test_builtin_within_its_bands(name: str) -> None:
    metrics, _ = _closed_loop(name)
    world = metrics["tracking"]["world"]
    mid, turn, settled = BANDS[name]
    assert world["ey_straight_mid_max"] < mid
    assert world["ey_turn_max"] < turn
    assert world["ex_max_settled"] < settled
    assert metrics["timing"]["failures"] == 0


@pytest.mark.slow
@pytest.mark.sweep
def test_pole_field_goes_round_both_poles_and_back_onto_their_rows() -> None:
    """Each pole stands 0.6 m off its row: the trailer axle stays outside its keep-out circle and
    is back within 0.1 m of the row 5 m past it (measured 0.01 m), with no failed solve. (Checked
    where the trailer is, not at a fixed step: on schedule it is in the next headland turn by
    the time a slower vehicle would still be on the row.)"""
    metrics, state = _closed_loop("pole-field")
    assert metrics["timing"]["failures"] == 0
    for pole, row_y in zip(load_scenario("pole-field").spec.obstacles, (10.0, 30.0), strict=True):
        distance = np.hypot(state[:, 0] - pole.x, state[:, 1] - pole.y)
        assert distance.min() > pole.radius - 0.02  # never inside the keep-out circle
        assert distance.min() < pole.radius + 0.2  # and it did have to leave the row for it
        assert abs(_past(state, distance.argmin(), pole.x)[1] - row_y) < 0.1
    assert metrics["tracking"]["world"]["ey_turn_max"] < 0.12  # the turns as on the paper's field


def _past(state: np.ndarray, start: int, pole_x: float) -> np.ndarray:
    """The first state from `start` on whose trailer axle is 5 m along the row past the pole."""
    for row in state[start:]:
        if abs(row[0] - pole_x) > 5.0:
            return row
    raise AssertionError("the trailer never got 5 m past the pole")
