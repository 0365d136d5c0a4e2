"""Any bytes into any decoder: a ContractError or a valid message, never another exception."""

from __future__ import annotations

import contextlib
import json
import math

import json_strategies
from hypothesis import given, settings
from hypothesis import strategies as st

from contract import Command, ContractError, decode
from contract.messages import MESSAGE_TYPES

json_values = json_strategies.json_values()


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
