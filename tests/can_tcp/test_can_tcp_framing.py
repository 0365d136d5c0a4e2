"""The tcphub wire format: round trips, validation on send, rejection of malformed records."""

from __future__ import annotations

import struct

import can
import pytest
from can.util import CAN_FD_DLC
from hypothesis import given
from hypothesis import strategies as st

from can_tcp.errors import InvalidFrameError, MalformedRecordError
from can_tcp.framing import (
    HEADER,
    PREFIX,
    VERSION,
    RecordReader,
    decode_body,
    encode,
    with_own_flag,
)


def _decode(record: bytes) -> can.Message:
    reader = RecordReader()
    reader.feed(record)
    item = reader.pop()
    assert item is not None and reader.pending == 0
    return item[1].message


@st.composite
def frames(draw: st.DrawFn) -> can.Message:
    extended = draw(st.booleans())
    arbitration_id = draw(st.integers(0, 0x1FFFFFFF if extended else 0x7FF))
    kind = draw(st.sampled_from(["data", "remote", "error", "fd"]))
    if kind == "remote":
        return can.Message(
            arbitration_id=arbitration_id,
            is_extended_id=extended,
            is_remote_frame=True,
            dlc=draw(st.integers(0, 8)),
        )
    if kind == "fd":
        length = draw(st.sampled_from(CAN_FD_DLC))
        return can.Message(
            arbitration_id=arbitration_id,
            is_extended_id=extended,
            is_fd=True,
            bitrate_switch=draw(st.booleans()),
            error_state_indicator=draw(st.booleans()),
            data=draw(st.binary(min_size=length, max_size=length)),
        )
    return can.Message(
        arbitration_id=arbitration_id,
        is_extended_id=extended,
        is_error_frame=kind == "error",
        data=draw(st.binary(max_size=8)),
    )


@given(frames(), st.floats(0, 4e9), st.booleans())
def test_every_valid_frame_round_trips(msg: can.Message, stamp: float, own: bool) -> None:
    record = encode(msg, stamp, own=own)
    reader = RecordReader()
    reader.feed(record)
    item = reader.pop()
    assert item is not None
    raw, decoded = item
    assert raw == record and decoded.own is own
    assert decoded.message.equals(msg, timestamp_delta=None, check_channel=False)
    assert decoded.message.timestamp == stamp
    assert decoded.message.dlc == msg.dlc


def test_records_split_across_chunks_are_reassembled() -> None:
    records = [encode(can.Message(arbitration_id=i, data=bytes([i]) * 8), 1.0) for i in range(5)]
    stream = b"".join(records)
    reader = RecordReader()
    got = []
    for i in range(0, len(stream), 7):
        reader.feed(stream[i : i + 7])
        while (item := reader.pop()) is not None:
            got.append(item[1].message.arbitration_id)
    assert got == list(range(5)) and reader.pending == 0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"arbitration_id": 0x20000000}, "out of range for an extended"),
        ({"arbitration_id": 0x800, "is_extended_id": False}, "out of range for a standard"),
        ({"arbitration_id": -1}, "out of range"),
        ({"arbitration_id": 1, "data": bytes(9)}, "at most 8 data bytes"),
        ({"arbitration_id": 1, "data": bytes(9), "is_fd": True}, "CAN FD data length"),
        ({"arbitration_id": 1, "data": bytes(65), "is_fd": True}, "CAN FD data length"),
        ({"arbitration_id": 1, "data": bytes(4), "dlc": 5}, "dlc 5 does not match"),
        ({"arbitration_id": 1, "is_remote_frame": True, "dlc": 9}, "remote frame dlc"),
        ({"arbitration_id": 1, "is_remote_frame": True, "is_fd": True}, "no remote frames"),
        ({"arbitration_id": 1, "bitrate_switch": True}, "need is_fd"),
        ({"arbitration_id": 1, "is_remote_frame": True, "is_error_frame": True}, "both"),
    ],
)
def test_invalid_frames_are_refused_with_a_can_error(kwargs: dict, match: str) -> None:
    msg = can.Message(**kwargs, check=False)
    with pytest.raises(InvalidFrameError, match=match) as info:
        encode(msg, 1.0)
    assert isinstance(info.value, can.CanError)


def test_non_finite_timestamp_is_refused() -> None:
    with pytest.raises(InvalidFrameError, match="timestamp"):
        encode(can.Message(arbitration_id=1), float("nan"))


def _body(version: int = VERSION, flags: int = 1, arb: int = 1, dlc: int = 0, ts: float = 1.0):
    return HEADER.pack(version, flags, arb, dlc, ts)


@pytest.mark.parametrize(
    ("body", "match"),
    [
        (_body(version=2), "version 2"),
        (_body(flags=0x40), "unknown flag"),
        (_body(flags=0, arb=0x800), "invalid frame"),
        (_body(arb=0x20000000), "invalid frame"),
        (_body(dlc=3) + b"\x01\x02", "invalid frame"),
        (_body(flags=1 | 8) + bytes(9), "invalid frame"),
        (_body(ts=float("inf")), "timestamp"),
        (_body(ts=-1.0), "timestamp"),
    ],
)
def test_malformed_bodies_are_rejected(body: bytes, match: str) -> None:
    with pytest.raises(MalformedRecordError, match=match):
        decode_body(body)


@pytest.mark.parametrize("length", [0, 14, 80, 0xFFFF])
def test_impossible_length_prefix_is_rejected_before_reading_a_body(length: int) -> None:
    reader = RecordReader()
    reader.feed(PREFIX.pack(length))
    with pytest.raises(MalformedRecordError, match="record length"):
        reader.pop()


def test_own_flag_toggles_only_that_bit() -> None:
    record = encode(can.Message(arbitration_id=0x0CFF101C, data=b"\x01\x02"), 5.0)
    echoed = with_own_flag(record, True)
    assert decode_body(echoed[PREFIX.size :]).own
    assert with_own_flag(echoed, False) == record
    assert _decode(echoed).equals(_decode(record))


def test_record_is_compact() -> None:
    record = encode(can.Message(arbitration_id=1, data=bytes(8)), 1.0)
    assert len(record) == 2 + 15 + 8
    assert struct.unpack_from("<H", record)[0] == 23
