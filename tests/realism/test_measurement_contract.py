"""plant/measurement and nmpc/estimate: round trip, invalid values as null -> NaN, strict reader."""

from __future__ import annotations

import json
import math

import pytest

from contract import ContractError, KeySpace, Measurement, Reading, StateEstimate, decode, encode


def _message() -> Measurement:
    return Measurement(
        seq=3,
        t=0.3,
        readings=(
            Reading("gnss", 0.25, {"x": 1.0, "y": 2.0, "heading": 0.1}, {"x": 0.01}, "float"),
            Reading("gamma", 0.3, {"gamma": math.nan}, {"gamma": 0.002}),
        ),
        u_applied=(1.0, 0.1, -0.1),
    )


def test_round_trip_keeps_each_reading_time_stamp_and_turns_invalid_values_into_nan() -> None:
    back = decode(encode(_message()), Measurement)
    assert back.seq == 3 and back.readings[0].t == 0.25 and back.readings[0].quality == "float"
    assert back.readings[0].values == {"x": 1.0, "y": 2.0, "heading": 0.1}
    assert math.isnan(back.readings[1].values["gamma"])  # sent as null, not as a number
    assert json.loads(encode(_message()))["readings"][1]["values"]["gamma"] is None


@pytest.mark.parametrize(
    "mutate",
    [
        lambda m: m.update(layout=2),
        lambda m: m["readings"][0].update(sensor="lidar"),
        lambda m: m["readings"][0].update(t=-1.0),
        lambda m: m["readings"][0].update(values={}),
        lambda m: m["readings"][0].update(quality="great"),
        lambda m: m["readings"][0]["std"].update(x=-0.1),
        lambda m: m.update(readings=[m["readings"][0]] * 65),
        lambda m: m["readings"][0]["values"].update(x="1.0"),
        lambda m: m["readings"][0].update(extra=1),
        lambda m: m.update(extra=1),
    ],
)
def test_malformed_measurements_are_refused_with_a_reason(mutate) -> None:  # type: ignore[no-untyped-def]
    obj = json.loads(encode(_message()))
    mutate(obj)
    with pytest.raises(ContractError):
        decode(json.dumps(obj).encode(), Measurement)


def test_state_estimate_round_trip_and_keys() -> None:
    e = StateEstimate(1, 0.1, 0.1, 0.2, (0.0,) * 6, (0.01,) * 6, 12, {"outlier": 2})
    assert decode(encode(e), StateEstimate) == e
    keys = KeySpace("tractor", "t1")
    assert keys.plant_measurement == "tractor/t1/plant/measurement"
    assert keys.nmpc_estimate == "tractor/t1/nmpc/estimate"
