"""Fast NMPC: real-time iteration (RTI) on the baseline's optimal control problem.

Same cost, bounds, rate limits and obstacles as the baseline (controller/ocp.py); multiple
shooting with RK4 instead of collocation (one-step difference ~1e-7, invisible in tracking). Each
sample runs one SQP step: the *preparation* linearises the shifted previous solution against the
reference (Jacobians, exact Lagrangian Hessian convexified per stage) before the measurement is
needed; the *feedback* fixes the measured state and solves one structured QP with HPIPM.
The exact Hessian matters: the paper's cost penalises v_f^2 (u_ref = 0), so the optimum carries
large gap multipliers, and the Gauss-Newton Hessian (which drops their curvature) oscillates.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from controller.config import NmpcConfig
from controller.fast_qp import StructuredQp
from controller.fast_stage import rk4
from controller.ocp import dims, model_function
from controller.solver_api import SolveResult

HESSIANS = ("exact", "gauss-newton")


@dataclass(frozen=True)
class FastOptions:
    """Tuning of the real-time iteration (never of the problem it solves)."""

    rk4_steps: int = 1  # RK4 substeps per sample
    hessian: str = "exact"  # "exact" (convexified per stage) or "gauss-newton"
    eig_floor: float = 1e-4  # smallest eigenvalue kept in a stage Hessian block
    sqp_iterations: int = 1  # SQP steps per sample (1 = pure RTI)
    hpipm_mode: str = "speed_abs"
    hpipm_iter_max: int = 50
    jit: bool = True  # compile the stage derivatives with the system C compiler

    def __post_init__(self) -> None:
        if self.hessian not in HESSIANS:
            raise ValueError(f"FastOptions.hessian must be one of {HESSIANS}, got {self.hessian!r}")
        for name in ("rk4_steps", "sqp_iterations", "hpipm_iter_max"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"FastOptions.{name} must be an integer >= 1, got {value!r}")
        if not isinstance(self.eig_floor, float) or not 0 < self.eig_floor < np.inf:
            raise ValueError(f"FastOptions.eig_floor must be a float > 0, got {self.eig_floor!r}")
        if self.hpipm_mode not in ("speed_abs", "speed", "balance", "robust"):
            raise ValueError(f"FastOptions.hpipm_mode unknown: {self.hpipm_mode!r}")


class FastSolver:
    """NmpcSolver by RTI. `solve` = `prepare` + `feedback`; a caller may split them in time."""

    def __init__(self, config: NmpcConfig, options: FastOptions | None = None) -> None:
        self.config = config
        self.options = options or FastOptions()
        self.N = config.N
        self.nx, self.nu, self.nr = dims(config)
        self._F = rk4(model_function(config), config.Ts, self.options.rk4_steps)
        self._qp = StructuredQp(
            config,
            self.options.rk4_steps,
            self.options.hpipm_mode,
            self.options.hpipm_iter_max,
            self.options.jit,
            self.options.eig_floor,
        )
        self.last_prepare_ms = 0.0
        self.last_feedback_ms = 0.0
        self.reset()

    def reset(self) -> None:
        self._x: np.ndarray | None = None  # (N+1, NX) primal guess
        self._u = np.zeros((self.N, self.nu))
        self._pi = np.zeros((self.N, self.nx))  # gap multipliers
        self._mu = np.zeros((self.N + 1, self._qp.nh))  # obstacle multipliers

    def warm_start(self, x_plan: np.ndarray, u_plan: np.ndarray) -> None:
        """Start the next solve from a given plan (e.g. another solver's), multipliers zero."""
        x_plan = np.asarray(x_plan, dtype=float)
        u_plan = np.asarray(u_plan, dtype=float)
        if x_plan.shape != (self.N + 1, self.nx) or u_plan.shape != (self.N, self.nu):
            raise ValueError(
                f"warm_start needs ({self.N + 1}, {self.nx}) and ({self.N}, {self.nu}) plans"
            )
        if not (_finite(x_plan) and _finite(u_plan)):
            raise ValueError("warm_start: the plan must be finite")
        self.reset()
        self._x, self._u = x_plan.copy(), u_plan.copy()

    # -- the two phases ---------------------------------------------------------------------

    def prepare(self, x_ref: np.ndarray, u_prev: np.ndarray) -> None:
        """Linearise the guess against x_ref; u_prev (our own last command) is known already."""
        t0 = time.perf_counter()
        if self._x is None:
            raise RuntimeError("FastSolver.prepare needs a guess: call solve() first")
        exact = self.options.hessian == "exact"
        pi = self._pi if exact else np.zeros_like(self._pi)
        mu = self._mu if exact else np.zeros_like(self._mu)
        self._qp.prepare(self._x, self._u, pi, mu, x_ref, u_prev)
        self.last_prepare_ms = (time.perf_counter() - t0) * 1e3

    def feedback(self, x0: np.ndarray) -> tuple[bool, int]:
        """Fix the measured state, solve the prepared QP, take the full step."""
        t0 = time.perf_counter()
        sol = self._qp.solve(x0 - self._x[0])
        ok = sol is not None
        if ok:
            x_new, u_new = self._x + sol.dx, self._u + sol.du
            ok = bool(np.all(np.isfinite(x_new)) and np.all(np.isfinite(u_new)))
            if ok:
                self._x, self._u, self._pi, self._mu = x_new, u_new, sol.pi, sol.mu
                self._x[0] = x0
            else:
                self._qp.status = "non-finite step"
        self.last_feedback_ms = (time.perf_counter() - t0) * 1e3
        return ok, (sol.iterations if sol is not None else 0)

    # -- NmpcSolver -------------------------------------------------------------------------

    def solve(self, x0: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        t0 = time.perf_counter()
        x0, x_ref, u_prev = self._checked(x0, x_ref, u_prev)
        bad = [n for n, v in (("x0", x0), ("x_ref", x_ref), ("u_prev", u_prev)) if not _finite(v)]
        if bad:
            return self._failure(f"non-finite {', '.join(bad)}", t0)
        if self._x is None:
            self._x = np.tile(x0, (self.N + 1, 1))
        iterations = 0
        for _ in range(self.options.sqp_iterations):
            self.prepare(x_ref, u_prev)
            ok, its = self.feedback(x0)
            iterations += its
            if not ok:
                return self._failure(self._qp.status, t0)
        x_plan, u_plan = self._x.copy(), self._u.copy()
        self._shift()
        ms = (time.perf_counter() - t0) * 1e3
        return SolveResult(True, u_plan[0].copy(), x_plan, u_plan, "rti", ms, iterations)

    # -- internals ----------------------------------------------------------------------------

    def _checked(
        self, x0: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        x_ref = np.asarray(x_ref, dtype=float)
        u_prev = np.asarray(u_prev, dtype=float).reshape(-1)
        nx, nu, nr = self.nx, self.nu, self.nr
        if x0.shape != (nx,) or u_prev.shape != (nu,) or x_ref.shape != (self.N + 1, nr):
            raise ValueError(
                f"FastSolver.solve needs x0 ({nx},), x_ref ({self.N + 1}, {nr}), u_prev ({nu},); "
                f"got {x0.shape}, {x_ref.shape}, {u_prev.shape}"
            )
        return x0, x_ref, u_prev

    def _shift(self) -> None:
        """Warm start for the next sample: drop node 0, extend by simulating the last input."""
        x_end = np.asarray(self._F(self._x[-1], self._u[-1])).reshape(-1)
        self._x = np.vstack([self._x[1:], x_end])
        self._u = np.vstack([self._u[1:], self._u[-1:]])
        self._pi = np.vstack([self._pi[1:], self._pi[-1:]])
        self._mu = np.vstack([self._mu[1:], self._mu[-1:]])

    def _failure(self, status: str, t0: float) -> SolveResult:
        """ok=False with a finite (zero) input that must not be applied; guess reset if broken."""
        if self._x is not None and not (_finite(self._x) and _finite(self._u)):
            self.reset()
        ms = (time.perf_counter() - t0) * 1e3
        return SolveResult(
            False, np.zeros(self.nu), np.zeros((0, self.nx)), np.zeros((0, self.nu)), status, ms, 0
        )


def _finite(a: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(a)))
