"""Each bound of the contract on both sides, where mutation testing found one side unguarded:
positions and angles of a state on their own, Plan Ts, EcuStatus phi, the ack counter, error
text lengths, defaults of optional fields, and what a refusal message names."""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

from contract import (
    Command,
    ConfigMessage,
    ContractError,
    EcuStatus,
    GatewayAck,
    Plan,
    PlantState,
    SolveReply,
    decode,
    encode,
)
from contract.messages import MAX_ANGLE, MAX_POSITION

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


@pytest.mark.parametrize(("ts", "ok"), [(1e-6, True), (60.0, True), (0.0, False), (-0.1, False)])
def test_plan_ts_bounds(ts: float, ok: bool) -> None:
    payload = _with(PLAN, Ts=ts)
    if ok:
        assert decode(payload, Plan).Ts == ts
    else:
        with pytest.raises(ContractError, match="'Ts'"):
            decode(payload, Plan)


@pytest.mark.parametrize(
    ("phi", "ok"), [(-math.pi, True), (math.pi, True), (-3.15, False), (3.15, False)]
)
def test_ecu_status_phi_bounds(phi: float, ok: bool) -> None:
    payload = _with(EcuStatus(9, 0.9, "engaged", "none", 0.1, 0.0, 1.5, 40, 2), phi=phi)
    if ok:
        assert decode(payload, EcuStatus).phi == phi
    else:
        with pytest.raises(ContractError, match="'phi'"):
            decode(payload, EcuStatus)


@pytest.mark.parametrize(("counter", "ok"), [(0, True), (15, True), (16, False), (-1, False)])
def test_gateway_ack_counter_is_0_to_15(counter: int, ok: bool) -> None:
    payload = _with(GatewayAck(7, 0.7, 3, (), {}), counter=counter)
    if ok:
        assert decode(payload, GatewayAck).counter == counter
    else:
        with pytest.raises(ContractError, match="'counter'"):
            decode(payload, GatewayAck)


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
