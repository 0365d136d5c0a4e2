"""Any bytes into any decoder: a ContractError or a valid message, never another exception; and
near-valid payloads (a real message with one field perturbed) that do reach the field checks:
each is accepted as a finite, in-range message that round-trips, or refused naming its field."""

from __future__ import annotations

import contextlib
import json
import math
from collections import Counter
from typing import Any

import json_strategies
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st
from near_valid import Perturbation, counted, near_valid

from contract import (
    Command,
    ConfigMessage,
    ContractError,
    EcuStatus,
    GatewayAck,
    Plan,
    PlantState,
    SolveReply,
    SolveRequest,
    decode,
    encode,
)
from contract.messages import MAX_ANGLE, MAX_POSITION, MAX_RATE, MESSAGE_TYPES

json_values = json_strategies.json_values()

_CMD = Command(7, 0.7, (1.2, 0.05, -0.03), "fallback", "Solve_Succeeded", 3.5, 1)
_PLAN = Plan(
    7,
    0.7,
    0.1,
    tuple((0.1 * i, 0.2, 0.3, 0.1, -0.1, 0.05) for i in range(3)),
    ((1.0, 0.01, -0.01), (1.1, 0.0, 0.02)),
)
VALID: dict[type, Any] = {
    PlantState: PlantState(7, 0.7, (10.0, -3.5, 0.3, 0.1, -0.05, 0.2), (1.0, 0.05, -0.02)),
    Command: _CMD,
    Plan: _PLAN,
    EcuStatus: EcuStatus(9, 0.9, "engaged", "none", 0.1, -0.2, 1.5, 40, 2),
    SolveRequest: SolveRequest(
        (1.0, 2.0, 0.1, 0.0, 0.0, 0.0), (0.5, 0.0, 0.0), 4, ((1.0, 2.0, 0.1, 0.0, 0.0, 0.0),) * 2
    ),
    SolveReply: SolveReply(True, _CMD, _PLAN, ""),
    ConfigMessage: ConfigMessage({"N": 30}, {"N": 60}, True, ""),
    GatewayAck: GatewayAck(7, 0.7, 12, ("v_f",), {"frames_sent": 3}),
}


def _numbers(value: Any) -> list[float]:
    if isinstance(value, bool):
        return []
    if isinstance(value, int | float):
        return [float(value)]
    if isinstance(value, dict):
        return [n for v in value.values() for n in _numbers(v)]
    if isinstance(value, list | tuple):
        return [n for v in value for n in _numbers(v)]
    return []


def _check_accepted(message: Any, kind: type) -> None:
    if isinstance(message, ConfigMessage):  # opaque option maps: the controller validates them
        assert isinstance(message.changes, dict) and isinstance(message.config, dict)
        return
    numbers = _numbers(message.to_payload())
    assert all(math.isfinite(n) for n in numbers), message
    if isinstance(message, PlantState):
        assert max(map(abs, message.x[:2])) <= MAX_POSITION
        assert max(map(abs, message.x[2:])) <= MAX_ANGLE
    if isinstance(message, Command | PlantState):
        u = message.u if isinstance(message, Command) else message.u_applied
        assert max(map(abs, u)) <= MAX_RATE
    assert decode(encode(message), kind) == message  # what is accepted round-trips


@pytest.mark.parametrize("kind", list(VALID), ids=lambda k: k.TYPE)
def test_near_valid_payloads_are_accepted_whole_or_refused_naming_the_field(kind: type) -> None:
    def one(p: Perturbation, outcomes: Counter[str]) -> None:
        try:
            message = decode(p.text.encode(), kind)
        except ContractError as exc:
            assert p.named_in(str(exc)), (p, str(exc))
            outcome = "refused, names the field"
        else:
            _check_accepted(message, kind)
            outcome = "accepted"
        event(f"{p.kind}: {outcome}")
        outcomes[outcome] += 1
        outcomes[p.kind] += 1

    outcomes = counted(near_valid(json.loads(encode(VALID[kind]))), one, max_examples=250)
    # Both branches were reached, and most perturbations are refusals that name their field.
    assert outcomes["accepted"] >= 10, outcomes
    assert outcomes["refused, names the field"] >= 100, outcomes
    assert outcomes["hostile"] >= 50 and outcomes["nudge"] >= 10, outcomes


@pytest.mark.parametrize("hostile", ["1.5", True, None, 10**400, [], {}])
@pytest.mark.parametrize("field", ["x_t", "theta_r", "phi"])
def test_every_hostile_state_entry_is_refused_by_name(field: str, hostile: Any) -> None:
    obj = json.loads(encode(VALID[PlantState]))
    obj["state"][field] = hostile
    with pytest.raises(ContractError, match=f"state.{field}"):
        decode(json.dumps(obj).encode(), PlantState)


@settings(max_examples=300, deadline=None)
@given(data=st.binary(max_size=256), kind=st.sampled_from(MESSAGE_TYPES))
def test_random_bytes(data: bytes, kind: type) -> None:
    with contextlib.suppress(ContractError):
        decode(data, kind)


@settings(max_examples=300, deadline=None)
@given(
    fields=st.dictionaries(st.sampled_from(["seq", "t", "u", "mode", "solve_ms", "x"]), json_values)
)
def test_random_command_objects_never_yield_non_finite(fields: dict) -> None:
    obj = {"type": "command", "version": 1, **fields}
    try:
        command = decode(json.dumps(obj).encode(), Command)
    except ContractError:
        return
    assert all(math.isfinite(v) for v in command.u)
