"""What every NMPC solver (baseline IPOPT, fast) offers, so the controller can swap them."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class SolveResult:
    """One solve. `ok` is False for a failed or non-finite solve: then `u` must not be applied."""

    ok: bool
    u: np.ndarray  # (NU,) first input of the plan
    x_plan: np.ndarray  # (N+1, NX) predicted states, x_plan[0] = x0
    u_plan: np.ndarray  # (N, NU) planned inputs
    status: str  # solver's own word ("Solve_Succeeded", "rti", "Infeasible_Problem_Detected", ...)
    solve_ms: float  # wall time of this solve
    iterations: int


class NmpcSolver(Protocol):
    """x0 and the reference are in the controller model's state order (NX = 6)."""

    def solve(self, x0: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        """x_ref: (N+1, NX) reference for nodes 0..N; u_prev: last applied input (for Δu₀)."""
        ...

    def reset(self) -> None:
        """Forget the warm start (e.g. after a jump in the measurement)."""
        ...
