"""The optimal control problem shared by every solver: weights, bounds, costs, reference windows.

Paper §4 as the authors coded it: stage cost (x - x_ref)' Q (x - x_ref) + u' R u (u_ref = 0),
terminal cost with P, bounds on gamma and phi for nodes 1..N (node 0 is the measurement), input
bounds and per-step rate limits with Δu_0 taken against the last applied command.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from controller.config import NmpcConfig
from controller.model import NU, NX, body_positions, controller_dynamics

GAMMA, PHI = 3, 5  # indices of the bounded angles in both controller models' states


@dataclass(frozen=True)
class OcpArrays:
    """Everything numeric about the OCP, as arrays (state order of the controller model)."""

    Q: np.ndarray  # (NX,) diagonal
    P: np.ndarray  # (NX,)
    R: np.ndarray  # (NU,)
    x_lb: np.ndarray  # (NX,) bounds for nodes 1..N (node 0 is free: it is fixed by x0)
    x_ub: np.ndarray
    u_lb: np.ndarray  # (NU,)
    u_ub: np.ndarray
    du_max: np.ndarray  # (NU,) per-step |u_k - u_{k-1}|, with u_{-1} the last applied command


def ocp_arrays(config: NmpcConfig) -> OcpArrays:
    x_ub = np.full(NX, np.inf)
    x_ub[GAMMA], x_ub[PHI] = config.gamma_max, config.phi_max
    u_ub = np.array([config.v_max, config.omega_max, config.omega_max])
    return OcpArrays(
        Q=np.asarray(config.Q, dtype=float),
        P=np.asarray(config.P, dtype=float),
        R=np.asarray(config.R, dtype=float),
        x_lb=-x_ub,
        x_ub=x_ub,
        u_lb=-u_ub,
        u_ub=u_ub,
        du_max=np.array([config.dv_max, config.domega_max, config.domega_max]),
    )


def model_function(config: NmpcConfig) -> ca.Function:
    """f(x, u) of the configured controller model (trailer-aware or tractor-only)."""
    return controller_dynamics(config.vehicle, config.model)


def stage_cost(config: NmpcConfig) -> ca.Function:
    """l(x, x_ref, u) = (x - x_ref)' Q (x - x_ref) + u' R u."""
    a = ocp_arrays(config)
    x, xr, u = ca.SX.sym("x", NX), ca.SX.sym("x_ref", NX), ca.SX.sym("u", NU)
    e = x - xr
    cost = ca.dot(a.Q * e, e) + ca.dot(a.R * u, u)
    return ca.Function("l", [x, xr, u], [cost], ["x", "x_ref", "u"], ["l"])


def terminal_cost(config: NmpcConfig) -> ca.Function:
    """V(x, x_ref) = (x - x_ref)' P (x - x_ref)."""
    p = ocp_arrays(config).P
    x, xr = ca.SX.sym("x", NX), ca.SX.sym("x_ref", NX)
    e = x - xr
    return ca.Function("V", [x, xr], [ca.dot(p * e, e)], ["x", "x_ref"], ["V"])


def obstacle_function(config: NmpcConfig) -> ca.Function | None:
    """h(x) >= 0 for every (obstacle, body) pair, or None without obstacles."""
    if not config.obstacles:
        return None
    x = ca.SX.sym("x", NX)
    bodies = body_positions(config.vehicle, config.model)
    levels = [o.level(bodies[b](x)) for o in config.obstacles for b in o.bodies]
    return ca.Function("h_obstacles", [x], [ca.vertcat(*levels)], ["x"], ["h"])


def reference_window(ref_states: np.ndarray, t: int, N: int) -> np.ndarray:
    """(N+1, NX) window: node i at step t gets reference sample t+i; past the end, the last."""
    ref = np.asarray(ref_states, dtype=float)
    if ref.ndim != 2 or ref.shape[1] != NX or ref.shape[0] == 0:
        raise ValueError(f"reference states must have shape (K>0, {NX}), got {ref.shape}")
    if not isinstance(t, int | np.integer) or t < 0:
        raise ValueError(f"step index must be an integer >= 0, got {t!r}")
    idx = np.minimum(np.arange(t, t + N + 1), ref.shape[0] - 1)
    return ref[idx]
