"""The guidance controller: plant state in, one safe command out, every sample.

It validates the measurement, maps it to the controller model's state, builds the reference
window, calls the selected NMPC solver and applies the failure policy: a failed or non-finite
solve never yields a command; the shifted previous plan is used instead (flagged), and after
`max_failures` consecutive failures the controller commands a controlled stop (latched until
reset): v_f and the rates ramped to 0 within the per-step rate limits.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controller.config import REGISTERED_SOLVERS, NmpcConfig
from controller.model import NU, NX, STATE_NAMES, plant_to_controller
from controller.ocp import ocp_arrays, reference_window
from controller.reference import ReferencePath
from controller.solver_api import NmpcSolver, SolveResult

# Solvers by name, "module:callable(config) -> NmpcSolver", imported on first use.
SOLVER_REGISTRY: dict[str, str | Callable[[NmpcConfig], NmpcSolver]] = {
    "baseline": "controller.baseline:BaselineSolver",
    "fast": "controller.fast:FastSolver",
}

POSITION_LIMIT = 1e5  # m; anything farther is a corrupt measurement, not a field
YAW_LIMIT = 1e3  # rad; the unwrapped yaw of a plausible run stays far below
ANGLE_LIMIT = math.pi / 2  # rad; |gamma|, |beta|, |phi| at or beyond this are not physical

MODE_NMPC, MODE_FALLBACK, MODE_STOP = "nmpc", "fallback", "stop"


def register_solver(name: str, factory: Callable[[NmpcConfig], NmpcSolver]) -> None:
    SOLVER_REGISTRY[name] = factory
    REGISTERED_SOLVERS.add(name)


def make_solver(config: NmpcConfig) -> NmpcSolver:
    entry = SOLVER_REGISTRY.get(config.solver)
    if entry is None:
        raise ValueError(f"unknown solver {config.solver!r}; known: {sorted(SOLVER_REGISTRY)}")
    if isinstance(entry, str):
        module_name, attr = entry.split(":")
        try:
            entry = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"solver {config.solver!r} is not available ({entry}): {exc}") from exc
    return entry(config)


@dataclass(frozen=True)
class Command:
    """One sample's decision. `u` is always safe to apply."""

    step: int
    u: np.ndarray  # (NU,) [v_f, omega1, omega2]
    mode: str  # "nmpc", "fallback" (shifted previous plan) or "stop" (controlled stop)
    solve_ok: bool  # this sample's solve succeeded (False also when no solve was attempted)
    status: str  # the solver's status word, or why there was no solve
    solve_ms: float
    iterations: int
    consecutive_failures: int
    x_plan: np.ndarray  # (N+1, NX) plan in the controller model's state (NaN if none)
    u_plan: np.ndarray  # (N, NU)

    @property
    def fallback(self) -> bool:
        return self.mode == MODE_FALLBACK


class Guidance:
    """The NMPC controller object used by the closed loop and the Zenoh service."""

    def __init__(
        self,
        config: NmpcConfig,
        reference: ReferencePath | np.ndarray,
        solver: NmpcSolver | None = None,
    ) -> None:
        self.config = config
        states = reference.states() if isinstance(reference, ReferencePath) else reference
        states = np.asarray(states, dtype=float)
        if states.ndim != 2 or states.shape[1] != NX or len(states) == 0:
            raise ValueError(f"reference must have shape (K>0, {NX}), got {states.shape}")
        if not np.all(np.isfinite(states)):
            raise ValueError("reference contains non-finite values")
        self.reference = states
        self.solver = solver if solver is not None else make_solver(config)
        self._du_max = ocp_arrays(config).du_max
        self.reset()

    def reset(self) -> None:
        """Back to rest: no plan, no failures, not stopping; the vehicle is assumed at rest."""
        self.solver.reset()
        self.u_last = np.zeros(NU)
        self._plan: SolveResult | None = None
        self._plan_age = 0
        self.failures = 0
        self.stopping = False

    def step(self, x_plant: np.ndarray, t: int, u_applied: np.ndarray | None = None) -> Command:
        """Command for step t from the plant's trailer-aware state [x_t, y_t, theta_r, gamma, beta, phi].

        u_applied: the command actually in force (default: our own last command), for Δu₀.
        """
        x = validate_plant_state(x_plant)
        if not isinstance(t, int | np.integer) or isinstance(t, bool) or t < 0:
            raise ValueError(f"step index must be an integer >= 0, got {t!r}")
        if u_applied is not None:
            self.u_last = validate_input(u_applied, "u_applied")
        if self.stopping:
            return self._stop(int(t), "stopping (latched)", 0.0, 0)
        z = plant_to_controller(self.config.vehicle, self.config.model, x)
        window = reference_window(self.reference, int(t), self.config.N)
        z[2] += (
            2 * math.pi * round((window[0, 2] - z[2]) / (2 * math.pi))
        )  # yaw on the path's branch
        result = self._solve(z, window)
        if result.ok:
            return self._accept(int(t), result)
        return self._fail(int(t), result)

    def standstill(self, t: int, status: str) -> Command:
        """A stop command (ramped within the rate limits) that does not latch: no state yet."""
        return self._stop(int(t), status, 0.0, 0)

    # -- policy ---------------------------------------------------------------------------
    def _solve(self, z: np.ndarray, window: np.ndarray) -> SolveResult:
        try:
            result = self.solver.solve(z, window, self.u_last.copy())
        except (RuntimeError, ArithmeticError, ValueError) as exc:
            return _failed(f"solver error: {exc}", self.config.N)
        finite = all(np.all(np.isfinite(a)) for a in (result.u, result.x_plan, result.u_plan))
        if result.ok and not finite:
            return _failed("non-finite solution", self.config.N, result.solve_ms)
        return result

    def _accept(self, t: int, result: SolveResult) -> Command:
        self._plan, self._plan_age, self.failures = result, 0, 0
        return self._issue(t, result.u, MODE_NMPC, True, result)

    def _fail(self, t: int, result: SolveResult) -> Command:
        self.failures += 1
        if self.failures >= self.config.max_failures or self._plan is None:
            self.stopping = True
            return self._stop(
                t,
                f"stop after {self.failures} failure(s): {result.status}",
                result.solve_ms,
                result.iterations,
            )
        self._plan_age += 1
        plan = self._plan
        age = min(self._plan_age, self.config.N - 1)
        u = _rate_limited(plan.u_plan[age], self.u_last, self._du_max)
        x_plan = np.vstack([plan.x_plan[age:], np.repeat(plan.x_plan[-1:], age, axis=0)])
        u_plan = np.vstack([plan.u_plan[age:], np.repeat(plan.u_plan[-1:], age, axis=0)])
        shifted = SolveResult(
            False, u, x_plan, u_plan, result.status, result.solve_ms, result.iterations
        )
        return self._issue(t, u, MODE_FALLBACK, False, shifted)

    def _stop(self, t: int, status: str, solve_ms: float, iterations: int) -> Command:
        u = _rate_limited(np.zeros(NU), self.u_last, self._du_max)
        N = self.config.N
        record = SolveResult(
            False, u, np.full((N + 1, NX), np.nan), np.zeros((N, NU)), status, solve_ms, iterations
        )
        return self._issue(t, u, MODE_STOP, False, record)

    def _issue(self, t: int, u: np.ndarray, mode: str, ok: bool, r: SolveResult) -> Command:
        self.u_last = np.array(u, dtype=float)
        return Command(
            t,
            self.u_last.copy(),
            mode,
            ok,
            r.status,
            r.solve_ms,
            r.iterations,
            self.failures,
            r.x_plan,
            r.u_plan,
        )


def _rate_limited(target: np.ndarray, last: np.ndarray, du_max: np.ndarray) -> np.ndarray:
    return last + np.clip(target - last, -du_max, du_max)


def _failed(status: str, N: int, solve_ms: float = 0.0) -> SolveResult:
    return SolveResult(
        False,
        np.full(NU, np.nan),
        np.full((N + 1, NX), np.nan),
        np.full((N, NU), np.nan),
        status,
        solve_ms,
        0,
    )


def validate_plant_state(x_plant: np.ndarray) -> np.ndarray:
    """The plant's 6-vector, or a ValueError naming what is wrong with it."""
    try:
        x = np.asarray(x_plant, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"plant state is not numeric: {exc}") from exc
    if x.shape != (NX,):
        raise ValueError(f"plant state must have shape ({NX},) {STATE_NAMES}, got {x.shape}")
    for name, value in zip(STATE_NAMES, x, strict=True):
        if not math.isfinite(value):
            raise ValueError(f"plant state {name} is not finite: {value}")
    if np.any(np.abs(x[:2]) > POSITION_LIMIT):
        raise ValueError(f"plant position {x[:2]} beyond ±{POSITION_LIMIT:g} m")
    if abs(x[2]) > YAW_LIMIT:
        raise ValueError(f"plant theta_r = {x[2]} rad beyond ±{YAW_LIMIT:g} rad")
    for i in (3, 4, 5):
        if abs(x[i]) >= ANGLE_LIMIT:
            raise ValueError(f"plant {STATE_NAMES[i]} = {x[i]:.4g} rad is beyond ±pi/2")
    return x


def validate_input(u: np.ndarray, name: str = "u") -> np.ndarray:
    try:
        arr = np.asarray(u, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} is not numeric: {exc}") from exc
    if arr.shape != (NU,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be {NU} finite numbers [v_f, omega1, omega2], got {u!r}")
    return arr
