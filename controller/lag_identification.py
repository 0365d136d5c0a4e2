"""A servo's first-order lag identified from its rate commands and its angle readings.

The steering servos are the FMU's (and the NMPC's lagged model's): the setpoint integrates the
rate command, c' = omega, and the angle follows it, a' = (c - a) / tau. With omega held over each
sample Ts (what the ECU applies), the error e = c - a evolves exactly as
    e_{k+1} = alpha e_k + omega_k tau (1 - alpha),   alpha = exp(-Ts / tau),
and a_k = a_0 + Ts sum_{j<k} omega_j - (e_k - e_0). For a given tau the readings are affine in
the unknown start (a_0, e_0): those come from linear least squares, tau from a bounded scalar
search over the residual (an output-error fit: unbiased by the readings' noise, unlike fitting
tau against differentiated angles). It needs steering (turns): on a straight row with omega ~ 0
every tau fits, and the fit says so (`excited`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

MAX_TAU_S = 5.0  # as NmpcConfig's MAX_LAG_S
MIN_TAU_S = 1e-3
MIN_SAMPLES = 20
MIN_EXCITATION_RAD = math.radians(2.0)  # the integrated rate commands must span this much


@dataclass(frozen=True)
class LagFit:
    tau_s: float | None  # None: too few readings or too little steering to tell
    rms_rad: float | None  # residual of the readings around the fitted response
    samples: int
    excited: bool  # the commands moved the setpoint enough for tau to show

    def as_dict(self) -> dict:
        return {
            "tau_s": None if self.tau_s is None else round(self.tau_s, 4),
            "rms_deg": None if self.rms_rad is None else round(math.degrees(self.rms_rad), 4),
            "samples": self.samples,
            "excited": self.excited,
        }


def fit_lag(rates: np.ndarray, readings: np.ndarray, Ts: float) -> LagFit:
    """rates: (K,) rate command in force over sample k (rad/s); readings: (K+1,) the angle at
    sample k (rad), NaN where there is none (a dropout, a rejected reading)."""
    omega = np.asarray(rates, dtype=float).reshape(-1)
    angle = np.asarray(readings, dtype=float).reshape(-1)
    if len(angle) != len(omega) + 1:
        raise ValueError(f"need K rates and K+1 readings, got {len(omega)} and {len(angle)}")
    if not math.isfinite(Ts) or Ts <= 0:
        raise ValueError(f"Ts must be a finite number > 0, got {Ts!r}")
    if not np.all(np.isfinite(omega)):
        raise ValueError("the rate commands must be finite")
    seen = np.isfinite(angle)
    samples = int(seen.sum())
    setpoint = np.concatenate([[0.0], np.cumsum(omega) * Ts])  # c_k - c_0
    excited = bool(np.ptp(setpoint[seen]) >= MIN_EXCITATION_RAD) if samples else False
    if samples < MIN_SAMPLES or not excited:
        return LagFit(None, None, samples, excited)
    result = minimize_scalar(
        lambda tau: _residual(tau, omega, angle, setpoint, seen, Ts)[0],
        bounds=(MIN_TAU_S, MAX_TAU_S),
        method="bounded",
        options={"xatol": 1e-4},
    )
    tau = float(result.x)
    sse, _ = _residual(tau, omega, angle, setpoint, seen, Ts)
    return LagFit(tau, math.sqrt(sse / samples), samples, excited)


def _residual(
    tau: float,
    omega: np.ndarray,
    angle: np.ndarray,
    setpoint: np.ndarray,
    seen: np.ndarray,
    Ts: float,
) -> tuple[float, np.ndarray]:
    """(sum of squared residuals, [a_0, e_0]) of the best start for this tau."""
    alpha = math.exp(-Ts / tau)
    forced = np.zeros(len(angle))  # e_k from e_0 = 0
    for k, w in enumerate(omega):
        forced[k + 1] = alpha * forced[k] + w * tau * (1.0 - alpha)
    decay = alpha ** np.arange(len(angle))  # e_k's share of e_0
    # a_k = a_0 + setpoint_k - forced_k - e_0 (decay_k - 1)
    design = np.column_stack([np.ones(len(angle)), 1.0 - decay])[seen]
    target = (angle - setpoint + forced)[seen]
    start, *_ = np.linalg.lstsq(design, target, rcond=None)
    residual = target - design @ start
    return float(residual @ residual), start
