"""The baseline (IPOPT collocation) NMPC: bounds, rate limits, Δu₀, accuracy, obstacles."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from controller.baseline import BaselineSolver, collocation_matrices
from controller.config import NmpcConfig
from controller.model import NU, NX, body_positions, controller_dynamics
from controller.obstacles import Ellipse
from controller.ocp import ocp_arrays, reference_window
from controller.reference import paper_field

CFG = NmpcConfig(reference="time")
REF = paper_field().states()


@pytest.fixture(scope="module")
def solver() -> BaselineSolver:
    return BaselineSolver(CFG)


def _check_feasible(config: NmpcConfig, result, u_prev: np.ndarray) -> None:
    a = ocp_arrays(config)
    u = result.u_plan
    assert np.all(u >= a.u_lb - 1e-7) and np.all(u <= a.u_ub + 1e-7)
    steps = np.diff(np.vstack([u_prev, u]), axis=0)
    assert np.all(np.abs(steps) <= a.du_max + 1e-7)  # includes Δu₀ against u_prev
    angles = result.x_plan[1:, [3, 5]]
    assert np.all(np.abs(angles) <= config.gamma_max + 1e-7)


def test_collocation_reproduces_polynomials() -> None:
    C, D = collocation_matrices()
    tau = np.array([0.0, *ca.collocation_points(3, "legendre")])
    for poly in (np.poly1d([2.0, -1.0, 0.5, 3.0]), np.poly1d([1.0, 0.0])):
        values = poly(tau)
        np.testing.assert_allclose(values @ C, np.polyder(poly)(tau), atol=1e-10)
        np.testing.assert_allclose(values @ D, poly(1.0), atol=1e-12)


def test_solve_from_rest_is_feasible_and_moves_forward(solver: BaselineSolver) -> None:
    solver.reset()
    r = solver.solve(np.zeros(NX), reference_window(REF, 0, CFG.N), np.zeros(NU))
    assert r.ok and r.status == "Solve_Succeeded"
    assert r.x_plan.shape == (CFG.N + 1, NX) and r.u_plan.shape == (CFG.N, NU)
    np.testing.assert_allclose(r.u, [0.5, 0, 0], atol=1e-6)  # Δv limit from rest
    _check_feasible(CFG, r, np.zeros(NU))


def test_delta_u0_is_measured_against_the_last_applied_command(solver: BaselineSolver) -> None:
    solver.reset()
    u_prev = np.array([1.9, math.radians(14), -math.radians(14)])
    x0 = np.zeros(NX)
    r = solver.solve(x0, reference_window(REF, 40, CFG.N), u_prev)
    assert r.ok
    _check_feasible(CFG, r, u_prev)
    assert abs(r.u[1] - u_prev[1]) <= CFG.domega_max + 1e-7


def test_plan_is_consistent_with_the_model(solver: BaselineSolver) -> None:
    solver.reset()
    x0 = np.array([0.0, 0.3, 0.05, 0.1, -0.05, 0.0])
    r = solver.solve(x0, reference_window(REF, 100, CFG.N), np.array([1.9, 0, 0]))
    assert r.ok
    xs, us = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
    f = controller_dynamics(CFG.vehicle, "trailer")
    step = ca.integrator(
        "s",
        "cvodes",
        {"x": xs, "p": us, "ode": f(xs, us)},
        0.0,
        CFG.Ts,
        {"abstol": 1e-12, "reltol": 1e-12},
    )
    for k in range(CFG.N):
        nxt = np.asarray(step(x0=r.x_plan[k], p=r.u_plan[k])["xf"]).ravel()
        np.testing.assert_allclose(nxt, r.x_plan[k + 1], atol=1e-7)


def test_first_stage_state_is_left_unbounded(solver: BaselineSolver) -> None:
    solver.reset()
    x0 = np.array([0.0, 0.0, 0.0, CFG.gamma_max + 0.01, 0.0, -(CFG.phi_max + 0.01)])
    r = solver.solve(x0, reference_window(REF, 0, CFG.N), np.zeros(NU))
    assert r.ok, r.status
    np.testing.assert_allclose(r.x_plan[0], x0)


def test_warm_start_needs_fewer_iterations(solver: BaselineSolver) -> None:
    solver.reset()
    x0 = np.zeros(NX)
    first = solver.solve(x0, reference_window(REF, 60, CFG.N), np.zeros(NU))
    again = solver.solve(first.x_plan[1], reference_window(REF, 61, CFG.N), first.u)
    assert first.ok and again.ok and again.iterations < first.iterations


def test_tractor_model_solves() -> None:
    cfg = CFG.updated(model="tractor")
    r = BaselineSolver(cfg).solve(np.zeros(NX), reference_window(REF, 0, cfg.N), np.zeros(NU))
    assert r.ok
    _check_feasible(cfg, r, np.zeros(NU))


def test_trailer_keeps_out_of_an_ellipse() -> None:
    obstacle = Ellipse(6.0, 0.3, 1.5, 0.6)  # slightly left of the row: pass right
    cfg = CFG.updated(obstacles=(obstacle,))
    solver = BaselineSolver(cfg)
    x0, u_prev = np.zeros(NX), np.array([1.9, 0.0, 0.0])
    r = solver.solve(x0, reference_window(REF, 0, cfg.N), u_prev)
    assert r.ok, r.status
    trailer = body_positions(cfg.vehicle, "trailer")["trailer"]
    pts = np.array([np.asarray(trailer(x)).ravel() for x in r.x_plan[1:]])
    levels = [float(obstacle.level(ca.DM(p))) for p in pts]
    assert min(levels) > -1e-6  # outside, up to IPOPT's tolerance
    assert obstacle.contains(6.0, 0.0)  # the unconstrained path would have gone through
    assert np.min(pts[:, 1]) < -0.29  # it went round the right side (ellipse spans y >= -0.3)


def test_wrong_reference_shape_is_rejected(solver: BaselineSolver) -> None:
    with pytest.raises(ValueError, match="x_ref must have shape"):
        solver.solve(np.zeros(NX), np.zeros((10, NX)), np.zeros(NU))


def test_iteration_cap_is_a_failed_solve() -> None:
    r = BaselineSolver(CFG.updated(max_iter=1)).solve(
        np.zeros(NX), reference_window(REF, 0, CFG.N), np.zeros(NU)
    )
    assert not r.ok and "Maximum_Iterations" in r.status
