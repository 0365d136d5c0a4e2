"""AUTOSAR E2E profile 2 pieces: the CRC-8 (via cantools) and the alive-counter check of a receiver.

Profile 2 uses a DataIDList of 16 entries indexed by the counter; this project uses one data ID per
frame for all 16 entries (the DBC attribute E2E_DataID), which profile 2 permits."""

from __future__ import annotations

import math
from typing import Literal

from cantools.autosar.end_to_end import compute_profile2_crc

COUNTER_MODULO = 16
CounterVerdict = Literal["first", "ok", "repeated", "jump"]
RATIO_EPS = 1e-6  # 0.3 / 0.1 is 2.9999999999999996 in floats: still 3 cycles


def profile2_crc(payload: bytes, data_id: int) -> int:
    """CRC-8 (AUTOSAR, 0x2F) over bytes 1..n-1 and the data ID; byte 0 is the CRC's own place."""
    crc = compute_profile2_crc(payload, data_id)
    if crc is None:  # only for payloads shorter than 2 bytes, which no DBC frame has
        raise ValueError("E2E profile 2 needs at least 2 bytes")
    return crc


def counter_tolerance(timeout_s: float, cycle_s: float) -> int:
    """The `max_delta_counter` that accepts exactly the frame losses the timeout accepts.

    With a frame every `cycle_s`, n lost frames in a row leave a gap of (n + 1)·cycle_s, which
    the timeout accepts while it is <= `timeout_s`: counter steps up to floor(timeout / cycle).
    A stricter counter faults on gaps the timeout was set to allow: at the 50 ms real-time
    cycle with max_delta 2, two lost frames in a row (a 150 ms gap), about once per 10^4 frames
    at 1 % loss. Capped at 15: a step of 16 aliases to a repeated 4-bit counter."""
    if not (math.isfinite(timeout_s) and 0 < cycle_s <= timeout_s):  # NaN fails the comparison
        raise ValueError(
            f"counter_tolerance needs 0 < cycle_s <= timeout_s, got {cycle_s!r}, {timeout_s!r}"
        )
    return min(math.floor(timeout_s / cycle_s + RATIO_EPS), COUNTER_MODULO - 1)


class CounterCheck:
    """Receiver side of the alive counter: a step of 1..max_delta is fine (max_delta-1 frames lost),
    0 is a repeated frame, anything else a jump. `resync()` forgets the reference (after a fault)."""

    def __init__(self, max_delta: int) -> None:
        if not 1 <= max_delta < COUNTER_MODULO:
            raise ValueError(f"max_delta must be in 1..{COUNTER_MODULO - 1}, got {max_delta}")
        self.max_delta = max_delta
        self._last: int | None = None

    def check(self, counter: int) -> CounterVerdict:
        last, self._last = self._last, counter
        if last is None:
            return "first"
        delta = (counter - last) % COUNTER_MODULO
        if delta == 0:
            return "repeated"
        return "ok" if delta <= self.max_delta else "jump"

    def resync(self) -> None:
        self._last = None
