"""The steering servos' lags identified from a run's measured responses, for metrics.json.

What goes in is what a tractor logs too: the rate commands the ECU applied each step (the
`u_applied` of plant/measurement, after the valves) and the gamma and phi encoder readings,
each at its own time stamp. The fit (controller/lag_identification.py) is the configured-lag
check a user runs before trusting `[plant] parameters` lags, and gives the values to enter there:
`identification.<tau_gamma|tau_phi>.{tau_s, rms_deg, samples, excited}`."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from controller.lag_identification import fit_lag

ANGLE_LIMIT = math.pi / 2  # rad; a reading beyond it is no angle of these joints (as the EKF)
SERVOS = {"tau_gamma": ("gamma", 1), "tau_phi": ("phi", 2)}  # lag: (encoder, rate input index)


def servo_identification(
    readings_per_step: Sequence[Sequence], delivered: np.ndarray, Ts: float
) -> dict:
    """readings_per_step: the Readings published at each step k (any time stamps); delivered:
    (K, 3) the inputs [v_f, omega1, omega2] applied over step k."""
    inputs = np.asarray(delivered, dtype=float).reshape(-1, 3)
    K = len(inputs)
    out = {}
    for lag, (joint, column) in SERVOS.items():
        angle = np.full(K + 1, math.nan)
        for readings in readings_per_step:
            for r in readings:
                k = round(r.t / Ts)
                value = r.values.get(joint, math.nan) if r.sensor == joint else math.nan
                plausible = math.isfinite(value) and abs(value) < ANGLE_LIMIT
                if 0 <= k <= K and plausible and abs(r.t - k * Ts) < 1e-6:
                    angle[k] = value
        out[lag] = fit_lag(inputs[:, column], angle, Ts).as_dict()
    return out
