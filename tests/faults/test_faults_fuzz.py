"""Decoders not covered by tests/contract and tests/gateway: the gateway ack, the gateway core's
CAN input, and the gateway fed arbitrary nmpc/cmd payloads (never a frame carrying a command)."""

from __future__ import annotations

import contextlib
import json
import math
from collections import Counter

import can
import json_strategies
from hypothesis import event, given, settings
from hypothesis import strategies as st
from near_valid import counted, near_valid

from contract import Command, ContractError, GatewayAck, decode, encode
from gateway.codec import CanCodec
from gateway.core import CoreConfig, GatewayCore
from gateway.frames import ArticulatedCmd, EcuSession

json_values = json_strategies.json_values(max_size=3, max_leaves=12)
SESSION = 0x5EED1234  # the ECU's session token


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


def _feed(payloads: list[bytes], outcomes: Counter[str]) -> None:
    """What the bridge does with nmpc/cmd payloads: decode or drop; only a decoded, valid, fresh
    command can make the gateway send an engaged frame, and then with exactly its values."""
    core = GatewayCore(CoreConfig(ecu_timeout_s=5.0))  # the ECU's session heard once, at t = 0
    core.on_frame(0.0, core.codec.encode(EcuSession(SESSION, counter=0)).message)
    core.set_alive(0.0, True)
    for i, payload in enumerate(payloads):
        now = 0.1 * i
        try:
            command = decode(payload, Command)
        except ContractError:
            emission = core.on_tick(now)  # nothing decoded: the stream only ages
            accepted = None
            outcomes["undecodable"] += 1
        else:
            emission = core.on_command(now, command, lockstep=True)
            accepted = command if core.watch.latest is command else None
            outcomes["decoded, accepted" if accepted else "decoded, refused"] += 1
        for msg in emission.messages:
            frame = core.codec.decode(msg, SESSION)
            if isinstance(frame, ArticulatedCmd) and frame.mode == "engaged":
                assert accepted is not None, (payload, frame)
                assert all(math.isfinite(v) for v in (frame.v_f, frame.omega1, frame.omega2))
                _assert_carries(core.codec, frame, accepted)
                outcomes["engaged frames"] += 1


def _assert_carries(codec: CanCodec, frame: ArticulatedCmd, command: Command) -> None:
    """The engaged frame carries this command's values (as the codec scales and clamps them),
    not an older command's."""
    own = codec.encode(ArticulatedCmd("engaged", *command.u, session=SESSION)).message
    own = codec.decode(own, SESSION)
    assert (frame.v_f, frame.omega1, frame.omega2) == (own.v_f, own.omega1, own.omega2)


def _command_payload(seq: int, u: tuple[float, float, float] = (1.0, 0.05, -0.05)) -> dict:
    return json.loads(encode(Command(seq, 0.1 * seq, u, "track", "ok", 2.0, 0)))


@st.composite
def command_streams(draw: st.DrawFn) -> list[bytes]:
    """A stream of near-valid nmpc/cmd payloads (each seq's own valid command, one field
    perturbed, or left valid; a replayed or a stale command), with plain garbage between them."""
    out = []
    for seq in range(draw(st.integers(1, 8))):
        kinds = ("valid", "perturbed", "perturbed", "garbage", "replayed", "stale")
        choice = draw(st.sampled_from(kinds))
        valid = _command_payload(seq)
        if choice == "valid":
            out.append(json.dumps(valid).encode())
        elif choice in ("replayed", "stale"):  # decodes, but is no newer or no longer fresh
            valid = _command_payload(max(seq - 1, 0)) if choice == "replayed" else valid
            valid["t"] = max(0.0, 0.1 * seq - (0.0 if choice == "replayed" else 0.5))
            out.append(json.dumps(valid).encode())
        elif choice == "perturbed":
            out.append(draw(near_valid(valid)).text.encode())
        else:
            out.append(
                draw(st.binary(max_size=40) | json_values.map(lambda v: json.dumps(v).encode()))
            )
    return out


def test_garbage_commands_never_put_an_engaged_frame_on_the_bus() -> None:
    def one(payloads: list[bytes], outcomes: Counter[str]) -> None:
        before = outcomes["engaged frames"]
        _feed(payloads, outcomes)
        event("an engaged frame sent" if outcomes["engaged frames"] > before else "only off")

    outcomes = counted(command_streams(), one, max_examples=200)
    # Every branch reached: refused garbage, refused decoded commands, engaged frames.
    assert outcomes["undecodable"] >= 100, outcomes
    assert outcomes["decoded, refused"] >= 5, outcomes
    assert outcomes["decoded, accepted"] >= 100 and outcomes["engaged frames"] >= 100, outcomes
