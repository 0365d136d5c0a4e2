"""The fast RTI solver: same optimum as the baseline, clean failures, closed loop within the bands."""

from __future__ import annotations

import numpy as np
import pytest

from controller.baseline import BaselineSolver
from controller.config import NmpcConfig
from controller.fast import FastOptions, FastSolver
from controller.guidance import Guidance
from controller.obstacles import Ellipse
from controller.ocp import reference_window
from controller.reference import paper_field, scenario_reference
from sil.closed_loop import metrics_for, run_closed_loop, start_state
from sil.fmu_plant import FmuPlant

REFERENCE = paper_field(Ts=0.1).states()
# Both solvers find the same KKT point up to the discretisation (RK4 vs 3-point Legendre
# collocation: ~1e-7 per step) and IPOPT's tolerance (1e-8): measured |du_0| <= 6e-6. 1e-4 is
# 0.1 mm/s in v_f and 0.006 deg/s in the rates: far below anything the plant could show.
U0_TOL = 1e-4


def _case(t: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A perturbed state on the paper field at step t, its window and the last command."""
    rng = np.random.default_rng(seed)
    window = reference_window(REFERENCE, t, 60)
    x0 = window[0].copy()
    x0[:2] += rng.normal(0.0, 0.05, 2)
    x0[2] += 0.02
    u_prev = np.zeros(3) if t == 0 else np.array([1.9, 0.0, 0.0])
    return x0, window, u_prev


@pytest.mark.parametrize(
    ("model", "obstacles", "t"),
    [
        ("trailer", (), 0),  # from rest: rate limits active
        ("trailer", (), 90),  # mid-row at speed
        ("trailer", (), 230),  # in the first headland turn
        ("tractor", (), 230),
        ("trailer", (Ellipse(20.0, 0.6, 1.0, 0.5),), 90),  # obstacle ahead on the row
    ],
)
def test_baseline_optimum_is_a_fixed_point_of_the_fast_iteration(
    model: str, obstacles: tuple[Ellipse, ...], t: int
) -> None:
    config = NmpcConfig(reference="time", model=model, obstacles=obstacles)
    x0, window, u_prev = _case(t, seed=t)
    base = BaselineSolver(config).solve(x0, window, u_prev)
    assert base.ok, base.status
    fast = FastSolver(config, FastOptions(sqp_iterations=3))
    fast.warm_start(base.x_plan, base.u_plan)
    result = fast.solve(x0, window, u_prev)
    assert result.ok, result.status
    np.testing.assert_allclose(result.u, base.u, atol=U0_TOL)
    np.testing.assert_allclose(result.u_plan, base.u_plan, atol=10 * U0_TOL)


def test_gauss_newton_option_solves_too() -> None:
    x0, window, u_prev = _case(90, seed=3)
    result = FastSolver(NmpcConfig(reference="time"), FastOptions(hessian="gauss-newton")).solve(
        x0, window, u_prev
    )
    assert result.ok and np.all(np.isfinite(result.u))


@pytest.mark.parametrize("where", ["x0", "x_ref", "u_prev"])
def test_non_finite_input_is_a_failed_solve_with_a_finite_input(where: str) -> None:
    solver = FastSolver(NmpcConfig(reference="time"))
    x0, window, u_prev = _case(90, seed=1)
    assert solver.solve(x0, window, u_prev).ok
    bad = {"x0": x0.copy(), "x_ref": window.copy(), "u_prev": u_prev.copy()}
    bad[where].flat[1] = np.nan
    result = solver.solve(bad["x0"], bad["x_ref"], bad["u_prev"])
    assert not result.ok
    assert where in result.status
    assert np.all(np.isfinite(result.u))
    assert solver.solve(x0, window, u_prev).ok  # the bad sample left nothing behind


def test_qp_failure_is_a_failed_solve() -> None:
    """HPIPM stopped after one interior-point iteration has not solved the QP."""
    solver = FastSolver(NmpcConfig(reference="time"), FastOptions(hpipm_iter_max=1))
    x0, window, u_prev = _case(0, seed=2)
    result = solver.solve(x0, window, u_prev)
    assert not result.ok
    assert result.status.startswith("hpipm:")
    assert np.all(np.isfinite(result.u))


def test_wrong_shapes_and_options_are_rejected() -> None:
    solver = FastSolver(NmpcConfig(reference="time", N=10))
    with pytest.raises(ValueError, match="x_ref"):
        solver.solve(np.zeros(6), np.zeros((60, 6)), np.zeros(3))
    with pytest.raises(ValueError, match="hessian"):
        FastOptions(hessian="bfgs")
    with pytest.raises(ValueError, match="sqp_iterations"):
        FastOptions(sqp_iterations=0)
    with pytest.raises(ValueError, match="finite"):
        solver.warm_start(np.full((11, 6), np.inf), np.zeros((10, 3)))


def _closed_loop(solver_name: str, steps: int) -> tuple[dict, np.ndarray]:
    config = NmpcConfig(reference="time", solver=solver_name)
    reference = scenario_reference("paper-field", config.Ts)
    names = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")
    initial = dict(zip(names, map(float, start_state(config, reference)), strict=True))
    v = config.vehicle
    params = {"L_f": v.L_f, "L_r": v.L_r, "d1": v.d1, "d2": v.d2}
    with FmuPlant(params=params, initial=initial) as plant:
        log = run_closed_loop(
            config, reference, plant, steps=steps, guidance=Guidance(config, reference)
        )
    return metrics_for(log, reference), log.arrays()["state"][:, :2]


@pytest.mark.slow  # ~45 s: CI runs it in its slow step
def test_first_turn_closed_loop_within_the_bands_and_on_the_baseline_path() -> None:
    steps = 300  # first row and the first headland turn
    fast, fast_xy = _closed_loop("fast", steps)
    world = fast["tracking"]["world"]
    assert fast["timing"]["failures"] == 0
    assert world["ey_straight_mid_max"] < 0.01
    assert world["ey_turn_max"] < 0.12
    assert world["ex_max_settled"] < 0.16
    _, base_xy = _closed_loop("baseline", steps)
    assert np.max(np.linalg.norm(fast_xy - base_xy, axis=1)) < 0.01
