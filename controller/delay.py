"""Delay compensation: the state the command will meet, not the one that was measured.

A command computed at time t takes effect at t + command_delay_s (CAN cycle, ECU latch, valve);
the newest estimate is for an earlier instant (the measurement's time stamp). The predictor carries
the estimate forward over that gap with the commands already sent, each in force from the instant
it took effect. The model is the paper's, with the plant's servo lags where configured
(controller.extended_model), and three model-error states an estimator may learn: the
trailer's d2 (the plant's trailer may be longer than the controller's) and a constant world-frame
drift (w_x, w_y) of the whole vehicle, e.g. sliding down a side slope; each is constant in the
prediction."""

from __future__ import annotations

import bisect
import itertools

import numpy as np

from controller.buffered import Buffered
from controller.ekf_library import library
from controller.extended_model import Lags, parameters, pieces
from controller.model import NU, VehicleParams


class Predictor:
    """x(t0) -> x(t1) under a known input (RK4 on the actuated model): the compiled step
    (controller.ekf_library) called through bound buffers, the configuration bound once."""

    def __init__(self, vehicle: VehicleParams, lags: Lags) -> None:
        self.vehicle, self.lags = vehicle, lags
        self.parameters = parameters(vehicle, lags)
        self._step = Buffered(library().step, fixed={3: self.parameters})

    def step(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        steps = pieces(dt)
        if not steps:
            return x
        x_in, u_in, h_in = self._step.inputs
        (x_out,) = self._step.outputs
        x_in[...], u_in[...] = x, u
        for i, h in enumerate(steps):
            if i:
                x_in[...] = x_out  # the next piece starts where this one ended
            h_in[0] = h
            self._step.evaluate()
        return x_out.copy()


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
        lo = bisect.bisect_right(self._t, t0 + 1e-9)  # the changes strictly inside (t0, t1)
        hi = bisect.bisect_left(self._t, t1 - 1e-9, lo)
        if lo == hi:  # one input throughout (the loop's usual case); at(t0) is the one before lo
            return [(t1 - t0, self._u[lo - 1] if lo else np.zeros(NU))]
        edges = [t0, *self._t[lo:hi], t1]
        return [(b - a, self.at(a)) for a, b in itertools.pairwise(edges)]


def predict(
    predictor: Predictor, history: CommandHistory, x: np.ndarray, t0: float, t1: float
) -> np.ndarray:
    """The state at t1 from the one at t0 under the commands in force in between."""
    for dt, u in history.segments(t0, t1):
        x = predictor.step(x, u, dt)
    return x
