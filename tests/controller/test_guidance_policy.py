"""Guidance: input rejection, reference windows, solver registry and the failure policy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.baseline import BaselineSolver
from controller.config import NmpcConfig
from controller.guidance import (
    MODE_FALLBACK,
    MODE_NMPC,
    MODE_STOP,
    Guidance,
    make_solver,
    validate_plant_state,
)
from controller.model import NX
from controller.reference import paper_field
from controller.solver_api import SolveResult

CFG = NmpcConfig(max_failures=3, reference="time")
REF = paper_field()


@pytest.fixture(scope="module")
def good_solver() -> BaselineSolver:
    return BaselineSolver(CFG)


@pytest.fixture(scope="module")
def capped_solver() -> BaselineSolver:
    """The real baseline with a 1-iteration cap: every cold solve fails (Maximum_Iterations)."""
    return BaselineSolver(CFG.updated(max_iter=1))


class NonFiniteResults:
    """Fault injection around the real solver: it reports success with NaN in the plan."""

    def __init__(self, inner: BaselineSolver) -> None:
        self.inner = inner

    def solve(self, x0: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        r = self.inner.solve(x0, x_ref, u_prev)
        x_plan = r.x_plan.copy()
        x_plan[5, 1] = np.nan
        return SolveResult(True, r.u, x_plan, r.u_plan, r.status, r.solve_ms, r.iterations)

    def reset(self) -> None:
        self.inner.reset()


def _drive(g: Guidance, steps: int, start: int = 0) -> list:
    x = np.zeros(NX)
    out = []
    for k in range(start, start + steps):
        cmd = g.step(x, k)
        out.append(cmd)
        x = x.copy()
        x[0] += cmd.u[0] * CFG.Ts  # move along the row (positions only matter for the window)
    return out


@pytest.mark.parametrize(
    ("state", "message"),
    [
        ([0.0] * 5, "shape"),
        ([[0.0] * 6], "shape"),
        (["a", 0, 0, 0, 0, 0], "not numeric"),
        ([np.nan, 0, 0, 0, 0, 0], "x_t is not finite"),
        ([0, 0, np.inf, 0, 0, 0], "theta_r is not finite"),
        ([2e5, 0, 0, 0, 0, 0], "position"),
        ([0, 0, 2e3, 0, 0, 0], "theta_r"),
        ([0, 0, 0, math.pi / 2, 0, 0], "gamma"),
        ([0, 0, 0, 0, -2.0, 0], "beta"),
        ([0, 0, 0, 0, 0, 1.6], "phi"),
    ],
)
def test_bad_plant_states_are_rejected(state: list, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        validate_plant_state(state)


def test_guidance_rejects_bad_calls(good_solver: BaselineSolver) -> None:
    g = Guidance(CFG, REF, solver=good_solver)
    for bad_t in (-1, 0.5, True):
        with pytest.raises(ValueError, match="step index"):
            g.step(np.zeros(NX), bad_t)
    with pytest.raises(ValueError, match="u_applied"):
        g.step(np.zeros(NX), 0, u_applied=[0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="is not finite"):
        g.step(np.array([0, np.nan, 0, 0, 0, 0]), 0)
    with pytest.raises(ValueError, match="reference must have shape"):
        Guidance(CFG, np.zeros((10, 3)), solver=good_solver)
    with pytest.raises(ValueError, match="non-finite"):
        Guidance(CFG, np.full((10, NX), np.nan), solver=good_solver)


def test_registry() -> None:
    with pytest.raises(ValueError, match="solver must be one of"):
        NmpcConfig(solver="magic")
    assert isinstance(make_solver(CFG), BaselineSolver)


def test_nominal_commands_and_yaw_branch(good_solver: BaselineSolver) -> None:
    g = Guidance(CFG, REF, solver=good_solver)
    cmd = g.step(np.zeros(NX), 0)
    assert cmd.mode == MODE_NMPC and cmd.solve_ok and not cmd.fallback
    np.testing.assert_allclose(cmd.u, [0.5, 0, 0], atol=1e-6)
    # The same pose with theta_r off by 2 pi is the same pose: same command.
    g.reset()
    again = g.step(np.array([0, 0, 2 * math.pi, 0, 0, 0]), 0)
    np.testing.assert_allclose(again.u, cmd.u, atol=1e-6)


def test_failures_fall_back_to_the_shifted_plan_then_stop(
    good_solver: BaselineSolver, capped_solver: BaselineSolver
) -> None:
    g = Guidance(CFG, REF, solver=good_solver)
    nominal = _drive(g, 10)
    plan = nominal[-1]
    g.solver = capped_solver  # from now on every solve fails
    fallbacks = _drive(g, CFG.max_failures - 1, start=10)
    for i, cmd in enumerate(fallbacks, start=1):
        assert cmd.mode == MODE_FALLBACK and cmd.fallback and not cmd.solve_ok
        assert "Maximum_Iterations" in cmd.status
        np.testing.assert_allclose(cmd.u, plan.u_plan[i])  # shifted previous plan
        assert cmd.consecutive_failures == i
    stops = _drive(g, 8, start=10 + len(fallbacks))
    assert all(c.mode == MODE_STOP for c in stops)
    speeds = [fallbacks[-1].u[0]] + [c.u[0] for c in stops]
    assert np.all(np.diff(speeds) <= 0) and np.all(-np.diff(speeds) <= CFG.dv_max + 1e-12)
    assert stops[-1].u.tolist() == [0.0, 0.0, 0.0]
    # Latched: a good solver does not resume motion until reset().
    g.solver = good_solver
    assert g.step(np.zeros(NX), 40).mode == MODE_STOP
    g.reset()
    assert g.step(np.zeros(NX), 0).mode == MODE_NMPC


def test_failure_without_a_plan_stops_at_once(capped_solver: BaselineSolver) -> None:
    g = Guidance(CFG, REF, solver=capped_solver)
    cmd = g.step(np.zeros(NX), 0, u_applied=np.array([1.0, 0.25, -0.25]))
    assert cmd.mode == MODE_STOP  # ramped towards 0 within the per-step rate limits
    np.testing.assert_allclose(cmd.u, [0.5, 0.25 - CFG.domega_max, -0.25 + CFG.domega_max])


def test_non_finite_solution_is_never_applied(good_solver: BaselineSolver) -> None:
    g = Guidance(CFG, REF, solver=good_solver)
    plan = _drive(g, 5)[-1]
    g.solver = NonFiniteResults(good_solver)
    cmd = g.step(np.zeros(NX), 5)
    assert cmd.mode == MODE_FALLBACK and cmd.status == "non-finite solution"
    assert np.all(np.isfinite(cmd.u))
    np.testing.assert_allclose(cmd.u, plan.u_plan[1])
