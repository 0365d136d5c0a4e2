"""The tcphub wire format: one length-prefixed, versioned binary record per CAN frame.

Record = ``u16 body_length`` (little-endian) + body; body =

| offset | size | field |
|---|---|---|
| 0 | 1 | version (``VERSION``) |
| 1 | 1 | flags: bit0 extended id, 1 remote, 2 error, 3 FD, 4 BRS, 5 ESI, 7 own frame |
| 2 | 4 | arbitration id, u32 |
| 6 | 1 | dlc (python-can meaning: byte count; for remote frames the requested count) |
| 7 | 8 | timestamp, f64, sender's wall clock (``time.time()``) |
| 15 | n | data, n = body_length − 15, 0..64 |

On accepting a client the hub first sends ``GREETING`` (``b"CANH"`` + version byte): a bus
waits for it, so once its constructor returns the hub knows it and it sees every later frame.

Bit 7 ("own frame") sent by a client asks the hub to echo the frame back to it; the hub sets it
on that echo only, so the receiver knows the frame is its own (``is_rx=False``). Every record is
fully validated on decode: a peer never receives a frame that ``encode`` would refuse.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import can
from can.util import CAN_FD_DLC

from can_tcp.errors import InvalidFrameError, MalformedRecordError

VERSION = 1
GREETING = b"CANH" + bytes([VERSION])
PREFIX = struct.Struct("<H")
HEADER = struct.Struct("<BBIBd")
MAX_DATA = 64
MIN_BODY = HEADER.size
MAX_BODY = HEADER.size + MAX_DATA
FLAGS_OFFSET = PREFIX.size + 1  # index of the flags byte inside a whole record

EXTENDED, REMOTE, ERROR, FD, BRS, ESI = (1 << bit for bit in range(6))
OWN = 1 << 7
KNOWN_FLAGS = EXTENDED | REMOTE | ERROR | FD | BRS | ESI | OWN
MAX_EXTENDED_ID = 0x1FFFFFFF
MAX_STANDARD_ID = 0x7FF
FD_LENGTHS = frozenset(CAN_FD_DLC)


@dataclass(frozen=True)
class Record:
    """A decoded record: the frame plus whether it is the receiver's own (echoed) frame."""

    message: can.Message
    own: bool


def validate(msg: can.Message) -> None:
    """Raise InvalidFrameError unless ``msg`` is a frame a CAN (FD) controller could send."""
    _check_id(msg.arbitration_id, msg.is_extended_id)
    _check_kind(msg)
    _check_length(msg)


def _check_id(arbitration_id: object, extended: bool) -> None:
    if not isinstance(arbitration_id, int) or isinstance(arbitration_id, bool):
        raise InvalidFrameError(f"arbitration id must be an int, got {arbitration_id!r}")
    limit = MAX_EXTENDED_ID if extended else MAX_STANDARD_ID
    if not 0 <= arbitration_id <= limit:
        kind = "an extended (29-bit)" if extended else "a standard (11-bit)"
        raise InvalidFrameError(
            f"arbitration id 0x{arbitration_id:X} out of range for {kind} id (max 0x{limit:X})"
        )


def _check_kind(msg: can.Message) -> None:
    if msg.is_remote_frame and msg.is_error_frame:
        raise InvalidFrameError("a frame cannot be both a remote and an error frame")
    if msg.is_fd and msg.is_remote_frame:
        raise InvalidFrameError("CAN FD has no remote frames")
    if not msg.is_fd and (msg.bitrate_switch or msg.error_state_indicator):
        raise InvalidFrameError("bitrate_switch / error_state_indicator need is_fd=True")


def _check_length(msg: can.Message) -> None:
    length = len(msg.data)
    dlc = msg.dlc
    if msg.is_remote_frame:
        if length:
            raise InvalidFrameError(f"a remote frame carries no data, got {length} bytes")
        if not 0 <= dlc <= 8:
            raise InvalidFrameError(f"remote frame dlc must be 0..8, got {dlc}")
        return
    if dlc != length:
        raise InvalidFrameError(f"dlc {dlc} does not match the data length {length}")
    if msg.is_fd and length not in FD_LENGTHS:
        raise InvalidFrameError(
            f"CAN FD data length must be one of {sorted(FD_LENGTHS)}, got {length}"
        )
    if not msg.is_fd and length > 8:
        raise InvalidFrameError(f"classic CAN carries at most 8 data bytes, got {length}")


def encode(msg: can.Message, timestamp: float, own: bool = False) -> bytes:
    """One record for ``msg`` stamped with ``timestamp``; raises InvalidFrameError."""
    validate(msg)
    if not math.isfinite(timestamp) or timestamp < 0:
        raise InvalidFrameError(f"timestamp must be finite and >= 0, got {timestamp!r}")
    data = bytes(msg.data)
    header = HEADER.pack(VERSION, _flags(msg, own), msg.arbitration_id, msg.dlc, timestamp)
    return PREFIX.pack(len(header) + len(data)) + header + data


def _flags(msg: can.Message, own: bool) -> int:
    bits = (
        (msg.is_extended_id, EXTENDED),
        (msg.is_remote_frame, REMOTE),
        (msg.is_error_frame, ERROR),
        (msg.is_fd, FD),
        (msg.bitrate_switch, BRS),
        (msg.error_state_indicator, ESI),
        (own, OWN),
    )
    return sum(bit for is_set, bit in bits if is_set)


def body_length(prefix: bytes | bytearray | memoryview) -> int:
    """The body length announced by a 2-byte prefix; raises MalformedRecordError if impossible."""
    (length,) = PREFIX.unpack(prefix)
    if not MIN_BODY <= length <= MAX_BODY:
        raise MalformedRecordError(f"record length {length} outside {MIN_BODY}..{MAX_BODY}")
    return length


def decode_body(body: bytes | bytearray | memoryview) -> Record:
    """Decode and validate one record body; raises MalformedRecordError on any defect."""
    if not MIN_BODY <= len(body) <= MAX_BODY:
        raise MalformedRecordError(f"record body of {len(body)} bytes")
    version, flags, arbitration_id, dlc, timestamp = HEADER.unpack_from(body)
    if version != VERSION:
        raise MalformedRecordError(f"record version {version}, this side speaks {VERSION}")
    if flags & ~KNOWN_FLAGS:
        raise MalformedRecordError(f"unknown flag bits 0x{flags & ~KNOWN_FLAGS:02X}")
    if not math.isfinite(timestamp) or timestamp < 0:
        raise MalformedRecordError(f"timestamp {timestamp!r} is not a finite time >= 0")
    msg = can.Message(
        timestamp=timestamp,
        arbitration_id=arbitration_id,
        is_extended_id=bool(flags & EXTENDED),
        is_remote_frame=bool(flags & REMOTE),
        is_error_frame=bool(flags & ERROR),
        is_fd=bool(flags & FD),
        bitrate_switch=bool(flags & BRS),
        error_state_indicator=bool(flags & ESI),
        dlc=dlc,
        data=bytes(body[MIN_BODY:]),
        check=False,
    )
    try:
        validate(msg)
    except InvalidFrameError as exc:
        raise MalformedRecordError(f"record holds an invalid frame: {exc}") from None
    return Record(msg, own=bool(flags & OWN))


def with_own_flag(record: bytes | bytearray | memoryview, own: bool) -> bytes:
    """A copy of a whole record with the "own frame" bit set or cleared."""
    copy = bytearray(record)
    copy[FLAGS_OFFSET] = (copy[FLAGS_OFFSET] | OWN) if own else (copy[FLAGS_OFFSET] & ~OWN)
    return bytes(copy)


class RecordReader:
    """Splits a byte stream into records; keeps a partial record until its bytes arrive."""

    def __init__(self) -> None:
        self._buffer = bytearray()

    def feed(self, chunk: bytes) -> None:
        self._buffer += chunk

    def pop(self) -> tuple[bytes, Record] | None:
        """The next whole record (raw bytes, decoded), None if incomplete.

        Raises MalformedRecordError; the stream cannot be resynchronised after that (there is no
        frame delimiter), so the caller must drop the connection.
        """
        if len(self._buffer) < PREFIX.size:
            return None
        end = PREFIX.size + body_length(self._buffer[: PREFIX.size])
        if len(self._buffer) < end:
            return None
        raw = bytes(self._buffer[:end])
        del self._buffer[:end]
        return raw, decode_body(raw[PREFIX.size :])

    @property
    def pending(self) -> int:
        """Bytes of an incomplete record still buffered."""
        return len(self._buffer)
