"""Servo lags identified from rate commands and noisy angle readings (controller/lag_identification,
sil/servo_identification): the real FMU's lags are recovered; too little steering identifies
nothing; bad input is refused; implausible readings are left out."""

from __future__ import annotations

import math

import numpy as np
import pytest

from contract.measurement import Reading
from controller.lag_identification import fit_lag
from controller.model import STATE_NAMES
from sil.fmu_plant import FmuPlant
from sil.servo_identification import servo_identification

TS, STEPS = 0.1, 200
SIGMA = math.radians(0.1)  # the realistic profile's encoders


def _rates() -> tuple[np.ndarray, np.ndarray]:
    k = np.arange(STEPS)
    w1 = np.where((k // 15) % 2 == 0, 1.0, -1.0) * math.radians(12.0) * (k > 10)
    w2 = np.where((k // 9) % 2 == 0, 1.0, -1.0) * math.radians(8.0)
    return w1, w2


@pytest.fixture(scope="module")
def responses() -> tuple[np.ndarray, np.ndarray]:
    """gamma, phi of the FMU (tau_gamma 0.2 s, tau_phi 0.35 s) at every step, with encoder noise."""
    w1, w2 = _rates()
    start = dict.fromkeys(STATE_NAMES, 0.0)
    params = {"tau_gamma": 0.2, "tau_phi": 0.35, "tau_v": 0.3}
    with FmuPlant(None, params=params, initial=start) as plant:
        angles = [plant.state()[[3, 5]]]
        for k in range(STEPS):
            plant.set_inputs(1.0, w1[k], w2[k])
            plant.do_step(TS)
            angles.append(plant.state()[[3, 5]])
    noisy = np.array(angles) + np.random.default_rng(1).normal(0.0, SIGMA, (STEPS + 1, 2))
    return noisy[:, 0], noisy[:, 1]


def test_recovers_the_fmus_lags_from_noisy_readings(responses: tuple) -> None:
    gamma, phi = responses
    w1, w2 = _rates()
    gamma = gamma.copy()
    gamma[50:60] = math.nan  # a stretch without readings
    fit_gamma, fit_phi = fit_lag(w1, gamma, TS), fit_lag(w2, phi, TS)
    assert fit_gamma.tau_s == pytest.approx(0.2, rel=0.03) and fit_gamma.samples == STEPS + 1 - 10
    assert fit_phi.tau_s == pytest.approx(0.35, rel=0.03)
    assert fit_gamma.rms_rad == pytest.approx(SIGMA, rel=0.25)  # what is left is the noise
    assert fit_gamma.excited and fit_phi.excited


def test_without_steering_nothing_is_identified(responses: tuple) -> None:
    fit = fit_lag(np.zeros(STEPS), np.zeros(STEPS + 1), TS)
    assert fit.tau_s is None and not fit.excited
    few = fit_lag(_rates()[0][:5], responses[0][:6], TS)
    assert few.tau_s is None and few.samples == 6
    assert fit.as_dict() == {"tau_s": None, "rms_deg": None, "samples": STEPS + 1, "excited": False}


@pytest.mark.parametrize(
    ("rates", "readings", "Ts", "message"),
    [
        (np.zeros(3), np.zeros(3), TS, "K rates and K\\+1 readings"),
        (np.array([0.0, math.inf]), np.zeros(3), TS, "finite"),
        (np.zeros(2), np.zeros(3), 0.0, "Ts must be"),
        (np.zeros(2), np.zeros(3), math.nan, "Ts must be"),
    ],
)
def test_bad_input_is_refused(
    rates: np.ndarray, readings: np.ndarray, Ts: float, message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        fit_lag(rates, readings, Ts)


def test_a_runs_readings_are_matched_to_their_steps(responses: tuple) -> None:
    """sil.servo_identification: each encoder's readings by their own time stamps; readings off
    the step grid, implausible or of another sensor are left out, not fitted."""
    gamma, phi = responses
    w1, w2 = _rates()
    per_step = []
    for k in range(STEPS):
        readings = [
            Reading("gamma", k * TS, {"gamma": gamma[k]}),
            Reading("phi", k * TS, {"phi": phi[k]}),
        ]
        if k == 40:
            readings.append(Reading("gamma", k * TS + 0.05, {"gamma": 1.0}))  # off the grid
        if k == 41:
            readings[0] = Reading("gamma", k * TS, {"gamma": 7.0})  # not a joint angle
        per_step.append(readings)
    delivered = np.column_stack([np.ones(STEPS), w1, w2])
    fits = servo_identification(per_step, delivered, TS)
    assert fits["tau_gamma"]["tau_s"] == pytest.approx(0.2, rel=0.03)
    assert fits["tau_gamma"]["samples"] == STEPS - 1  # no reading at K, the implausible one out
    assert fits["tau_phi"]["tau_s"] == pytest.approx(0.35, rel=0.03)
