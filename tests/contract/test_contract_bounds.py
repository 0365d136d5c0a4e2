"""Each bound of the contract on both sides, where mutation testing found one side unguarded:
positions and angles of a state on their own, Plan Ts, EcuStatus phi, the ack counter, error
text lengths, defaults of optional fields, and what a refusal message names."""

from __future__ import annotations

import dataclasses
import json
import math
import re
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
    SolveReply,
    SolveRequest,
    decode,
    encode,
)
from contract.fields import plain_json
from contract.measurement import Measurement, Reading, StateEstimate
from contract.messages import MAX_ANGLE, MAX_POSITION
from contract.zenoh_config import ZenohEndpoints, loopback, with_auth
from contract.zenoh_session import config_from

STATE = (1.0, 2.0, 0.3, 0.1, -0.05, 0.2)
CMD = Command(3, 0.3, (1.0, 0.0, 0.0))
PLAN = Plan(3, 0.3, 0.1, (STATE, STATE), ((1.0, 0.0, 0.0),))


def _with(message: Any, **changes: Any) -> bytes:
    obj = json.loads(encode(message))
    obj.update(changes)
    return json.dumps(obj).encode()


def _state(**entries: float) -> dict[str, float]:
    names = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")
    return {**dict(zip(names, STATE, strict=True)), **entries}


@pytest.mark.parametrize(
    "entries",
    [
        {"x_t": MAX_POSITION * 1.01},
        {"y_t": -MAX_POSITION * 1.01},
        {"theta_r": MAX_ANGLE * 1.01},
        {"phi": -MAX_ANGLE * 1.01},
    ],
)
def test_a_state_with_one_entry_out_of_range_is_refused(entries: dict[str, float]) -> None:
    """Positions alone or angles alone out of range: each is enough."""
    payload = _with(PlantState(1, 0.1, STATE, (0.0, 0.0, 0.0)), state=_state(**entries))
    with pytest.raises(ContractError, match="'state' is out of range"):
        decode(payload, PlantState)


def test_a_state_at_its_bounds_is_accepted() -> None:
    edge = _state(x_t=MAX_POSITION, y_t=-MAX_POSITION, theta_r=MAX_ANGLE, phi=-MAX_ANGLE)
    message = decode(_with(PlantState(1, 0.1, STATE, (0.0, 0.0, 0.0)), state=edge), PlantState)
    assert message.x[0] == MAX_POSITION and message.x[2] == MAX_ANGLE


def _accepted_or_refused(message: Any, field: str, value: Any, ok: bool) -> None:
    """`message` with `field` set to `value` decodes to that value (ok) or is refused by name."""
    payload, kind = _with(message, **{field: value}), type(message)
    if ok:
        assert getattr(decode(payload, kind), field) == value
    else:
        with pytest.raises(ContractError, match=f"'{field}'"):
            decode(payload, kind)


@pytest.mark.parametrize(("ts", "ok"), [(1e-6, True), (60.0, True), (0.0, False), (-0.1, False)])
def test_plan_ts_bounds(ts: float, ok: bool) -> None:
    _accepted_or_refused(PLAN, "Ts", ts, ok)


@pytest.mark.parametrize(
    ("phi", "ok"), [(-math.pi, True), (math.pi, True), (-3.15, False), (3.15, False)]
)
def test_ecu_status_phi_bounds(phi: float, ok: bool) -> None:
    _accepted_or_refused(EcuStatus(9, 0.9, "engaged", "none", 0.1, 0.0, 1.5, 40, 2), "phi", phi, ok)


@pytest.mark.parametrize(("counter", "ok"), [(0, True), (15, True), (16, False), (-1, False)])
def test_gateway_ack_counter_is_0_to_15(counter: int, ok: bool) -> None:
    _accepted_or_refused(GatewayAck(7, 0.7, 3, (), {}), "counter", counter, ok)


@pytest.mark.parametrize(
    "message", [SolveReply(False, None, None, ""), ConfigMessage({}, {}, False, "")]
)
def test_error_texts_up_to_2000_characters(message: Any) -> None:
    kind = type(message)
    assert decode(_with(message, error="e" * 2000), kind).error == "e" * 2000
    with pytest.raises(ContractError, match="'error' must be a string of at most 2000"):
        decode(_with(message, error="e" * 2001), kind)


def test_optional_command_fields_default_to_their_nominal_values() -> None:
    obj = json.loads(encode(CMD))
    for name in ("failures", "solver_status", "solve_ms"):  # mode is required
        obj.pop(name)
    command = decode(json.dumps(obj).encode(), Command)
    assert command == Command(3, 0.3, (1.0, 0.0, 0.0))
    assert (command.failures, command.solver_status, command.solve_ms) == (0, "", 0.0)


def test_unknown_fields_are_named_the_first_five_sorted() -> None:
    payload = _with(CMD, **{f"extra_{i}": 1 for i in range(7)})
    with pytest.raises(ContractError) as refused:
        decode(payload, Command)
    names = [f"extra_{i}" for i in range(5)]
    assert str(refused.value).endswith(f"unknown field(s) {names}")


def test_an_unreadable_integer_is_refused_with_the_parser_reason_first() -> None:
    """Python's own message is 'Exceeds the limit (4300 digits) ...; use sys.set_int_...': the
    reason, not the advice, is what the refusal shows."""
    payload = b'{"type": "command", "version": 1, "seq": ' + b"9" * 5000 + b"}"
    with pytest.raises(ContractError, match="cannot be read: Exceeds the limit") as refused:
        decode(payload, Command)
    assert "set_int_max_str_digits" not in str(refused.value)


@pytest.mark.parametrize("version", [0, 2, -1])
def test_only_version_1_is_spoken(version: int) -> None:
    with pytest.raises(ContractError, match=f"unsupported command version {version}"):
        decode(_with(CMD, version=version), Command)


def test_ecu_status_frame_counts_default_to_zero() -> None:
    obj = json.loads(encode(EcuStatus(9, 0.9, "engaged", "none", 0.1, 0.0, 1.5, 40, 2)))
    obj.pop("frames_ok")
    obj.pop("frames_rejected")
    status = decode(json.dumps(obj).encode(), EcuStatus)
    assert (status.frames_ok, status.frames_rejected) == (0, 0)
    built = EcuStatus(9, 0.9, "engaged", "none", 0.1, 0.0, 1.5)  # the dataclass defaults too
    assert (built.frames_ok, built.frames_rejected) == (0, 0)


def test_clamped_signal_names_up_to_64_characters() -> None:
    ack = GatewayAck(7, 0.7, 3, (), {})
    assert decode(_with(ack, clamped=["c" * 64]), GatewayAck).clamped == ("c" * 64,)
    with pytest.raises(ContractError, match="'clamped' must be a string of at most 64"):
        decode(_with(ack, clamped=["c" * 65]), GatewayAck)


def test_plain_json_allows_exactly_a_million_values() -> None:
    assert len(plain_json([0] * 999_999, "x")) == 999_999  # + the list itself: 10^6 values
    with pytest.raises(ContractError, match="'x' has more than 1000000 values"):
        plain_json([0] * 1_000_000, "x")


def _reading(**changes: Any) -> dict[str, Any]:
    return {**Reading("gnss", 0.1, {"x": 1.0}, {"x": 0.02}).to_payload(), **changes}


@pytest.mark.parametrize("part", ["values", "std"])
def test_reading_maps_hold_up_to_8_names_of_up_to_32_characters(part: str) -> None:
    eight = {f"k{i}": 0.1 for i in range(8)}
    assert len(getattr(Reading.from_payload(_reading(**{part: eight}), "r"), part)) == 8
    with pytest.raises(ContractError, match=f"'r.{part}' must be an object of"):
        Reading.from_payload(_reading(**{part: {**eight, "k8": 0.1}}), "r")
    long_name = {"n" * 32: 0.1}
    assert Reading.from_payload(_reading(**{part: long_name}), "r")
    with pytest.raises(ContractError, match=f"'r.{part} key' must be a string of at most 32"):
        Reading.from_payload(_reading(**{part: {"n" * 33: 0.1}}), "r")


@pytest.mark.parametrize(
    ("user", "password"), [("", "pw"), ("controller", ""), ("a:b", "pw"), ("controller", "p:w")]
)
def test_zenoh_credentials_must_be_non_empty_without_colons(user: str, password: str) -> None:
    with pytest.raises(ContractError, match="must be a non-empty string without ':'"):
        with_auth(loopback(7447), user, password)


def test_a_client_needs_no_listen_endpoints_a_peer_does() -> None:
    """(allow_remote: zenoh's own defaults are not loopback, the point here is the listen rule.)"""
    client = json.loads(loopback(None, [7447], mode="client"))
    client.pop("listen")
    config_from(json.dumps(client), allow_remote=True)  # accepted: a client only connects
    peer = {**client, "mode": "peer"}
    with pytest.raises(ContractError, match="explicit listen/endpoints"):
        config_from(json.dumps(peer), allow_remote=True)


@pytest.mark.parametrize(
    "message",
    [CMD, PLAN, SolveReply(False, None, None, ""), EcuStatus(9, 0.9, "off", "none", 0.0, 0.0, 0.0)],
    ids=lambda m: type(m).__name__,
)
def test_messages_are_immutable(message: Any) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        message.t = 1.0


def test_a_plan_has_one_more_state_row_than_input_rows() -> None:
    plan = Plan(3, 0.3, 0.1, (STATE,) * 4, ((1.0, 0.0, 0.0),) * 3)
    assert decode(encode(plan), Plan) == plan
    with pytest.raises(ContractError, match="one more state row"):
        decode(encode(Plan(3, 0.3, 0.1, (STATE,) * 6, ((1.0, 0.0, 0.0),) * 3)), Plan)


def test_the_measurement_layout_is_1_and_unknown_reading_keys_are_named_five() -> None:
    reading = Reading("gnss", 0.1, {"x": 1.0}, {"x": 0.02})
    payload = Measurement(4, 0.4, (reading,)).to_payload()
    assert payload["layout"] == 1  # what every peer speaks; a change must be a new version
    assert Measurement.from_payload(payload) == Measurement(4, 0.4, (reading,))
    keys = {f"z{i}": 0 for i in range(7)}
    with pytest.raises(ContractError) as refused:
        Reading.from_payload({**reading.to_payload(), **keys}, "r")
    assert str(refused.value).endswith(str([f"z{i}" for i in range(5)]))


def test_integers_of_30_digits_or_more_are_named_by_their_size() -> None:
    with pytest.raises(ContractError, match="too large: 31-digit integer"):
        plain_json([10**30], "x")
    with pytest.raises(ContractError, match=f"too large: {10**29}"):
        plain_json([10**29], "x")


@pytest.mark.parametrize(("port", "ok"), [(1, True), (65535, True), (0, False), (65536, False)])
def test_ports_are_1_to_65535(port: int, ok: bool) -> None:
    if ok:
        assert f"127.0.0.1:{port}" in loopback(port, [port])
    else:
        with pytest.raises(ContractError, match=re.escape("port must be an integer in 1..65535")):
            loopback(port)


@pytest.mark.parametrize("endpoint", ["127.0.0.1:7447", 7447, None])
def test_endpoints_must_name_their_protocol(endpoint: object) -> None:
    with pytest.raises(ContractError, match=re.escape("must look like tcp/127.0.0.1:7447")):
        ZenohEndpoints(connect=(endpoint,))  # type: ignore[arg-type]


def test_an_out_of_range_integer_is_shown_as_it_is() -> None:
    with pytest.raises(ContractError, match=r"'seq'.*-1"):
        decode(_with(CMD, seq=-1), Command)


def test_applied_inputs_default_to_zero() -> None:
    assert PlantState(1, 0.1, STATE).u_applied == (0.0, 0.0, 0.0)
    obj = json.loads(encode(PlantState(1, 0.1, STATE, (1.0, 0.0, 0.0))))
    obj.pop("u_applied")
    assert decode(json.dumps(obj).encode(), PlantState).u_applied == (0.0, 0.0, 0.0)
    assert Measurement(4, 0.4, ()).u_applied == (0.0, 0.0, 0.0)


def test_reading_values_are_bounded_at_1e7() -> None:
    assert Reading.from_payload(_reading(values={"x": 1e7}), "r").values["x"] == 1e7
    with pytest.raises(ContractError, match=re.escape("'r.values.x'")):
        Reading.from_payload(_reading(values={"x": 10_000_000.5}), "r")


def test_estimate_rejection_counts_have_names_of_up_to_32_characters() -> None:
    estimate = StateEstimate(3, 0.3, 0.3, 0.2, STATE, (0.01,) * 6, 2, {"r" * 32: 1})
    assert StateEstimate.from_payload(estimate.to_payload()) == estimate
    long_name = {**estimate.to_payload(), "rejected": {"r" * 33: 1}}
    with pytest.raises(ContractError, match="'rejected key' must be a string of at most 32"):
        StateEstimate.from_payload(long_name)


def test_digit_counts_are_exact_for_odd_and_even_estimates() -> None:
    with pytest.raises(ContractError, match="too large: 32-digit integer"):
        plain_json([10**31], "x")


def test_solve_request_u_prev_defaults_to_zero() -> None:
    request = SolveRequest(STATE, (0.5, 0.0, 0.0), 4, (STATE,) * 2)
    obj = json.loads(encode(request))
    obj.pop("u_prev")
    assert decode(json.dumps(obj).encode(), SolveRequest).u_prev == (0.0, 0.0, 0.0)


@pytest.mark.parametrize(("clamped", "counts"), [("v_f", {}), ([], [1]), ("v_f", [1])])
def test_an_ack_needs_a_clamped_list_and_a_counts_object(clamped: Any, counts: Any) -> None:
    with pytest.raises(ContractError, match="clamped must be a list, counts an object"):
        decode(_with(GatewayAck(7, 0.7, 3, (), {}), clamped=clamped, counts=counts), GatewayAck)


def test_rates_are_bounded_at_1000_and_plan_ts_at_60_s() -> None:
    at_limit = {"v_f": 1000.0, "omega1": 0.0, "omega2": 0.0}
    assert decode(_with(CMD, u=at_limit), Command).u[0] == 1000.0
    with pytest.raises(ContractError, match="'u' is out of range"):
        decode(_with(CMD, u={**at_limit, "v_f": 1000.5}), Command)
    with pytest.raises(ContractError, match="'Ts'"):
        decode(_with(PLAN, Ts=60.5), Plan)


def test_every_key_of_the_key_space_is_a_string_under_its_root() -> None:
    keys = KeySpace(prefix="farm/tractor", vehicle_id="t-01")
    expected = {
        "root": "",
        "plant_state": "/plant/state",
        "plant_measurement": "/plant/measurement",
        "nmpc_cmd": "/nmpc/cmd",
        "nmpc_estimate": "/nmpc/estimate",
        "nmpc_plan": "/nmpc/plan",
        "nmpc_solve": "/nmpc/solve",
        "nmpc_config": "/nmpc/config",
        "ecu_status": "/ecu/status",
        "gateway_ack": "/gateway/ack",
    }
    for name, tail in expected.items():
        assert getattr(keys, name) == f"farm/tractor/t-01{tail}", name


def test_zenoh_default_listen_endpoints_are_checked_for_loopback_too() -> None:
    """A client without listen endpoints gets zenoh's per-mode defaults (every interface)."""
    client = json.loads(loopback(None, [7447], mode="client"))
    client.pop("listen")
    with pytest.raises(ContractError, match="is not on loopback"):
        config_from(json.dumps(client))


def test_plain_json_names_a_bad_value_by_its_path_with_keys_cut_at_40() -> None:
    key = "k" * 50
    with pytest.raises(ContractError) as refused:
        plain_json({key: [1.0, math.inf]}, "changes")
    assert f"'changes.{'k' * 40}[1]' must be finite" in str(refused.value)
