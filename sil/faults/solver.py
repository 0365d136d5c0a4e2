"""A failing NMPC solver for the solver-failure fault: the real solver, except on chosen calls,
where it raises or returns non-finite numbers flagged ok (the worst lie a solver can tell).
Registered under its own name only inside a fault run (never at import)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from controller.config import REGISTERED_SOLVERS, NmpcConfig
from controller.guidance import SOLVER_REGISTRY, make_solver, register_solver
from controller.solver_api import NmpcSolver, SolveResult

FAILING_SOLVER = "failing-fast"


class FailingSolver:
    def __init__(self, inner: NmpcSolver, fails: Callable[[int], str | None]) -> None:
        self.inner, self.fails = inner, fails
        self.calls = 0
        self.failed_calls: list[int] = []

    def reset(self) -> None:
        self.inner.reset()

    def solve(self, x0: np.ndarray, ref: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        call, self.calls = self.calls, self.calls + 1
        kind = self.fails(call)
        if kind is None:
            return self.inner.solve(x0, ref, u_prev)
        self.failed_calls.append(call)
        if kind == "raise":
            raise RuntimeError(f"injected solver failure at call {call}")
        result = self.inner.solve(x0, ref, u_prev)
        return SolveResult(
            True,
            np.full_like(result.u, np.nan),
            result.x_plan,
            result.u_plan,
            "injected non-finite solution",
            result.solve_ms,
            result.iterations,
        )

    def __getattr__(self, name: str) -> object:
        return getattr(self.inner, name)


def register_failing_solver(
    fails: Callable[[int], str | None], inner: str = "fast"
) -> list[FailingSolver]:
    """Register FAILING_SOLVER; returns the list that collects every instance made."""
    made: list[FailingSolver] = []

    def factory(config: NmpcConfig) -> NmpcSolver:
        solver = FailingSolver(make_solver(_with_solver(config, inner)), fails)
        made.append(solver)
        return solver  # type: ignore[return-value]

    register_solver(FAILING_SOLVER, factory)
    return made


def unregister_failing_solver() -> None:
    SOLVER_REGISTRY.pop(FAILING_SOLVER, None)
    REGISTERED_SOLVERS.discard(FAILING_SOLVER)


def _with_solver(config: NmpcConfig, name: str) -> NmpcConfig:
    import dataclasses

    return dataclasses.replace(config, solver=name)
