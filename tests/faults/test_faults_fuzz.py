"""Decoders not covered by tests/contract and tests/gateway: the gateway ack, the gateway core's
CAN input, and the gateway fed arbitrary nmpc/cmd payloads (never a frame carrying a command)."""

from __future__ import annotations

import contextlib
import json

import can
import json_strategies
from hypothesis import given, settings
from hypothesis import strategies as st

from contract import Command, ContractError, GatewayAck, decode
from gateway.core import GatewayCore
from gateway.frames import ArticulatedCmd

json_values = json_strategies.json_values(max_size=3, max_leaves=12)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200))
def test_gateway_ack_from_any_bytes(data: bytes) -> None:
    with contextlib.suppress(ContractError):
        decode(data, GatewayAck)


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.sampled_from(["seq", "t", "counter", "clamped", "counts"]), json_values))
def test_gateway_ack_fields_are_validated(fields: dict) -> None:
    payload = json.dumps({"type": "gateway_ack", "version": 1, **fields}).encode()
    try:
        ack = decode(payload, GatewayAck)
    except ContractError:
        return
    assert isinstance(ack.seq, int) and 0 <= ack.counter <= 15


@settings(max_examples=300, deadline=None)
@given(
    st.integers(0, 0x1FFFFFFF),
    st.booleans(),
    st.binary(max_size=64),
    st.integers(0, 15),
    st.booleans(),
)
def test_gateway_core_reads_any_frame(
    ident: int, ext: bool, data: bytes, dlc: int, fd: bool
) -> None:
    core = GatewayCore()
    msg = can.Message(
        arbitration_id=ident if ext else ident & 0x7FF,
        is_extended_id=ext,
        data=data[:64] if fd else data[:8],
        is_fd=fd,
        check=False,
    )
    msg.dlc = dlc
    core.on_frame(0.0, msg)  # must not raise


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.binary(max_size=80) | json_values.map(lambda v: json.dumps(v).encode()), max_size=8)
)
def test_garbage_commands_never_put_an_engaged_frame_on_the_bus(payloads: list[bytes]) -> None:
    """What the bridge does with nmpc/cmd payloads: decode or drop; only a decoded, valid
    command can make the gateway send an engaged frame, and only with finite values."""
    core = GatewayCore()
    core.set_alive(0.0, True)
    for i, payload in enumerate(payloads):
        try:
            command = decode(payload, Command)
        except ContractError:
            emission = core.on_tick(0.1 * i)  # nothing decoded: the stream only ages
            accepted = False
        else:
            emission = core.on_command(0.1 * i, command, lockstep=True)
            accepted = core.watch.latest is command
        for msg in emission.messages:
            frame = core.codec.decode(msg)
            if isinstance(frame, ArticulatedCmd) and frame.mode == "engaged":
                assert accepted
