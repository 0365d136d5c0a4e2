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
@pytest.mark.xfail(
    strict=False,
    reason="issue 10 open: on the merged main the trailer is 0.84 m off row 2 at step 560 "
    "(it rounds the pole outside its keep-out circle, then rejoins late)",
)
def test_pole_field_goes_round_the_first_pole() -> None:
    _, state = _closed_loop("pole-field", steps=560)
    pole = load_scenario("pole-field").spec.obstacles[0]
    distance = np.hypot(state[:, 0] - pole.x, state[:, 1] - pole.y)
    assert distance.min() > pole.radius - 0.02  # never inside the keep-out circle
    assert abs(state[-1, 1] - 10.0) < 0.1 and state[-1, 0] < pole.x - 5  # past it, back on row 2
