"""Property-based fuzzing of the CAN decoders: any ID, DLC, bytes, flags -> no exception, and
garbage never becomes a command (nor an engaged ECU)."""

from __future__ import annotations

import can
from hypothesis import given, settings
from hypothesis import strategies as st

from gateway.codec import CanCodec
from gateway.ecu_rules import EcuRules
from gateway.frames import ArticulatedCmd, Rejected
from sil.virtual_ecu import VirtualEcu

CODEC = CanCodec()
OUR_IDS = [m.frame_id for m in CODEC.db.messages]


@st.composite
def frames(draw: st.DrawFn) -> can.Message:
    fd = draw(st.booleans())
    data = draw(st.binary(max_size=64 if fd else 8))
    extended = draw(st.booleans())
    arbitration_id = draw(
        st.one_of(st.sampled_from(OUR_IDS), st.integers(0, 0x1FFFFFFF if extended else 0x7FF))
    )
    return can.Message(
        arbitration_id=arbitration_id,
        is_extended_id=extended or arbitration_id > 0x7FF,
        data=data,
        dlc=draw(st.integers(0, 15)) if draw(st.booleans()) else len(data),
        is_fd=fd,
        is_remote_frame=draw(st.booleans()) and not fd,
        is_error_frame=draw(st.booleans()),
        check=False,
    )


def _is_canonical(frame: object, msg: can.Message) -> bool:
    """A decode is only legitimate if it re-encodes to exactly the received bytes."""
    return bytes(CODEC.encode(frame).message.data) == bytes(msg.data)  # type: ignore[arg-type]


@settings(max_examples=1500, deadline=None)
@given(frames())
def test_decode_never_raises_and_only_accepts_canonical_frames(msg: can.Message) -> None:
    got = CODEC.decode(msg)
    if not isinstance(got, Rejected):
        assert msg.is_extended_id and not msg.is_fd and not msg.is_remote_frame
        assert not msg.is_error_frame and len(msg.data) == 8
        if isinstance(got, ArticulatedCmd):
            assert _is_canonical(got, msg)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(min_size=8, max_size=8), max_size=40))
def test_random_payloads_on_the_command_id_never_engage_the_ecu(payloads: list[bytes]) -> None:
    rules = EcuRules()
    for k, data in enumerate(payloads):
        msg = can.Message(arbitration_id=CODEC.cmd.frame_id, data=data)
        frame = CODEC.decode(msg)
        if isinstance(frame, ArticulatedCmd | Rejected):
            rules.on_frame(0.02 * k, frame)
        out = rules.update(0.02 * k)
        assert not out.engaged and (out.omega1, out.omega2) == (0.0, 0.0)
    assert rules.counts.applied == 0


@settings(max_examples=100, deadline=None)
@given(st.lists(frames(), max_size=30))
def test_virtual_ecu_survives_any_traffic(messages: list[can.Message]) -> None:
    with (
        can.Bus(interface="virtual", channel="fuzz", receive_own_messages=False) as tx,
        can.Bus(interface="virtual", channel="fuzz", receive_own_messages=False) as rx,
    ):
        ecu = VirtualEcu(rx)
        for msg in messages:
            tx.send(msg)
        ecu.receive(0.0)
        out = ecu.inputs(0.0)
        assert not out.engaged and ecu.counts.frames_applied == 0
