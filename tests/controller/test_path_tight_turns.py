"""The path formulation drives a bulb turn at the vehicle's minimum radius (narrow-rows), which
it used to stand at: its angles were weighted against straight, so every node of a 2.3 m curve
cost more than the speed deficit of standing (controller/ocp.py, ANGLE_FADE_CURVATURE)."""

from __future__ import annotations

import numpy as np
import pytest

from controller.config import NmpcConfig
from controller.guidance import Guidance
from controller.model import STATE_NAMES
from controller.ocp import PATH_VF_WEIGHT, terminal_cost
from controller.path_table import PathTable
from scenario import load_scenario
from sil.closed_loop import run_closed_loop
from sil.fmu_plant import FmuPlant

R_MIN = 2.3  # m, the feasible minimum radius of the trailer axle
# the cheapest steady state on it (omega = 0): beta = atan(d2 / R) + atan(d1 / R_rear) = 40.4 deg,
# gamma 20 deg and phi 21.5 deg put the rear axle on R_rear = sqrt(R^2 + d2^2 - d1^2)
ON_R_MIN = np.radians([20.0, 40.4, 21.5])
BULB = (60.0, 72.74)  # arc length of narrow-rows' first bulb (R = 2.3 m, curvature reversing)


def _state_cost(config: NmpcConfig, kappa: float, angles: np.ndarray) -> float:
    """The path state cost of a node standing exactly on the path point, with these angles."""
    x = np.concatenate([[0.0, 0.0, 0.0], angles, [0.0]])  # x, y, theta_r, gamma, beta, phi, s
    r = np.array([0.0, 0.0, 0.0, kappa, 0.0, 1.0])
    return float(terminal_cost(config)(x, r))


def test_driving_a_minimum_radius_curve_costs_less_than_standing_before_it() -> None:
    config = NmpcConfig(reference="path")
    v_turn = 1.0  # narrow-rows' turn speed: standing there costs its deficit on v_s and v_f
    standing = (config.speed_weight + PATH_VF_WEIGHT) * v_turn**2
    on_curve = _state_cost(config, 1.0 / R_MIN, ON_R_MIN)
    assert on_curve < 0.5 * standing  # measured 4.7 against 21 (26.7 at the paper's weights)
    # on a row the angles keep the paper's weights
    q = np.asarray(config.Q)[3:6]
    assert _state_cost(config, 0.0, ON_R_MIN) == pytest.approx(float(q @ ON_R_MIN**2))
    # and a 5 m turn (the paper field's) keeps half of them
    half = _state_cost(config, 0.2, ON_R_MIN)
    assert half == pytest.approx(0.5 * float(q @ ON_R_MIN**2))


@pytest.mark.slow
@pytest.mark.sweep
def test_the_first_bulb_of_narrow_rows_is_driven_through_not_stood_at() -> None:
    scenario = load_scenario("narrow-rows")
    config = scenario.nmpc_config()
    assert config.reference == "path"  # the built-in's default again
    reference = scenario.reference(config.Ts)
    i = int(np.searchsorted(reference.s, BULB[0] - 2.0))  # on row 1, 2 m before the bulb
    x0 = [*reference.xy[i], reference.yaw[i], 0.0, 0.0, 0.0]  # trailer axle on the path
    guidance = Guidance(config, reference)
    initial = dict(zip(STATE_NAMES, x0, strict=True))
    with FmuPlant(params=scenario.plant_params(), initial=initial) as plant:
        # ~15 s through the bulb from rest; it used to stand 3.7 m into it (s = 63.7 m)
        log = run_closed_loop(config, reference, plant, steps=200, guidance=guidance)
    a = log.arrays()
    assert set(a["mode"]) == {"nmpc"}, guidance.stop_reason
    assert a["progress"][-1] > BULB[1] + 1.0  # through the bulb and onto row 2
    in_bulb = (a["progress"] > BULB[0]) & (a["progress"] < BULB[1])
    table = PathTable.from_states(reference.states(), config.Ts)
    off = [
        table.project(p, s - 1.0, s + 1.0)[1]
        for p, s in zip(a["state"][in_bulb, :2], a["progress"][in_bulb], strict=True)
    ]
    assert len(off) > 100 and max(off) < 0.3
    assert np.min(a["applied"][:, 0]) >= 0.0  # forward only
