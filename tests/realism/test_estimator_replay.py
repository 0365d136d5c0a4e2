"""The EKF and the delay prediction give the same numbers as the implementation they replaced.

tests/realism/data/ekf_replay.json.gz: 280 steps (the first row and the first turn's entry) of
paper-field-realistic's readings and commands, recorded from the closed loop, with an outlier
fix, a duplicate, an out-of-order reading and a float fix added; beside them the estimates the
previous EKF (one CasADi call per piece, numpy algebra; commit fafba62) gave: the state and its
time stamp every step, the covariance every tenth, and the state predicted to the instant the
command takes effect. A faster implementation must reproduce them to rounding."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np

from contract.measurement import Reading
from controller.delay import CommandHistory, Lags, Predictor, predict
from controller.estimator import Ekf, EstimatorConfig
from controller.model import VehicleParams

FIXTURE = Path(__file__).parent / "data" / "ekf_replay.json.gz"
CONFIG = EstimatorConfig(
    gnss_body="front", gnss_lever_arm=1.5, lags=Lags(0.2, 0.2, 0.3), estimate_d2=True
)


def test_the_estimates_match_the_previous_implementation() -> None:
    data = json.loads(gzip.decompress(FIXTURE.read_bytes()))
    delay = data["command_delay_s"]
    vehicle = VehicleParams()
    history, predictor = CommandHistory(), Predictor(vehicle, CONFIG.lags)
    ekf = Ekf(CONFIG, vehicle, history, predictor)
    compared = 0
    for (readings, _, t, u), expected in zip(data["steps"], data["estimates"], strict=True):
        ekf.receive(tuple(Reading.from_payload(r, "reading") for r in readings), t)
        assert (ekf.x is None) == (expected is None)
        if ekf.x is not None:
            predicted = predict(predictor, history, ekf.x, ekf.t, t + delay)
            assert ekf.t == expected["t"]
            np.testing.assert_allclose(ekf.x, expected["x"], rtol=0, atol=1e-9)
            np.testing.assert_allclose(predicted, expected["predicted"], rtol=0, atol=1e-9)
            if expected["P"] is not None:
                np.testing.assert_allclose(ekf.P, expected["P"], rtol=1e-7, atol=1e-15)
            compared += 1
        history.record(t + delay, np.array(u))
    assert compared > 250
    assert dict(ekf.rejected) == {"outlier": 1, "duplicate": 1, "out_of_order": 1}
    assert ekf.accepted == 1119
