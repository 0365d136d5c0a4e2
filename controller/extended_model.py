"""The EKF's and the delay prediction's state and model, symbolic, with the vehicle as numbers in.

State (NXA = 12): the plant's six [x_t, y_t, theta_r, gamma, beta, phi], the servo-lag states
[gamma_cmd, phi_cmd, v_act] and the model-error states [d2, w_x, w_y] (the trailer's
hitch-to-axle length and a world-frame drift of the whole vehicle, e.g. a side slope; both
constant in the model). The model is the paper's behind the plant's first-order servo lags
(controller.model.lagged_xdot's equations). Unlike there, the lengths, the lags and the GNSS
antenna's mounting are inputs (`parameters`), not constants: one Function serves every
configuration, so it is compiled to C once (controller.ekf_library), not once per
configuration. A lag of 0 is no lag, chosen by if_else: the values are those of the
configuration-specific expressions."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from controller.model import ACTUATED_STATE_NAMES, NX, VehicleParams, trailer_xdot

EXTENDED_STATE_NAMES: tuple[str, ...] = (*ACTUATED_STATE_NAMES, "d2", "w_x", "w_y")
NXA = len(EXTENDED_STATE_NAMES)  # the six, gamma_cmd, phi_cmd, v_act, d2, w_x, w_y
D2, WX, WY = NX + 3, NX + 4, NX + 5
MAX_SUBSTEP_S = 0.025  # RK4 step: a quarter of Ts, an eighth of a 0.2 s lag
RK4_SUBSTEPS = 4  # per RK4 piece (pieces() splits longer spans)
PARAMETERS: tuple[str, ...] = (
    "L_f",
    "L_r",
    "d1",
    "tau_gamma",
    "tau_phi",
    "tau_v",
    "gnss_front",  # 1: the antenna is on the front body, 0: on the rear
    "gnss_lever_arm",  # m from the joint, along the body's heading (front) or against it (rear)
)
NP = len(PARAMETERS)


def _check(name: str, value: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= high:
        raise ValueError(f"{name} must be a number in [0, {high}], got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Lags:
    """The plant's first-order servo lags as the controller models them (s; 0 = none)."""

    tau_gamma: float = 0.0
    tau_phi: float = 0.0
    tau_v: float = 0.0

    def __post_init__(self) -> None:
        for name in ("tau_gamma", "tau_phi", "tau_v"):
            _check(f"lags.{name}", getattr(self, name), 5.0)


def parameters(
    vehicle: VehicleParams, lags: Lags, gnss_body: str = "front", gnss_lever_arm: float = 0.0
) -> np.ndarray:
    """The numbers the symbolic model takes (PARAMETERS order)."""
    front = 1.0 if gnss_body == "front" else 0.0
    return np.array(
        [
            vehicle.L_f,
            vehicle.L_r,
            vehicle.d1,
            lags.tau_gamma,
            lags.tau_phi,
            lags.tau_v,
            front,
            gnss_lever_arm,
        ],
        dtype=float,
    )


def extended(x: np.ndarray, vehicle: VehicleParams) -> np.ndarray:
    """A six-state (or actuated nine-state) vector as the predictor's: lag states at their
    joints, the nominal d2, no drift."""
    xa = np.zeros(NXA)
    xa[: len(x)] = x
    if len(x) == NX:
        xa[NX], xa[NX + 1] = x[3], x[5]
    if len(x) <= D2:
        xa[D2] = vehicle.d2
    return xa


def pieces(dt: float) -> list[float]:
    """Split dt so each RK4 call (RK4_SUBSTEPS substeps) spans at most 4 * MAX_SUBSTEP_S."""
    n = max(1, math.ceil(dt / (RK4_SUBSTEPS * MAX_SUBSTEP_S) - 1e-9))
    return [dt / n] * n if dt > 0 else []


def xdot(x: ca.SX, u: ca.SX, p: ca.SX) -> ca.SX:
    """The actuated model with d2 = x[D2] and the drift (w_x, w_y) added to the trailer axle's
    velocity (a translation of the whole vehicle; the angles do not feel it)."""
    vehicle = _symbolic_vehicle(p[0], p[1], p[2], x[D2])
    tau_gamma, tau_phi, tau_v = p[3], p[4], p[5]
    gamma_cmd, phi_cmd, v_act = x[NX], x[NX + 1], x[NX + 2]
    v = ca.if_else(tau_v > 0, v_act, u[0])
    w1 = ca.if_else(tau_gamma > 0, (gamma_cmd - x[3]) / _nonzero(tau_gamma), u[1])
    w2 = ca.if_else(tau_phi > 0, (phi_cmd - x[5]) / _nonzero(tau_phi), u[2])
    dv = ca.if_else(tau_v > 0, (u[0] - v_act) / _nonzero(tau_v), 0.0)
    vehicle_dot = trailer_xdot(vehicle, x[:NX], ca.vertcat(v, w1, w2))
    drift = ca.vertcat(x[WX], x[WY], ca.SX.zeros(NXA - 2))
    return ca.vertcat(vehicle_dot, u[1], u[2], dv, ca.SX.zeros(3)) + drift


def rk4_substep(x: ca.SX, u: ca.SX, step: ca.SX, p: ca.SX) -> ca.SX:
    """One explicit RK4 step of length `step`, input held."""
    k1 = xdot(x, u, p)
    k2 = xdot(x + step / 2 * k1, u, p)
    k3 = xdot(x + step / 2 * k2, u, p)
    k4 = xdot(x + step * k3, u, p)
    return x + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _nonzero(tau: ca.SX) -> ca.SX:
    """tau where it is > 0, else 1: the unused branch of a lag's if_else stays finite."""
    return ca.if_else(tau > 0, tau, 1.0)


def _symbolic_vehicle(L_f: ca.SX, L_r: ca.SX, d1: ca.SX, d2: ca.SX) -> VehicleParams:
    """A VehicleParams whose lengths are symbols (trailer_xdot reads only these four)."""
    vehicle = replace(VehicleParams())  # a valid copy; its numbers are swapped for the symbols
    for name, value in (("L_f", L_f), ("L_r", L_r), ("d1", d1), ("d2", d2)):
        object.__setattr__(vehicle, name, value)
    return vehicle
