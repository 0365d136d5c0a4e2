"""The articulated tractor-trailer kinematic model (Murillo et al. 2022, Eq. 14) in CasADi.

One definition, used by every solver and by the tests. State order is the authors' (weights and
bounds depend on it): x = [x_t, y_t, theta_r, gamma, beta, phi], beta = theta_r - theta_t;
input u = [v_f, omega1, omega2].
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

STATE_NAMES: tuple[str, ...] = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")
# The tractor-only controller model (paper §4.1) controls the front axle instead of the trailer.
TRACTOR_STATE_NAMES: tuple[str, ...] = ("x_f", "y_f", "theta_r", "gamma", "beta", "phi")
CONTROLLER_MODELS: tuple[str, ...] = ("trailer", "tractor")
INPUT_NAMES: tuple[str, ...] = ("v_f", "omega1", "omega2")
NX = len(STATE_NAMES)
NU = len(INPUT_NAMES)


@dataclass(frozen=True)
class VehicleParams:
    """Lengths in metres; defaults are the paper's vehicle."""

    L_f: float = 0.8  # articulation joint -> front axle
    L_r: float = 1.3  # rear axle -> articulation joint
    d1: float = 0.5  # rear axle -> hitch
    d2: float = 1.3  # hitch -> trailer axle

    def __post_init__(self) -> None:
        for name in ("L_f", "L_r", "d1", "d2"):
            value = getattr(self, name)
            if (
                not isinstance(value, int | float)
                or not value == value
                or abs(value) == float("inf")
            ):
                raise ValueError(f"VehicleParams.{name} must be a finite number, got {value!r}")
        if self.d2 <= 0.0:
            raise ValueError(f"VehicleParams.d2 must be > 0 (hitch to trailer axle), got {self.d2}")
        if self.L_r <= 0.0 or self.L_f < 0.0 or self.d1 < 0.0:
            raise ValueError("VehicleParams: need L_r > 0, L_f >= 0, d1 >= 0")

    @property
    def length(self) -> float:
        """Trailer axle to front axle when straight."""
        return self.d2 + self.d1 + self.L_r + self.L_f


def _rates(p: VehicleParams, x: ca.SX, u: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """theta_r rate, rear-axle speed v_r and theta_t rate."""
    theta_r, gamma, beta, phi = x[2], x[3], x[4], x[5]
    v_f, omega1 = u[0], u[1]
    dtheta_r = (v_f * ca.sin(gamma + phi) - p.L_f * ca.cos(gamma) * omega1) / (
        p.L_r + p.L_f * ca.cos(gamma)
    )
    v_r = v_f * ca.cos(gamma + phi) + p.L_f * ca.sin(gamma) * (dtheta_r + omega1)
    dtheta_t = (v_r * ca.sin(beta) - p.d1 * dtheta_r * ca.cos(beta)) / p.d2
    del theta_r
    return dtheta_r, v_r, dtheta_t


def dynamics(p: VehicleParams) -> ca.Function:
    """Continuous-time f(x, u) -> xdot of the trailer-aware model."""
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    return ca.Function("f", [x, u], [trailer_xdot(p, x, u)], ["x", "u"], ["xdot"])


def trailer_xdot(p: VehicleParams, x: ca.SX, u: ca.SX) -> ca.SX:
    """The trailer-aware model's xdot as an expression (p's lengths may be symbols, e.g. an
    estimator's d2)."""
    theta_r, beta = x[2], x[4]
    theta_t = theta_r - beta
    dtheta_r, v_r, dtheta_t = _rates(p, x, u)
    xdot = ca.vertcat(
        v_r * ca.cos(theta_r)
        + p.d1 * dtheta_r * ca.sin(theta_r)
        + p.d2 * dtheta_t * ca.sin(theta_t),
        v_r * ca.sin(theta_r)
        - p.d1 * dtheta_r * ca.cos(theta_r)
        - p.d2 * dtheta_t * ca.cos(theta_t),
        dtheta_r,
        u[1],
        dtheta_r - dtheta_t,
        u[2],
    )
    return xdot


def tractor_dynamics(p: VehicleParams) -> ca.Function:
    """Continuous-time f(z, u) of the tractor-only model, z = [x_f, y_f, theta_r, gamma, beta, phi].

    The front axle moves along its wheels' heading theta_r + gamma + phi (no lateral slip); the
    angles evolve exactly as in the trailer-aware model.
    """
    z = ca.SX.sym("z", NX)
    u = ca.SX.sym("u", NU)
    theta_r, gamma, phi = z[2], z[3], z[5]
    dtheta_r, _, dtheta_t = _rates(p, z, u)
    heading = theta_r + gamma + phi
    zdot = ca.vertcat(
        u[0] * ca.cos(heading), u[0] * ca.sin(heading), dtheta_r, u[1], dtheta_r - dtheta_t, u[2]
    )
    return ca.Function("f_tractor", [z, u], [zdot], ["x", "u"], ["xdot"])


def controller_dynamics(p: VehicleParams, model: str) -> ca.Function:
    """f(x, u) of the named controller model ("trailer" or "tractor")."""
    if model == "trailer":
        return dynamics(p)
    if model == "tractor":
        return tractor_dynamics(p)
    raise ValueError(f"controller model must be one of {CONTROLLER_MODELS}, got {model!r}")


def _points(p: VehicleParams, x: ca.SX) -> dict[str, ca.SX]:
    """Axle and hitch positions from a trailer-aware state (paper Eq. 1)."""
    theta_r, gamma, beta = x[2], x[3], x[4]
    trailer = x[0:2]
    hitch = trailer + p.d2 * _e(theta_r - beta)
    rear = hitch + p.d1 * _e(theta_r)
    joint = rear + p.L_r * _e(theta_r)
    front = joint + p.L_f * _e(theta_r + gamma)
    return {"trailer": trailer, "hitch": hitch, "rear": rear, "joint": joint, "front": front}


def geometry(p: VehicleParams) -> ca.Function:
    """All body points (trailer axle, hitch, rear axle, articulation joint, front axle)."""
    x = ca.SX.sym("x", NX)
    pts = _points(p, x)
    return ca.Function("geometry", [x], list(pts.values()), ["x"], list(pts))


def front_axle(p: VehicleParams) -> ca.Function:
    """Front axle position (x_f, y_f) from the trailer-aware state."""
    x = ca.SX.sym("x", NX)
    return ca.Function("front_axle", [x], [_points(p, x)["front"]], ["x"], ["p_f"])


def trailer_from_front(p: VehicleParams) -> ca.Function:
    """Trailer axle position from a tractor-only state z (the inverse of the front-axle map)."""
    z = ca.SX.sym("z", NX)
    theta_r, gamma, beta = z[2], z[3], z[4]
    back = p.L_f * _e(theta_r + gamma) + (p.L_r + p.d1) * _e(theta_r) + p.d2 * _e(theta_r - beta)
    return ca.Function("trailer_from_front", [z], [z[0:2] - back], ["x"], ["p_t"])


def body_positions(p: VehicleParams, model: str) -> dict[str, ca.Function]:
    """Trailer and front axle positions as functions of the *controller* model's state."""
    x = ca.SX.sym("x", NX)
    if model == "trailer":
        pts = _points(p, x)
        trailer, front = pts["trailer"], pts["front"]
    elif model == "tractor":
        trailer, front = trailer_from_front(p)(x), x[0:2]
    else:
        raise ValueError(f"controller model must be one of {CONTROLLER_MODELS}, got {model!r}")
    return {
        "trailer": ca.Function("trailer_pos", [x], [trailer]),
        "front": ca.Function("front_pos", [x], [front]),
    }


def plant_to_controller(p: VehicleParams, model: str, x_plant: np.ndarray) -> np.ndarray:
    """Map the plant's trailer-aware state to the controller model's state (a copy)."""
    x = np.asarray(x_plant, dtype=float).reshape(NX).copy()
    if model == "trailer":
        return x
    if model == "tractor":
        x[0:2] = _front_numeric(p, x)
        return x
    raise ValueError(f"controller model must be one of {CONTROLLER_MODELS}, got {model!r}")


def controller_to_plant(p: VehicleParams, model: str, z: np.ndarray) -> np.ndarray:
    """Inverse of plant_to_controller (e.g. to place the vehicle at a path start)."""
    x = np.asarray(z, dtype=float).reshape(NX).copy()
    if model == "trailer":
        return x
    if model == "tractor":
        x[0:2] = np.asarray(trailer_from_front(p)(x)).ravel()
        return x
    raise ValueError(f"controller model must be one of {CONTROLLER_MODELS}, got {model!r}")


def _front_numeric(p: VehicleParams, x: np.ndarray) -> np.ndarray:
    theta_r, gamma, beta = x[2], x[3], x[4]
    theta_t = theta_r - beta
    reach = p.L_f * _e_np(theta_r + gamma) + (p.L_r + p.d1) * _e_np(theta_r)
    return x[0:2] + p.d2 * _e_np(theta_t) + reach


def _e_np(theta: float) -> np.ndarray:
    return np.array([np.cos(theta), np.sin(theta)])


def _e(theta: ca.SX) -> ca.SX:
    return ca.vertcat(ca.cos(theta), ca.sin(theta))


ACTUATED_STATE_NAMES: tuple[str, ...] = (*STATE_NAMES, "gamma_cmd", "phi_cmd", "v_act")


def actuated_dynamics(
    p: VehicleParams, tau_gamma: float = 0.0, tau_phi: float = 0.0, tau_v: float = 0.0
) -> ca.Function:
    """f(xa, u) with the plant's first-order servo lags, xa = [x, gamma_cmd, phi_cmd, v_act].

    As in the FMU: gamma_cmd integrates omega1 and gamma follows it, gamma' = (gamma_cmd - gamma)
    / tau_gamma (phi likewise), v_act' = (v_f - v_act) / tau_v; a zero tau is no lag at all.
    """
    xa = ca.SX.sym("xa", NX + 3)
    u = ca.SX.sym("u", NU)
    xdot = actuated_xdot(p, xa, u, tau_gamma, tau_phi, tau_v)
    return ca.Function("f_actuated", [xa, u], [xdot], ["x", "u"], ["xdot"])


def actuated_xdot(
    p: VehicleParams, xa: ca.SX, u: ca.SX, tau_gamma: float, tau_phi: float, tau_v: float
) -> ca.SX:
    """actuated_dynamics' xdot as an expression of its first NX + 3 states."""
    xdot, lag_dot = lagged_xdot(
        lambda x, w: trailer_xdot(p, x, w), xa[:NX], xa[NX : NX + 3], u, (tau_gamma, tau_phi, tau_v)
    )
    return ca.vertcat(xdot, lag_dot)


def lagged_xdot(
    f: Callable[[ca.SX, ca.SX], ca.SX],
    x: ca.SX,
    lag: ca.SX,
    u: ca.SX,
    taus: tuple[float, float, float],
) -> tuple[ca.SX, ca.SX]:
    """Any six-state model f(x, u) behind first-order servos: (xdot, d/dt lag), lag =
    [gamma_cmd, phi_cmd, v_act]. The vehicle feels what the servos deliver, not the command."""
    tau_gamma, tau_phi, tau_v = taus
    gamma_cmd, phi_cmd, v_act = lag[0], lag[1], lag[2]
    v = v_act if tau_v > 0 else u[0]
    w1 = (gamma_cmd - x[3]) / tau_gamma if tau_gamma > 0 else u[1]
    w2 = (phi_cmd - x[5]) / tau_phi if tau_phi > 0 else u[2]
    dv = (u[0] - v_act) / tau_v if tau_v > 0 else 0.0
    return f(x, ca.vertcat(v, w1, w2)), ca.vertcat(u[1], u[2], dv)
