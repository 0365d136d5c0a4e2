"""The time formulation's speed feedforward (NmpcConfig.speed_feedforward): off it is the paper's
cost bit for bit; on, v_f is penalised against the front speed the reference needs at each node
(from the steady-turn kinematics), both solvers agree on it, and it removes the paper cost's
early slow-down at a turn entry (real FMU, fast solver)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.baseline import BaselineSolver
from controller.config import NmpcConfig
from controller.fast import FastOptions, FastSolver
from controller.guidance import Guidance
from controller.model import STATE_NAMES, VehicleParams, controller_dynamics
from controller.ocp import dims, reference_window, stage_cost, terminal_cost
from controller.reference import Arc, Line, paper_field, sample_path
from controller.steady_turn import front_speed_ratio, front_speed_reference, steady_turn
from sil.closed_loop import run_closed_loop, start_state
from sil.fmu_plant import FmuPlant
from sil.metrics import errors

PAPER = NmpcConfig(reference="time")
FEEDFORWARD = PAPER.updated(speed_feedforward=True)
U0_TOL = 1e-4  # as tests/controller/test_fast_solver.py: RK4 vs collocation, IPOPT's tolerance
HORIZON = 30  # 3 s: the turn entry's speed step (at t = 208) is inside every window


def test_off_is_the_papers_cost_bit_for_bit() -> None:
    assert not PAPER.speed_feedforward and dims(PAPER) == (6, 3, 6)
    assert dims(FEEDFORWARD) == (6, 3, 7)  # each node's reference row carries v_ref
    rng = np.random.default_rng(3)
    x, r, u = rng.normal(size=6), rng.normal(size=6), np.array([1.7, 0.1, -0.2])
    q, weights = np.array(PAPER.Q), np.array(PAPER.R)
    paper = float(stage_cost(PAPER)(x, r, u))
    assert paper == float((x - r) @ (q * (x - r)) + u @ (weights * u))
    for v_ref in (0.0, 1.92):
        with_ff = float(stage_cost(FEEDFORWARD)(x, np.append(r, v_ref), u))
        expected = paper + weights[0] * ((u[0] - v_ref) ** 2 - u[0] ** 2)
        assert with_ff == pytest.approx(expected, rel=1e-12)
    # the terminal cost has no input: the v_ref column changes nothing there
    assert float(terminal_cost(FEEDFORWARD)(x, np.append(r, 1.0))) == float(
        terminal_cost(PAPER)(x, r)
    )


@pytest.mark.parametrize("kappa", [1 / 5.0, -1 / 5.0, 1 / 2.3, 1 / 40.0])
def test_the_steady_turn_drives_the_circle_in_the_models_kinematics(kappa: float) -> None:
    """At the steady state with v_f = 1: the angles hold, the trailer's yaw rate is kappa times
    its speed, and its speed is 1 / front_speed_ratio."""
    vehicle = VehicleParams()
    beta, gamma, phi, _ = steady_turn(vehicle, kappa)
    xdot = np.asarray(
        controller_dynamics(vehicle, "trailer")([0, 0, 0, gamma, beta, phi], [1, 0, 0])
    )
    xdot = xdot.ravel()
    trailer_speed = math.hypot(xdot[0], xdot[1])
    assert abs(xdot[4]) < 1e-12  # beta holds
    assert xdot[2] == pytest.approx(kappa * trailer_speed, rel=1e-9)  # yaw rate on the circle
    assert 1.0 / trailer_speed == pytest.approx(front_speed_ratio(vehicle, kappa), rel=1e-9)
    assert gamma == phi and math.copysign(1.0, gamma) == math.copysign(1.0, kappa)
    assert front_speed_ratio(vehicle, kappa) > 1.0 == front_speed_ratio(vehicle, 0.0)


def test_the_front_speed_reference_of_the_paper_field() -> None:
    reference = paper_field(Ts=0.1)
    vehicle = VehicleParams()
    v_ref = front_speed_reference(reference.states(), 0.1, vehicle, "trailer")
    rows = (reference.labels[:-1] == "straight") & (reference.labels[1:] == "straight")
    turns = (reference.labels[:-1] == "turn") & (reference.labels[1:] == "turn")
    np.testing.assert_allclose(v_ref[:-1][rows], reference.speed[:-1][rows], rtol=1e-6)
    ratio = front_speed_ratio(vehicle, 1 / 5.0)
    assert ratio == pytest.approx(1.0806, abs=1e-4)  # the front axle on R = 5.40 m
    # chords of the 5 m arc: a hair shorter than the arc, a hair more curvature
    np.testing.assert_allclose(v_ref[:-1][turns], reference.speed[:-1][turns] * ratio, rtol=2e-3)
    assert v_ref[-1] == 0.0  # the reference holds at its end
    tractor = front_speed_reference(reference.states(), 0.1, vehicle, "tractor")
    np.testing.assert_allclose(tractor[:-1][turns], reference.speed[:-1][turns], rtol=2e-3)


@pytest.mark.parametrize("t", [200, 330])  # the first turn's entry and its exit
def test_baseline_optimum_is_a_fixed_point_of_the_fast_iteration(t: int) -> None:
    config = FEEDFORWARD.updated(N=HORIZON)
    states = paper_field(Ts=0.1).states()
    v_ref = front_speed_reference(states, 0.1, config.vehicle, "trailer")
    window = np.column_stack([reference_window(states, t, HORIZON), v_ref[t : t + HORIZON + 1]])
    x0 = window[0, :6].copy()
    x0[:2] += np.array([0.03, -0.02])
    u_prev = np.array([float(v_ref[t]), 0.0, 0.0])
    base = BaselineSolver(config).solve(x0, window, u_prev)
    assert base.ok, base.status
    fast = FastSolver(config, FastOptions(sqp_iterations=3, jit=False))
    fast.warm_start(base.x_plan, base.u_plan)
    result = fast.solve(x0, window, u_prev)
    assert result.ok, result.status
    np.testing.assert_allclose(result.u, base.u, atol=U0_TOL)
    np.testing.assert_allclose(result.u_plan, base.u_plan, atol=10 * U0_TOL)


def _turn_entry_lag(config: NmpcConfig) -> float:
    """Largest along-track lag (m) of the trailer over the 2.5 s before a turn and 1.5 s into
    it: 15 m of row at 1.92 m/s from rest, then the paper field's R = 5 m turn at 1.3 m/s."""
    path = sample_path(
        [
            Line(np.array([25.0, 0.0]), np.array([40.0, 0.0]), 1.92),
            Arc(np.array([40.0, 5.0]), 5.0, -math.pi / 2, math.pi / 2, 1.3),
        ],
        config.Ts,
    )
    initial = dict(zip(STATE_NAMES, map(float, start_state(config, path)), strict=True))
    guidance = Guidance(config, path, FastSolver(config, FastOptions(jit=False)))
    with FmuPlant(None, initial=initial) as plant:
        log = run_closed_loop(config, path, plant, steps=95, guidance=guidance)
    a = log.arrays()
    e = errors(path, a["time"], a["state"][:, :2])
    entry = 15.0 / 1.92
    window = (e["time"] >= entry - 2.5) & (e["time"] <= entry + 1.5)
    return float(-np.min(e["along"][window]))


def test_the_feedforward_removes_the_papers_early_slow_down_at_a_turn_entry() -> None:
    paper = _turn_entry_lag(PAPER.updated(N=HORIZON))
    ours = _turn_entry_lag(FEEDFORWARD.updated(N=HORIZON))
    # measured 13.3 and 3.7 cm
    assert paper > 0.10, f"the paper's cost lags only {paper * 100:.1f} cm at the turn entry"
    assert ours < 0.05, f"with the feedforward still {ours * 100:.1f} cm behind"


class _Recording(BaselineSolver):
    """The baseline, keeping the reference window it was handed."""

    def solve(self, x0: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray):  # type: ignore[no-untyped-def]
        self.window = x_ref.copy()
        return super().solve(x0, x_ref, u_prev)


def test_the_guidance_hands_each_node_its_own_v_ref() -> None:
    config = FEEDFORWARD.updated(N=10)
    states = paper_field(Ts=0.1).states()
    v_ref = front_speed_reference(states, 0.1, config.vehicle, "trailer")
    solver = _Recording(config)
    guidance = Guidance(config, states, solver)
    for t in (0, 205, len(states) - 4):  # from rest, the turn entry, past the path end
        cmd = guidance.step(states[min(t, len(states) - 1)], t)
        assert cmd.solve_ok and cmd.x_plan.shape == (11, 6)  # the plan has no v_ref column
        nodes = np.minimum(np.arange(t, t + 11), len(states) - 1)
        np.testing.assert_array_equal(solver.window[:, 6], v_ref[nodes])
    assert solver.window[-1, 6] == 0.0


def test_options_are_validated() -> None:
    with pytest.raises(ValueError, match="speed_feedforward must be a bool"):
        PAPER.updated(speed_feedforward=1)
    with pytest.raises(ValueError, match="time formulation"):
        NmpcConfig(reference="path", speed_feedforward=True)
