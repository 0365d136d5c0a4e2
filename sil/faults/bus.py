"""A python-can bus wrapper that damages the traffic of the bus it wraps (the gateway's).

Sent frames can be dropped (p), delayed (uniform jitter, order kept as on a real CAN wire) or
replaced by what `mutate` returns (bit flips, replays, repeats, jumped counters). Received
frames can be dropped too. Every ArticulatedCmd actually put on the bus is logged in order with
a label (injected or not, plus the caller's tag) so an ECU-side tap can tell which frame it got."""

from __future__ import annotations

import contextlib
import heapq
import itertools
import random
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import can

from gateway.codec import CanCodec

CMD_ID = CanCodec().cmd.frame_id
# (message, injected) pairs that replace one sent ArticulatedCmd; [] drops it.
Mutation = Callable[[int, can.Message], list[tuple[can.Message, bool]]]


@dataclass(frozen=True)
class SentCmd:
    """One ArticulatedCmd that went onto the bus."""

    data: bytes
    injected: bool
    tag: object  # what `tagger` said when it was sent (e.g. the command's seq)
    sent_wall: float


@dataclass
class FaultCounts:
    sent: int = 0
    dropped_tx: int = 0
    dropped_rx: int = 0
    injected: int = 0
    delayed: int = 0


class FaultyBus(can.BusABC):
    def __init__(
        self,
        inner: can.BusABC,
        *,
        drop_p: float = 0.0,
        drop_rx_p: float = 0.0,
        delay_s: tuple[float, float] | None = None,
        mutate: Mutation | None = None,
        tagger: Callable[[], object] | None = None,
        seed: int = 0,
        per_frame: bool = False,
    ) -> None:
        """per_frame: losses drawn per (direction, frame id) stream, so the n-th frame of an id
        is lost or not whatever the frames of other ids around it (real time, where the
        interleaving varies run to run); else one generator for everything (lockstep's pattern)."""
        self.inner = inner
        self.channel_info = f"faulty({inner.channel_info})"
        self.drop_p, self.drop_rx_p, self.delay_s = drop_p, drop_rx_p, delay_s
        self.mutate, self.tagger = mutate, tagger
        self.counts = FaultCounts()
        self.sent_cmds: deque[SentCmd] = deque()
        self._rng = random.Random(seed)
        self.seed, self.per_frame = seed, per_frame
        self._streams: dict[tuple[str, int], random.Random] = {}
        self._cmd_index = 0
        self._lock = threading.Lock()
        self._queue: list[tuple[float, int, can.Message, bool, object]] = []
        self._order = itertools.count()
        self._last_due = 0.0
        self._wake = threading.Condition(self._lock)
        self._closed = False
        self._sender: threading.Thread | None = None
        if delay_s is not None:
            self._sender = threading.Thread(target=self._deliver, name="faulty-bus", daemon=True)
            self._sender.start()
        super().__init__(channel=inner.channel_info)

    # -- sending ----------------------------------------------------------------------------
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        with self._lock:
            self.counts.sent += 1
            if self._lost("tx", msg.arbitration_id, self.drop_p):
                self.counts.dropped_tx += 1
                return
            out = [(msg, False)]
            if msg.arbitration_id == CMD_ID and self.mutate is not None:
                out = self.mutate(self._cmd_index, msg)
                self.counts.injected += sum(1 for _, injected in out if injected)
            if msg.arbitration_id == CMD_ID:
                self._cmd_index += 1
            tag = self.tagger() if self.tagger else None
            for message, injected in out:
                self._emit(message, injected, tag, timeout)

    def _emit(self, msg: can.Message, injected: bool, tag: object, timeout: float | None) -> None:
        if self.delay_s is None:
            self._put(msg, injected, tag, timeout)
            return
        lo, hi = self.delay_s
        due = max(self._last_due, time.monotonic() + self._rng.uniform(lo, hi))  # FIFO wire
        self._last_due = due
        heapq.heappush(self._queue, (due, next(self._order), msg, injected, tag))
        self.counts.delayed += 1
        self._wake.notify()

    def _put(self, msg: can.Message, injected: bool, tag: object, timeout: float | None) -> None:
        self.inner.send(msg, timeout=timeout)
        if msg.arbitration_id == CMD_ID:
            self.sent_cmds.append(SentCmd(bytes(msg.data), injected, tag, time.monotonic()))

    def _deliver(self) -> None:
        with self._lock:
            while not self._closed:
                if not self._queue:
                    self._wake.wait(0.1)
                    continue
                due = self._queue[0][0]
                if (wait := due - time.monotonic()) > 0:
                    self._wake.wait(wait)
                    continue
                _, _, msg, injected, tag = heapq.heappop(self._queue)
                with contextlib.suppress(can.CanError):  # a full bus loses it, as a real one
                    self._put(msg, injected, tag, 0.01)

    def _lost(self, direction: str, arbitration_id: int, p: float) -> bool:
        if not self.per_frame:
            return self._rng.random() < p
        stream = self._streams.get((direction, arbitration_id))
        if stream is None:  # a str seed is hashed with SHA-512: the same stream in every process
            stream = random.Random(f"{self.seed}:{direction}:{arbitration_id:x}")
            self._streams[(direction, arbitration_id)] = stream
        return stream.random() < p

    # -- receiving --------------------------------------------------------------------------
    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        msg = self.inner.recv(timeout=timeout)
        if msg is not None and self._lost("rx", msg.arbitration_id, self.drop_rx_p):
            self.counts.dropped_rx += 1
            return None, False
        return msg, False

    def shutdown(self) -> None:
        with self._lock:
            self._closed = True
            self._wake.notify()
        if self._sender is not None:
            self._sender.join(timeout=1.0)
        self.inner.shutdown()
        super().shutdown()


# -- mutations ------------------------------------------------------------------------------
def flip_bits(msg: can.Message, bits: list[int]) -> can.Message:
    data = bytearray(msg.data)
    for bit in bits:
        data[bit // 8] ^= 1 << (bit % 8)
    return _with_data(msg, bytes(data))


def with_counter(msg: can.Message, counter: int, codec: CanCodec, session: int = 0) -> can.Message:
    """The same command re-encoded (valid CRC, in the ECU's `session`) with another counter."""
    frame = codec.decode(msg, session)
    return codec.encode(_replace_counter(frame, counter)).message


def _replace_counter(frame: object, counter: int) -> object:
    from dataclasses import replace

    return replace(frame, counter=counter)  # type: ignore[type-var]


def _with_data(msg: can.Message, data: bytes) -> can.Message:
    return can.Message(
        arbitration_id=msg.arbitration_id, is_extended_id=True, data=data, dlc=len(data)
    )
