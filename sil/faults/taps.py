"""Measuring taps on the real parts of a running loop: what the virtual ECU did with each frame
(accepted, rejected, applied, and whether the frame was injected), and a CAN monitor that records
every frame on the bus with its wall-clock arrival time."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import can

from gateway.bus import BusConfig, open_bus
from gateway.codec import CanCodec
from gateway.frames import ArticulatedCmd, EcuSession
from sil.faults.bus import CMD_ID, FaultyBus, SentCmd
from sil.virtual_ecu import VirtualEcu


@dataclass(frozen=True)
class EcuEvent:
    """One ArticulatedCmd frame the ECU handled."""

    now: float  # the ECU's clock (sim time in lockstep)
    wall: float
    sent: SentCmd | None  # what the fault bus logged for it (None without one)
    accepted: bool
    rejected: bool
    applied: bool
    state_after: str


class EcuTap:
    """Wraps the ECU's bus and rules of a running PlantNode; only observes."""

    def __init__(self, ecu: VirtualEcu, faulty: FaultyBus | None = None) -> None:
        self.ecu, self.faulty = ecu, faulty
        self.events: list[EcuEvent] = []
        self._current: SentCmd | None = None
        self._bus = ecu.bus
        self._on_frame = ecu.rules.on_frame
        ecu.bus = self  # type: ignore[assignment]
        ecu.rules.on_frame = self._rules_on_frame  # type: ignore[method-assign]

    # the part of the BusABC interface VirtualEcu uses
    def recv(self, timeout: float | None = None) -> can.Message | None:
        msg = self._bus.recv(timeout=timeout)
        if msg is not None and msg.arbitration_id == CMD_ID:
            self._current = self._match(bytes(msg.data))
        return msg

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._bus.send(msg, timeout=timeout)

    def _match(self, data: bytes) -> SentCmd | None:
        log = self.faulty.sent_cmds if self.faulty is not None else None
        while log:
            sent = log.popleft()
            if sent.data == data:
                return sent
        return None

    def _rules_on_frame(self, now: float, frame: object) -> None:
        counts = self.ecu.rules.counts
        before = (counts.accepted, counts.rejected, counts.applied)
        self._on_frame(now, frame)  # type: ignore[arg-type]
        after = (counts.accepted, counts.rejected, counts.applied)
        self.events.append(
            EcuEvent(
                now,
                time.monotonic(),
                self._current,
                after[0] > before[0],
                after[1] > before[1],
                after[2] > before[2],
                self.ecu.rules.state,
            )
        )
        self._current = None

    def injected(self) -> list[EcuEvent]:
        return [e for e in self.events if e.sent is not None and e.sent.injected]


@dataclass(frozen=True)
class Seen:
    wall: float
    msg: can.Message


class CanMonitor:
    """A separate reader on the run's bus (virtual channel or tcphub), like a candump."""

    def __init__(self, config: BusConfig) -> None:
        self.bus = open_bus(config, [])
        self.codec = CanCodec()
        self.frames: list[Seen] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name="can-monitor", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.bus.recv(timeout=0.02)
            except (can.CanError, OSError, ValueError):
                return
            if msg is not None:
                self.frames.append(Seen(time.monotonic(), msg))

    def commands(self, since: float = 0.0) -> list[tuple[float, ArticulatedCmd]]:
        """The ArticulatedCmd frames seen, each checked in the ECU session last announced."""
        out, session = [], 0
        for seen in list(self.frames):
            frame = self.codec.decode(seen.msg, session)
            if isinstance(frame, EcuSession):
                session = frame.token
            elif seen.wall >= since and isinstance(frame, ArticulatedCmd):
                out.append((seen.wall, frame))
        return out

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self.bus.shutdown()
