"""Delay compensation: the state the command will meet, not the one that was measured.

A command computed at time t takes effect at t + command_delay_s (CAN cycle, ECU latch, valve);
the newest estimate is for an earlier instant (the measurement's time stamp). The predictor carries
the estimate forward over that gap with the commands already sent, each in force from the instant
it took effect. The model is the paper's, with the plant's servo lags where configured
(controller.model.actuated_xdot), and three model-error states an estimator may learn: the
trailer's d2 (the plant's trailer may be longer than the controller's) and a constant world-frame
drift (w_x, w_y) of the whole vehicle, e.g. sliding down a side slope; each is constant in the
prediction."""

from __future__ import annotations

import bisect
import itertools
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from controller.buffered import Buffered
from controller.fast_stage import rk4_steps
from controller.model import ACTUATED_STATE_NAMES, NU, NX, VehicleParams, actuated_xdot

EXTENDED_STATE_NAMES: tuple[str, ...] = (*ACTUATED_STATE_NAMES, "d2", "w_x", "w_y")
NXA = len(EXTENDED_STATE_NAMES)  # the six, gamma_cmd, phi_cmd, v_act, d2, w_x, w_y
D2, WX, WY = NX + 3, NX + 4, NX + 5
MAX_SUBSTEP_S = 0.025  # RK4 step: a quarter of Ts, an eighth of a 0.2 s lag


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


class Predictor:
    """x(t0) -> x(t1) under a known input (RK4 on the actuated model), one CasADi Function built
    once and called through bound buffers; `symbolic` lets the EKF build its own map on it."""

    def __init__(self, vehicle: VehicleParams, lags: Lags) -> None:
        x, u, dt = ca.SX.sym("x", NXA), ca.SX.sym("u", NU), ca.SX.sym("dt")
        f = ca.Function("f", [x, u], [_xdot(vehicle, lags, x, u)])
        steps = 4
        xn = rk4_steps(f, x, u, dt / steps, steps)
        self._step = Buffered(ca.Function("F", [x, u, dt], [xn]))
        self.symbolic = (x, u, dt, xn)  # one RK4 call (pieces() splits longer spans)
        self.lags = lags

    def step(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        for h in pieces(dt):
            (x,) = self._step(x, u, h)
        return x


def _xdot(vehicle: VehicleParams, lags: Lags, x: ca.SX, u: ca.SX) -> ca.SX:
    """The actuated model with d2 = x[D2] and the drift (w_x, w_y) added to the trailer axle's
    velocity (a translation of the whole vehicle; the angles do not feel it)."""
    params = replace(vehicle, d2=1.0)  # a valid copy; its d2 is swapped for the symbol below
    object.__setattr__(params, "d2", x[D2])
    xdot = actuated_xdot(params, x, u, lags.tau_gamma, lags.tau_phi, lags.tau_v)
    drift = ca.vertcat(x[WX], x[WY], ca.SX.zeros(NXA - 2))
    return ca.vertcat(xdot, ca.SX.zeros(3)) + drift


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
    """Split dt so each RK4 call (4 substeps) spans at most 4 * MAX_SUBSTEP_S."""
    n = max(1, int(np.ceil(dt / (4 * MAX_SUBSTEP_S) - 1e-9)))
    return [dt / n] * n if dt > 0 else []


class CommandHistory:
    """The commands sent, each with the instant it takes effect; before the first one: rest."""

    def __init__(self, keep_s: float = 5.0) -> None:
        self.keep_s = keep_s
        self._t: list[float] = []
        self._u: list[np.ndarray] = []

    def record(self, t_effect: float, u: np.ndarray) -> None:
        if self._t and t_effect < self._t[-1]:
            raise ValueError(f"commands must take effect in order, {t_effect} < {self._t[-1]}")
        self._t.append(float(t_effect))
        self._u.append(np.asarray(u, dtype=float).copy())
        while len(self._t) > 2 and self._t[1] < t_effect - self.keep_s:
            del self._t[0], self._u[0]

    def correct(self, t_from: float, u: np.ndarray) -> None:
        """What was really in force from t_from on (the ECU's report): a command lost on the way
        or held by the ECU must not be assumed applied."""
        u = np.asarray(u, dtype=float).copy()
        i = bisect.bisect_left(self._t, t_from - 1e-9)
        if i < len(self._t) and abs(self._t[i] - t_from) < 1e-9:
            self._u[i] = u
        elif i == len(self._t) or self._t[i] > t_from:
            self._t.insert(i, float(t_from))
            self._u.insert(i, u)

    def at(self, t: float) -> np.ndarray:
        i = bisect.bisect_right(self._t, t + 1e-9) - 1
        return self._u[i] if i >= 0 else np.zeros(NU)

    def segments(self, t0: float, t1: float) -> list[tuple[float, np.ndarray]]:
        """(duration, input) pieces covering [t0, t1]."""
        if t1 <= t0:
            return []
        cuts = [t for t in self._t if t0 + 1e-9 < t < t1 - 1e-9]
        edges = [t0, *cuts, t1]
        return [(b - a, self.at(a)) for a, b in itertools.pairwise(edges)]


def predict(
    predictor: Predictor, history: CommandHistory, x: np.ndarray, t0: float, t1: float
) -> np.ndarray:
    """The state at t1 from the one at t0 under the commands in force in between."""
    for dt, u in history.segments(t0, t1):
        x = predictor.step(x, u, dt)
    return x
