"""The articulated tractor-trailer kinematic model (Murillo et al. 2022, Eq. 14) in CasADi.

One definition, used by every solver and by the tests. State order is the authors' (weights and
bounds depend on it): x = [x_t, y_t, theta_r, gamma, beta, phi], beta = theta_r - theta_t;
input u = [v_f, omega1, omega2].
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

STATE_NAMES: tuple[str, ...] = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")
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
    return ca.Function("f", [x, u], [xdot], ["x", "u"], ["xdot"])


def front_axle(p: VehicleParams) -> ca.Function:
    """Front axle position (x_f, y_f) from the trailer-aware state."""
    x = ca.SX.sym("x", NX)
    theta_r, gamma, beta = x[2], x[3], x[4]
    theta_t = theta_r - beta
    rear = x[0:2] + p.d2 * _e(theta_t) + p.d1 * _e(theta_r)
    front = rear + p.L_r * _e(theta_r) + p.L_f * _e(theta_r + gamma)
    return ca.Function("front_axle", [x], [front], ["x"], ["p_f"])


def _e(theta: ca.SX) -> ca.SX:
    return ca.vertcat(ca.cos(theta), ca.sin(theta))
