"""The EKF and the delay prediction give the same numbers as the implementations they replaced.

tests/realism/data/ekf_replay.json.gz: 280 steps (the first row and the first turn's entry) of
paper-field-realistic's readings and commands, recorded from the closed loop, with an outlier
fix, a duplicate, an out-of-order reading and a float fix added; beside them the estimates the
EKF of commit fafba62 (one CasADi call per piece, numpy algebra) gave: the state and its time
stamp every step, the covariance every tenth, and the state predicted to the instant the command
takes effect. ekf_hostile.json.gz: the same run made more hostile (blackouts, a stretch without
commands whose prediction spans several RK4 pieces, a reading fused at the estimate's own time,
NaN, out-of-range, future, unknown, no-fix and duplicate readings) with the estimates of commit
c300b20 (CasADi's virtual machine, before the EKF was compiled to C; data/record_ekf_hostile.py
recorded it). A faster implementation must reproduce both to rounding, compiled or not."""

from __future__ import annotations

import gzip
import json
import logging
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from contract.measurement import Reading
from controller import ekf_library
from controller.delay import CommandHistory, Predictor, predict
from controller.estimator import Ekf, EstimatorConfig
from controller.extended_model import Lags
from controller.model import VehicleParams

DATA = Path(__file__).parent / "data"
CONFIG = EstimatorConfig(
    gnss_body="front", gnss_lever_arm=1.5, lags=Lags(0.2, 0.2, 0.3), estimate_d2=True
)


def _replay(fixture: str, steps: int | None = None) -> tuple[Ekf, int]:
    """Feeds the fixture's readings and commands, checking every recorded estimate."""
    data = json.loads(gzip.decompress((DATA / fixture).read_bytes()))
    delay = data["command_delay_s"]
    vehicle = VehicleParams()
    history, predictor = CommandHistory(), Predictor(vehicle, CONFIG.lags)
    ekf = Ekf(CONFIG, vehicle, history, predictor)
    compared = 0
    recorded = list(zip(data["steps"], data["estimates"], strict=True))[:steps]
    for (readings, _, t, u), expected in recorded:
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
        if u is not None:
            history.record(t + delay, np.array(u))
    return ekf, compared


def test_the_estimates_match_the_previous_implementation() -> None:
    ekf, compared = _replay("ekf_replay.json.gz")
    assert ekf_library.library().compiled  # make setup built it (or this test did)
    assert compared > 250
    assert dict(ekf.rejected) == {"outlier": 1, "duplicate": 1, "out_of_order": 1}
    assert ekf.accepted == 1119


def test_hostile_readings_give_the_estimates_of_the_implementation_before_the_c_code() -> None:
    ekf, compared = _replay("ekf_hostile.json.gz")
    assert compared > 250
    data = json.loads(gzip.decompress((DATA / "ekf_hostile.json.gz").read_bytes()))
    assert dict(ekf.rejected) == data["rejected"] and ekf.accepted == data["accepted"]
    assert set(data["rejected"]) == {
        "outlier",
        "out_of_order",
        "non_finite",
        "out_of_range",
        "future",
        "unknown_sensor",
        "no_fix",
        "duplicate",
    }


@pytest.fixture
def no_compiler(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """This process's EKF library built afresh where no C compiler exists; rebuilt after."""
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    monkeypatch.setenv("TRACTOR_SIL_CODEGEN_DIR", str(tmp_path / "codegen"))
    ekf_library.library.cache_clear()
    yield
    ekf_library.library.cache_clear()


def test_without_a_c_compiler_the_same_estimates_with_one_warning(
    no_compiler: None, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.WARNING, logger="tractor_sil.codegen"):
        _, compared = _replay("ekf_hostile.json.gz", steps=160)  # the blackouts included
    assert not ekf_library.library().compiled
    assert compared > 140
    warnings = [r.getMessage() for r in caplog.records if r.name == "tractor_sil.codegen"]
    assert len(warnings) == 1 and "not compiled to C" in warnings[0]
