"""Contract edges the full mutation run of contract/ found untested: payload size, how large
integers are shown, list and map limits, defaults of optional fields, lower bounds, frozen
messages, the Mailbox beyond 256 items, credentials and the loopback default."""

from __future__ import annotations

import dataclasses
import json
import math
import threading
from typing import Any

import pytest

from contract import (
    Command,
    ConfigMessage,
    ContractError,
    EcuStatus,
    GatewayAck,
    KeySpace,
    Plan,
    PlantState,
    SolveRequest,
    decode,
    encode,
)
from contract.fields import MAX_SEQ, integer, matrix, plain_json, text
from contract.mailbox import Mailbox
from contract.measurement import MAX_VALUE, Measurement, Reading, StateEstimate
from contract.messages import MAX_RATE
from contract.runs import RunTracker
from contract.zenoh_config import ZenohEndpoints, loopback, with_auth
from contract.zenoh_session import check_safe, config_from, open_session

STATE = (1.0, 2.0, 0.3, 0.1, -0.05, 0.2)
MAX_PAYLOAD_BYTES = 1 << 20  # 1 MiB (contract/codec.py): a 60-step plan is ~10 kB
ECU = EcuStatus(9, 0.9, "engaged", "none", 0.1, 0.0, 1.5, 40, 2)
REMOTE = json.dumps(
    {
        "mode": "peer",
        "scouting": {"multicast": {"enabled": False}},
        "listen": {"endpoints": ["tcp/192.0.2.1:7447"]},
    }
)


def _with(message: Any, **changes: Any) -> bytes:
    return json.dumps({**json.loads(encode(message)), **changes}).encode()


def test_a_payload_of_exactly_the_size_limit_is_not_refused_for_its_size() -> None:
    for size in (MAX_PAYLOAD_BYTES, MAX_PAYLOAD_BYTES // 2 + 1):
        with pytest.raises(ContractError) as refused:
            decode(b" " * size, EcuStatus)  # blank: refused, but as not JSON
        assert "exceeds" not in str(refused.value)
    with pytest.raises(ContractError, match=f"payload of {MAX_PAYLOAD_BYTES + 1} bytes exceeds"):
        decode(b" " * (MAX_PAYLOAD_BYTES + 1), EcuStatus)


@pytest.mark.parametrize(
    ("value", "shown"),
    [
        (100, "= 100 is outside"),
        (10**30 - 1, f"= {10**30 - 1} is outside"),
        (10**30, "= <31-digit integer> is outside"),
        (10**31 - 1, "= <31-digit integer> is outside"),
    ],
)
def test_an_out_of_range_integer_is_shown_below_10_30_and_by_its_size_above(
    value: int, shown: str
) -> None:
    with pytest.raises(ContractError, match=shown):
        integer(value, "n", high=10)


def test_a_text_value_in_a_refusal_shows_its_first_20_characters() -> None:
    with pytest.raises(ContractError, match=r"text 'abcdefghijklmnopqrst'\)?"):
        integer("abcdefghijklmnopqrstuvwxyz", "n")


def test_a_matrix_holds_up_to_1000_rows_by_default() -> None:
    assert len(matrix([[0.0]] * 1000, "m", 1)) == 1000
    with pytest.raises(ContractError, match="at most 1000 rows"):
        matrix([[0.0]] * 1001, "m", 1)


def test_free_form_json_accepts_null_true_and_text() -> None:
    assert plain_json({"a": None, "b": True, "c": "x"}, "changes") == {
        "a": None,
        "b": True,
        "c": "x",
    }


def test_optional_fields_default_to_their_nominal_values() -> None:
    assert SolveRequest(STATE).u_prev == (0.0, 0.0, 0.0)
    assert decode(
        json.dumps(
            {
                "type": "solve_request",
                "version": 1,
                "state": dict(
                    zip(("x_t", "y_t", "theta_r", "gamma", "beta", "phi"), STATE, strict=True)
                ),
            }
        ).encode(),
        SolveRequest,
    ).u_prev == (0.0, 0.0, 0.0)
    assert decode(_with(ConfigMessage(ok=False), ok=True), ConfigMessage).ok is True
    obj = json.loads(encode(ConfigMessage()))
    del obj["ok"]
    assert decode(json.dumps(obj).encode(), ConfigMessage).ok is True
    measurement = json.loads(encode(Measurement(1, 0.1, ())))
    del measurement["u_applied"]
    assert decode(json.dumps(measurement).encode(), Measurement).u_applied == (0.0, 0.0, 0.0)
    estimate = json.loads(encode(StateEstimate(1, 0.1, 0.1, 0.1, STATE, STATE)))
    del estimate["accepted"]
    assert decode(json.dumps(estimate).encode(), StateEstimate).accepted == 0


@pytest.mark.parametrize(("field", "low"), [("gamma", -math.pi), ("v_f", -MAX_RATE)])
def test_ecu_status_lower_bounds_are_inclusive(field: str, low: float) -> None:
    assert getattr(decode(_with(ECU, **{field: low}), EcuStatus), field) == low
    with pytest.raises(ContractError, match=f"'{field}'"):
        decode(_with(ECU, **{field: low * 1.001}), EcuStatus)


def test_ecu_status_exit_codes_up_to_64_characters() -> None:
    assert decode(_with(ECU, exit_code="e" * 64), EcuStatus).exit_code == "e" * 64
    with pytest.raises(ContractError, match="'exit_code'"):
        decode(_with(ECU, exit_code="e" * 65), EcuStatus)


def test_a_reading_value_down_to_minus_max_value_is_accepted() -> None:
    r = Reading("gnss", 0.1, {"x": -MAX_VALUE}).to_payload()
    assert Reading.from_payload(r, "r").values["x"] == -MAX_VALUE
    with pytest.raises(ContractError):
        Reading.from_payload({**r, "values": {"x": -MAX_VALUE * 1.001}}, "r")


def test_a_measurement_holds_up_to_64_readings() -> None:
    reading = Reading("gnss", 0.1, {"x": 1.0})
    assert len(decode(encode(Measurement(1, 0.1, (reading,) * 64)), Measurement).readings) == 64
    with pytest.raises(ContractError, match="at most 64"):
        decode(encode(Measurement(1, 0.1, (reading,) * 65)), Measurement)


def test_a_state_estimate_names_up_to_32_rejection_reasons_and_t_state_is_not_negative() -> None:
    def estimate(reasons: int, t_state: float = 0.1) -> bytes:
        rejected = {f"r{i}": 1 for i in range(reasons)}
        return encode(StateEstimate(1, 0.1, 0.1, t_state, STATE, STATE, 3, rejected))

    assert len(decode(estimate(32), StateEstimate).rejected) == 32
    with pytest.raises(ContractError, match="'rejected'"):
        decode(estimate(33), StateEstimate)
    with pytest.raises(ContractError, match="'t_state'"):
        decode(estimate(1, t_state=-0.5), StateEstimate)


@pytest.mark.parametrize(
    "message",
    [
        Reading("gnss", 0.1, {"x": 1.0}),
        Measurement(1, 0.1, ()),
        StateEstimate(1, 0.1, 0.1, 0.1, STATE, STATE),
    ],
)
def test_measurement_messages_are_frozen(message: Any) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        message.t = 5.0


def test_a_full_mailbox_of_more_than_256_items_counts_what_it_drops() -> None:
    box: Mailbox[int] = Mailbox(maxlen=300)
    for i in range(302):
        box.put(i)
    assert box.dropped == 2 and len(box) == 300


def test_get_all_returns_an_item_that_arrives_while_it_waits() -> None:
    box: Mailbox[int] = Mailbox()
    threading.Timer(0.05, box.put, args=(7,)).start()
    assert box.get_all(timeout=30.0) == [7]  # returns as soon as the item is there


def test_the_run_tracker_remembers_the_last_64_replaced_runs() -> None:
    tracker = RunTracker()
    for i in range(66):
        tracker.classify(f"run{i}")  # run0 .. run64 replaced, run65 current
    assert tracker.classify("run1") == "old"  # the 64th most recent replaced run
    assert tracker.classify("run0") == "new"  # the 65th: forgotten


def test_valid_credentials_go_into_the_config() -> None:
    config = json.loads(with_auth(loopback(7447), "plant", "secret", "/tmp/dict.txt"))
    assert config["transport"]["auth"]["usrpwd"] == {
        "user": "plant",
        "password": "secret",
        "dictionary_file": "/tmp/dict.txt",
    }


def test_a_remote_endpoint_is_refused_unless_allowed() -> None:
    with pytest.raises(ContractError, match="not on loopback"):
        check_safe(config_from(REMOTE, allow_remote=True))
    with pytest.raises(ContractError, match="not on loopback"):
        open_session(REMOTE)  # refused before any session opens


def test_a_payload_of_another_type_is_refused_for_its_type() -> None:
    for other in (Command(1, 0.1, (1.0, 0.0, 0.0)), ECU):
        for expected in (Plan, SolveRequest, PlantState):
            with pytest.raises(ContractError, match=f"expected a '{expected.TYPE}' payload"):
                decode(encode(other), expected)


def test_an_unsupported_version_is_shown_to_20_characters() -> None:
    with pytest.raises(ContractError, match=r"version abcdefghijklmnopqrst;"):
        decode(_with(ECU, version="abcdefghijklmnopqrstuvwxyz"), EcuStatus)


def test_text_is_at_most_200_characters_by_default() -> None:
    assert text("t" * 200, "n") == "t" * 200
    with pytest.raises(ContractError, match="at most 200 characters"):
        text("t" * 201, "n")


def test_a_matrix_must_be_a_list_of_rows_of_exactly_its_columns() -> None:
    with pytest.raises(ContractError, match="'m' must be a list of at most"):
        matrix("abc", "m", 1)
    with pytest.raises(ContractError, match=r"'m'\[0\] must be a list of 2 numbers"):
        matrix([[0.0, 1.0, 2.0]], "m", 2)


def test_free_form_integers_up_to_2_53_are_exact_and_accepted() -> None:
    assert plain_json(MAX_SEQ, "x") == MAX_SEQ
    with pytest.raises(ContractError, match="too large"):
        plain_json(MAX_SEQ + 1, "x")


def test_a_large_integer_that_needs_no_digit_correction_is_sized_right() -> None:
    with pytest.raises(ContractError, match="<31-digit integer>"):
        integer(2 * 10**30, "n")


def test_a_mailbox_holds_64_items_by_default() -> None:
    box: Mailbox[int] = Mailbox()
    assert [box.offer(i) for i in range(65)] == [True] * 64 + [False]


def test_times_are_0_to_1e9_s() -> None:
    reading = Reading("gnss", 1e9, {"x": 1.0})
    assert Reading.from_payload(reading.to_payload(), "r").t == 1e9
    estimate = StateEstimate(1, 1e9, 0.1, 0.1, STATE, STATE)
    assert decode(encode(estimate), StateEstimate).t == 1e9
    for message, kind in (
        (Measurement(1, 1e9 + 0.5, ()), Measurement),
        (Measurement(1, -0.5, ()), Measurement),
        (StateEstimate(1, -0.5, 0.1, 0.1, STATE, STATE), StateEstimate),
        (GatewayAck(1, -0.5, 0), GatewayAck),
    ):
        with pytest.raises(ContractError, match="'t'"):
            decode(encode(message), kind)


def test_a_reading_without_its_optional_std_and_quality_is_accepted() -> None:
    r = Reading.from_payload({"sensor": "gamma", "t": 0.1, "values": {"gamma": 0.2}}, "r")
    assert (r.std, r.quality) == ({}, "fixed")


def test_vectors_of_the_wrong_length_are_a_programming_error_on_encoding() -> None:
    for message in (
        Measurement(1, 0.1, (), u_applied=(1.0, 2.0)),
        StateEstimate(1, 0.1, 0.1, 0.1, STATE[:5], STATE),
        StateEstimate(1, 0.1, 0.1, 0.1, STATE, STATE[:5]),
        PlantState(1, 0.1, STATE[:5]),
    ):
        with pytest.raises(ValueError):
            encode(message)


def test_only_measurement_layout_1_is_read() -> None:
    payload = json.loads(encode(Measurement(1, 0.1, ())))
    for layout in (0, 2):
        with pytest.raises(ContractError, match="measurement layout"):
            decode(json.dumps({**payload, "layout": layout}).encode(), Measurement)


def test_a_state_estimate_counts_0_accepted_readings_by_default_and_needs_an_object() -> None:
    assert StateEstimate(1, 0.1, 0.1, 0.1, STATE, STATE).accepted == 0
    payload = json.loads(encode(StateEstimate(1, 0.1, 0.1, 0.1, STATE, STATE)))
    with pytest.raises(ContractError, match="'rejected' must be an object"):
        decode(json.dumps({**payload, "rejected": [1, 2]}).encode(), StateEstimate)


@pytest.mark.parametrize(
    ("entry", "ok"),
    [
        (("x_t", 1e6), True),
        (("x_t", 1e6 + 0.5), False),
        (("theta_r", 1e4), True),
        (("theta_r", 1e4 + 0.5), False),
    ],
)
def test_state_bounds_are_1e6_m_and_1e4_rad(entry: tuple[str, float], ok: bool) -> None:
    names = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")
    x = tuple(entry[1] if n == entry[0] else v for n, v in zip(names, STATE, strict=True))
    payload = encode(PlantState(1, 0.1, x))
    if ok:
        assert decode(payload, PlantState).x == x
    else:
        with pytest.raises(ContractError, match="'state' is out of range"):
            decode(payload, PlantState)


def test_plant_state_time_is_at_most_1e9_s() -> None:
    assert decode(encode(PlantState(1, 1e9, STATE)), PlantState).t == 1e9
    with pytest.raises(ContractError, match="'t'"):
        decode(encode(PlantState(1, 1e9 + 0.5, STATE)), PlantState)


@pytest.mark.parametrize(
    "message",
    [
        PlantState(1, 0.1, STATE),
        SolveRequest(STATE),
        GatewayAck(1, 0.1, 0),
        ConfigMessage(),
        ZenohEndpoints(),
    ],
    ids=lambda m: type(m).__name__,
)
def test_every_message_is_frozen(message: Any) -> None:
    field = dataclasses.fields(message)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(message, field, None)


def test_unknown_field_names_are_shown_to_40_characters() -> None:
    name = "u" * 39 + "vw"
    with pytest.raises(ContractError, match=r"unknown field\(s\) \['" + "u" * 39 + "v'\\]"):
        decode(_with(ECU, **{name: 1}), EcuStatus)


def test_a_matrix_row_shorter_than_its_columns_is_refused() -> None:
    with pytest.raises(ContractError, match=r"'m'\[0\] must be a list of 2 numbers"):
        matrix([[0.0]], "m", 2)


def test_free_form_json_checks_every_value_after_a_text_or_null() -> None:
    for value in ([math.inf, "x"], [math.inf, None], [math.inf, True]):
        with pytest.raises(ContractError, match="must be finite"):
            plain_json(value, "changes")


def test_key_spaces_are_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        KeySpace().prefix = "x"  # type: ignore[misc]


def test_a_full_mailbox_of_more_than_256_items_refuses_an_offer() -> None:
    box: Mailbox[int] = Mailbox(maxlen=300)
    assert all(box.offer(i) for i in range(300))
    assert not box.offer(300) and len(box) == 300 and box.dropped == 0


def test_estimate_and_status_times_are_not_negative() -> None:
    with pytest.raises(ContractError, match="'t_est'"):
        decode(encode(StateEstimate(1, 0.1, -0.5, 0.1, STATE, STATE)), StateEstimate)
    with pytest.raises(ContractError, match="'t'"):
        decode(_with(ECU, t=-0.5), EcuStatus)


def test_a_plan_of_300_steps_is_accepted() -> None:
    plan = Plan(1, 0.1, 0.1, (STATE,) * 301, ((1.0, 0.0, 0.0),) * 300)
    assert len(decode(encode(plan), Plan).inputs) == 300


def test_a_config_message_is_ok_by_default() -> None:
    assert ConfigMessage().ok is True


def test_a_run_id_parsed_twice_is_the_same_run() -> None:
    tracker = RunTracker()
    tracker.classify(json.loads('"run-a"'))
    assert tracker.classify(json.loads('"run-a"')) == "current" and tracker.new_runs == 0


@pytest.mark.parametrize("port", [True, "7447", 7447.0, 0, 65536])
def test_a_port_must_be_an_integer_1_to_65535(port: object) -> None:
    with pytest.raises(ContractError, match=r"port must be an integer in 1\.\.65535"):
        loopback(port)  # type: ignore[arg-type]


def test_multicast_scouting_must_be_false_not_null() -> None:
    config = json.loads(REMOTE.replace("192.0.2.1", "127.0.0.1"))
    for enabled in (None, True):
        config["scouting"]["multicast"]["enabled"] = enabled
        with pytest.raises(ContractError, match="scouting/multicast/enabled to false"):
            config_from(json.dumps(config))
