"""The optimal control problem shared by every solver: weights, bounds, costs, reference windows.

Two formulations (NmpcConfig.reference):
- "time", paper §4 as the authors coded it: stage cost (x - x_ref)' Q (x - x_ref) + u' R u
  (u_ref = 0) against the reference sample t + i at node i, terminal cost with P. With
  speed_feedforward, u_ref = (v_ref, 0, 0): each node's reference row carries the front speed
  v_ref the reference needs there (a seventh column, controller/steady_turn.py).
- "path" (model-predictive contouring): the state gains the progress s along the path, the input
  its rate v_s. Each node gets the path linearised at a guessed progress s_bar (point, yaw,
  curvature, speed cap; controller/path_table.py); the cost penalises the contouring (lateral) and
  lag (along-path) errors of the controlled point, the yaw error, the angles (their weights
  fading with the path's curvature: a curve needs them), and v_s against the
  planned speed at s, which is also its upper bound: speed by position, never by the clock.
Both: bounds on gamma, beta and phi for nodes 1..N (node 0 is the measurement), input bounds
(v_f >= 0 unless reversing is allowed) and per-step rate limits with Δu_0 against the last
applied command.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from controller.config import NmpcConfig
from controller.model import NU, NX, body_positions, controller_dynamics, lagged_xdot
from controller.path_table import NR

GAMMA, BETA, PHI = 3, 4, 5  # indices of the bounded angles in both controller models' states
PROGRESS, PROGRESS_RATE = NX, NU  # indices of s (state) and v_s (input), path formulation
PATH_VF_WEIGHT = 1.0  # v_f^2 weight of the path formulation (the paper's 25 holds the vehicle back)
STANDSTILL_SPEED = 0.2  # m/s; below about this speed steering costs extra (path formulation)
POINT_SPEED_WEIGHT = 500.0  # (controlled point's speed - progress rate)^2 (path formulation)
# m/s; v_s's bound sits this far above the cap it is drawn to: with the target on the bound, the
# bound was weakly active at every node of a row (zero slack, zero multiplier), a degenerate QP
# on which HPIPM needed twice the time formulation's iterations (10 against 5)
CAP_MARGIN = 0.02
# 1/m; the angle weights fade as 1 / (1 + (kappa / this)^2) with the path's curvature at s_bar.
# The angles are weighted against straight (0), but a curve needs them: the trailer axle on
# R = 2.3 m (narrow-rows' bulbs, the feasible minimum) needs beta 40 deg and at best gamma 20,
# phi 21.5 deg: 26.7 per node at full weight, above the 21 that standing costs (the speed
# deficit at v_turn 1 m/s), so standing at a bulb's entry was the optimum (IPOPT's too).
# Rows (kappa = 0) keep the paper's weights; the paper field's R = 5 m turns keep half.
ANGLE_FADE_CURVATURE = 0.2


LAG_STATES = 3  # gamma_cmd, phi_cmd, v_act: the servo states of a lagged model (config.lags)


def dims(config: NmpcConfig) -> tuple[int, int, int]:
    """(state, input, per-node reference) sizes of the configured formulation."""
    lag = LAG_STATES if config.lagged else 0
    if config.reference == "path":
        return NX + 1 + lag, NU + 1, NR
    return NX + lag, NU, NX + (1 if config.speed_feedforward else 0)


def lag_index(config: NmpcConfig) -> int:
    """Where the servo states start in the OCP state (after the progress s, if any)."""
    return NX + (1 if config.reference == "path" else 0)


@dataclass(frozen=True)
class OcpArrays:
    """Everything numeric about the OCP, as arrays (state order of the controller model)."""

    Q: np.ndarray  # (NX,) diagonal
    P: np.ndarray  # (NX,)
    R: np.ndarray  # (NU,)
    x_lb: np.ndarray  # (nx,) bounds for nodes 1..N (node 0 is free: it is fixed by x0)
    x_ub: np.ndarray
    u_lb: np.ndarray  # (nu,); the path formulation's v_s cap comes per node (input_bounds)
    u_ub: np.ndarray
    du_max: np.ndarray  # (nu,) per-step |u_k - u_{k-1}|, with u_{-1} the last applied command


def ocp_arrays(config: NmpcConfig) -> OcpArrays:
    x_ub = np.full(NX, np.inf)
    x_ub[GAMMA], x_ub[PHI] = config.gamma_max, config.phi_max
    if config.reference == "path":  # the time formulation stays exactly the paper's
        x_ub[BETA] = config.beta_max
    u_ub = np.array([config.v_max, config.omega_max, config.omega_max])
    u_lb = -u_ub
    if not config.allow_reverse:
        u_lb[0] = 0.0
    du_max = np.array([config.dv_max, config.domega_max, config.domega_max])
    x_lb = -x_ub
    if config.reference == "path":  # s is free; 0 <= v_s <= cap (cap per node)
        x_lb, x_ub = np.append(x_lb, -np.inf), np.append(x_ub, np.inf)
        u_lb, u_ub = np.append(u_lb, 0.0), np.append(u_ub, config.v_max)
        du_max = np.append(du_max, config.progress_dv_max)
    if config.lagged:  # the servo states are free
        free = np.full(LAG_STATES, np.inf)
        x_lb, x_ub = np.append(x_lb, -free), np.append(x_ub, free)
    return OcpArrays(
        Q=np.asarray(config.Q, dtype=float),
        P=np.asarray(config.P, dtype=float),
        R=np.asarray(config.R, dtype=float),
        x_lb=x_lb,
        x_ub=x_ub,
        u_lb=u_lb,
        u_ub=u_ub,
        du_max=du_max,
    )


def model_function(config: NmpcConfig) -> ca.Function:
    """f(x, u) of the configured controller model (trailer-aware or tractor-only), with
    ds/dt = v_s appended in the path formulation and the servo states after that if lagged."""
    f = controller_dynamics(config.vehicle, config.model)
    if config.reference != "path" and not config.lagged:
        return f  # the paper's model, as it was
    nx, nu, _ = dims(config)
    x, u = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
    xdot = [vehicle_xdot(config, x, u)]
    if config.reference == "path":
        xdot.append(u[NU])
    if config.lagged:
        lag = x[lag_index(config) : lag_index(config) + LAG_STATES]
        xdot.append(lagged_xdot(f, x[:NX], lag, u[:NU], config.lags)[1])
    name = "f_path" if config.reference == "path" else "f_lagged"
    return ca.Function(name, [x, u], [ca.vertcat(*xdot)], ["x", "u"], ["xdot"])


def vehicle_xdot(config: NmpcConfig, x: ca.SX, u: ca.SX) -> ca.SX:
    """d/dt of the six vehicle states of an OCP state x under the OCP input u: through the
    servos if lagged (the vehicle feels what they deliver), else under the command itself."""
    f = controller_dynamics(config.vehicle, config.model)
    if not config.lagged:
        return f(x[:NX], u[:NU])
    lag = x[lag_index(config) : lag_index(config) + LAG_STATES]
    return lagged_xdot(f, x[:NX], lag, u[:NU], config.lags)[0]


def input_bounds(config: NmpcConfig) -> ca.Function:
    """(r) -> (u_lb, u_ub) of one node: constant, except the path formulation's v_s bound,
    CAP_MARGIN above the speed cap r[5] (and never above v_max)."""
    a = ocp_arrays(config)
    nr = dims(config)[2]
    r = ca.SX.sym("r", nr)
    ub = ca.SX(ca.DM(a.u_ub))
    if config.reference == "path":
        ub[PROGRESS_RATE] = ca.fmin(ca.fmax(r[5], 0.0) + CAP_MARGIN, config.v_max)
    return ca.Function("u_bounds", [r], [ca.DM(a.u_lb), ub], ["r"], ["lb", "ub"])


def _path_errors(x: ca.SX, r: ca.SX) -> ca.SX:
    """[contouring, lag, yaw] errors of the controlled point against the linearised path."""
    px, py, yaw, kappa, s_bar = r[0], r[1], r[2], r[3], r[4]
    dx, dy = x[0] - px, x[1] - py
    ds = x[PROGRESS] - s_bar
    contour = -ca.sin(yaw) * dx + ca.cos(yaw) * dy
    lag = ca.cos(yaw) * dx + ca.sin(yaw) * dy - ds
    return ca.vertcat(contour, lag, x[2] - (yaw + kappa * ds))


def _point_speed(config: NmpcConfig, x: ca.SX, u: ca.SX, path_yaw: ca.SX) -> ca.SX:
    """The controlled point's own speed along the path's direction (m/s): linear in its
    velocity, so also informative at rest (a norm's gradient vanishes at standstill).

    v_s <= cap bounds the progress rate only; while the tractor unwinds at a turn's end the
    trailer runs ahead of its progress, faster than the cap, unless its speed is tied to v_s."""
    xdot = vehicle_xdot(config, x, u)
    return ca.cos(path_yaw) * xdot[0] + ca.sin(path_yaw) * xdot[1]


def _path_state_cost(config: NmpcConfig, weights: np.ndarray, x: ca.SX, r: ca.SX) -> ca.SX:
    e = _path_errors(x, r)
    angles = x[GAMMA : PHI + 1]
    fade = 1.0 / (1.0 + (r[3] / ANGLE_FADE_CURVATURE) ** 2)  # r[3]: the path's curvature
    return (
        config.contour_weight * e[0] ** 2
        + config.lag_weight * e[1] ** 2
        + weights[2] * e[2] ** 2
        + fade * ca.dot(weights[GAMMA : PHI + 1] * angles, angles)
    )


def stage_cost(config: NmpcConfig) -> ca.Function:
    """time: l = (x - x_ref)' Q (x - x_ref) + u' R u; path: see the module docstring."""
    a = ocp_arrays(config)
    nx, nu, nr = dims(config)
    x, xr, u = ca.SX.sym("x", nx), ca.SX.sym("x_ref", nr), ca.SX.sym("u", nu)
    if config.reference == "path":
        omega = u[1:NU]
        calm = STANDSTILL_SPEED**2 / (STANDSTILL_SPEED**2 + u[0] ** 2)
        cost = (
            _path_state_cost(config, a.Q, x, xr)
            + POINT_SPEED_WEIGHT * (_point_speed(config, x, u, xr[2]) - u[PROGRESS_RATE]) ** 2
            + config.speed_weight * (u[PROGRESS_RATE] - xr[5]) ** 2
            + PATH_VF_WEIGHT * (u[0] - xr[5]) ** 2  # light: the lag cost sets v_f in turns
            + ca.dot(a.R[1:] * omega, omega)
            + config.standstill_steer_weight * calm * ca.dot(omega, omega)
        )
    else:
        e = _vehicle(config, x) - xr[:NX]
        du = u - _input_reference(config, xr) if config.speed_feedforward else u
        cost = ca.dot(a.Q * e, e) + ca.dot(a.R * du, du)
    return ca.Function("l", [x, xr, u], [cost], ["x", "x_ref", "u"], ["l"])


def _input_reference(config: NmpcConfig, xr: ca.SX) -> ca.SX:
    """u_ref = (v_ref, 0, 0) of a time-formulation node with speed_feedforward (the paper's
    is 0: without the option the cost is u' R u, the very expression of the paper's)."""
    return ca.vertcat(xr[NX], ca.SX.zeros(NU - 1))


def _vehicle(config: NmpcConfig, x: ca.SX) -> ca.SX:
    """The six vehicle states of an OCP state (the servo states carry no cost)."""
    return x[:NX] if config.lagged else x


def terminal_cost(config: NmpcConfig) -> ca.Function:
    """V(x, x_ref) = (x - x_ref)' P (x - x_ref), or the path errors weighted alike."""
    p = ocp_arrays(config).P
    nx, _, nr = dims(config)
    x, xr = ca.SX.sym("x", nx), ca.SX.sym("x_ref", nr)
    if config.reference == "path":
        cost = _path_state_cost(config, p, x, xr)
    else:
        e = _vehicle(config, x) - xr[:NX]
        cost = ca.dot(p * e, e)
    return ca.Function("V", [x, xr], [cost], ["x", "x_ref"], ["V"])


def obstacle_function(config: NmpcConfig) -> ca.Function | None:
    """h(x) >= 0 for every (obstacle, body) pair, or None without obstacles."""
    if not config.obstacles:
        return None
    x = ca.SX.sym("x", dims(config)[0])
    bodies = body_positions(config.vehicle, config.model)
    levels = [o.level(bodies[b](x[:NX])) for o in config.obstacles for b in o.bodies]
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
