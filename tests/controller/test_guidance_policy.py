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

CFG = NmpcConfig(N=15, max_failures=3, reference="time")  # short: ~0.1 s a solve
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


class Scripted:
    """Fault injection around the real solver: call i fails as `script(i)` says ("raise",
    "fail" for a reported failure, an exception instance to raise), else the real solve."""

    def __init__(self, inner: BaselineSolver, script: dict[int, object]) -> None:
        self.inner, self.script, self.calls = inner, script, 0

    def solve(self, x0: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        action = self.script.get(self.calls)
        self.calls += 1
        if isinstance(action, BaseException):
            raise action
        r = self.inner.solve(x0, x_ref, u_prev)
        if action == "fail":
            return SolveResult(False, r.u, r.x_plan, r.u_plan, "Infeasible", r.solve_ms, 3)
        return r

    def reset(self) -> None:
        self.inner.reset()


SHORT = NmpcConfig(N=6, max_failures=5, reference="time")  # the largest K a 6-step plan allows


@pytest.fixture(scope="module")
def short_solver() -> BaselineSolver:
    return BaselineSolver(SHORT)


def test_fallback_walks_the_plan_up_to_the_last_allowed_age(short_solver: BaselineSolver) -> None:
    script = dict.fromkeys(range(3, 3 + SHORT.max_failures), "fail")
    g = Guidance(SHORT, REF, solver=Scripted(short_solver, script))
    plan = _drive(g, 3)[-1]
    fallbacks = _drive(g, SHORT.max_failures - 1, start=3)
    for age, cmd in enumerate(fallbacks, start=1):
        assert cmd.mode == MODE_FALLBACK and cmd.consecutive_failures == age
        np.testing.assert_allclose(cmd.u, plan.u_plan[age])
        np.testing.assert_allclose(cmd.x_plan[: SHORT.N + 1 - age], plan.x_plan[age:])
        np.testing.assert_allclose(cmd.x_plan[SHORT.N + 1 - age :], plan.x_plan[-1:].repeat(age, 0))
        assert cmd.x_plan.shape == plan.x_plan.shape and cmd.u_plan.shape == plan.u_plan.shape
    assert _drive(g, 1, start=3 + len(fallbacks))[0].mode == MODE_STOP  # the K-th failure


def test_fallback_and_stop_ramp_from_the_applied_input_not_our_last_command(
    good_solver: BaselineSolver,
) -> None:
    g = Guidance(CFG, REF, solver=Scripted(good_solver, {5: "fail", 6: "fail", 7: "fail"}))
    plan = _drive(g, 5)[-1]
    applied = np.array([0.0, 0.2, -0.2])  # far from the plan: the ECU held something else
    assert plan.u_plan[1][0] > CFG.dv_max  # so the fallback's first step must be rate-limited
    cmd = g.step(np.zeros(NX), 5, u_applied=applied)
    assert cmd.mode == MODE_FALLBACK
    du = np.array([CFG.dv_max, CFG.domega_max, CFG.domega_max])
    np.testing.assert_allclose(cmd.u, applied + np.clip(plan.u_plan[1] - applied, -du, du))
    assert cmd.u[0] == pytest.approx(CFG.dv_max)  # the limit, not the plan's speed
    g.step(np.zeros(NX), 6)
    applied = np.array([1.6, 0.2, -0.2])
    stop = g.step(np.zeros(NX), 7, u_applied=applied)
    assert stop.mode == MODE_STOP
    np.testing.assert_allclose(stop.u, applied - np.clip(applied, -du, du))


def test_fail_succeed_fail_uses_the_newest_plan_and_a_fresh_count(
    good_solver: BaselineSolver,
) -> None:
    g = Guidance(CFG, REF, solver=Scripted(good_solver, {3: "fail", 4: "fail", 6: "fail"}))
    first = _drive(g, 3)[-1]
    f1, f2, ok, f3 = _drive(g, 4, start=3)
    assert [c.mode for c in (f1, f2, ok, f3)] == [
        MODE_FALLBACK,
        MODE_FALLBACK,
        MODE_NMPC,
        MODE_FALLBACK,
    ]
    assert [c.consecutive_failures for c in (f1, f2, ok, f3)] == [1, 2, 0, 1]
    np.testing.assert_allclose(f2.u, first.u_plan[2])
    np.testing.assert_allclose(f3.u, ok.u_plan[1])  # age 1 of the new plan, not age 3 of the old
    np.testing.assert_allclose(f3.x_plan[:-1], ok.x_plan[1:])  # (u is flat once at speed)
    assert f3.status == "Infeasible" and ok.solve_ok


@pytest.mark.parametrize(
    "error", [RuntimeError("casadi died"), ZeroDivisionError("x/0"), ValueError("bad shape")]
)
def test_a_raising_solver_is_a_failed_solve(good_solver: BaselineSolver, error: Exception) -> None:
    g = Guidance(CFG, REF, solver=Scripted(good_solver, {2: error}))
    plan = _drive(g, 2)[-1]
    cmd = g.step(np.zeros(NX), 2)
    assert cmd.mode == MODE_FALLBACK and not cmd.solve_ok
    assert cmd.status == f"solver error: {error}" and cmd.consecutive_failures == 1
    np.testing.assert_allclose(cmd.u, plan.u_plan[1])


def test_a_raising_solver_before_any_plan_stops() -> None:
    g = Guidance(CFG, REF, solver=Scripted(BaselineSolver(CFG), {0: RuntimeError("boom")}))
    cmd = g.step(np.zeros(NX), 0, u_applied=np.array([0.3, 0.0, 0.0]))
    assert cmd.mode == MODE_STOP and "boom" in cmd.status and g.stopping
    np.testing.assert_allclose(cmd.u, [0.0, 0.0, 0.0])
    assert np.all(np.isnan(cmd.x_plan)) and np.all(cmd.u_plan == 0.0)


def test_stop_is_reached_exactly_at_max_failures(good_solver: BaselineSolver) -> None:
    script = dict.fromkeys(range(2, 2 + CFG.max_failures), "fail")
    g = Guidance(CFG, REF, solver=Scripted(good_solver, script))
    _drive(g, 2)
    modes = [c.mode for c in _drive(g, CFG.max_failures, start=2)]
    assert modes == [MODE_FALLBACK] * (CFG.max_failures - 1) + [MODE_STOP]
