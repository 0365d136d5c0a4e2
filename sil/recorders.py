"""What a run keeps: every Zenoh sample of the vehicle (MCAP, plus the commands for the metrics)
and every CAN frame (candump .log and BLF through python-can's writers, decoded signals in MCAP)."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from pathlib import Path

import can
import cantools
import zenoh

from contract import Command, ContractError, KeySpace, decode
from contract.mailbox import Mailbox
from gateway.bus import BusConfig, open_bus
from gateway.codec import DEFAULT_DBC
from sil.mcap_log import McapLog

log = logging.getLogger("tractor_sil.recorder")


class ZenohRecorder:
    """Subscribes `<root>/**`: each sample goes to MCAP under its key, as the JSON it already is
    (no re-encoding on the hot path), stamped with the plant's sim time; commands are kept by seq
    for the metrics."""

    def __init__(
        self, session: zenoh.Session, keys: KeySpace, mcap: McapLog, sim_time: Callable[[], float]
    ) -> None:
        self.keys, self.mcap, self.sim_time = keys, mcap, sim_time
        self.commands: dict[int, Command] = {}
        self.samples = 0
        self.undecodable = 0
        self.duplicates = 0  # commands for a seq already recorded (kept out of the metrics)
        self.failures = 0  # samples whose recording raised (logged with traceback)
        self.error: OSError | None = None  # the first write failure (e.g. disk full)
        self._box: Mailbox[tuple[str, bytes, float]] = Mailbox(100_000)
        self._stop = threading.Event()
        self._sub = session.declare_subscriber(
            f"{keys.root}/**",
            lambda s: self._box.put((str(s.key_expr), s.payload.to_bytes(), self.sim_time())),
        )
        self._thread = threading.Thread(target=self._drain, name="zenoh-recorder", daemon=True)
        self._thread.start()

    def _drain(self) -> None:
        while not (self._stop.is_set() and len(self._box) == 0):
            for key, payload, t in self._box.get_all(0.05):
                try:
                    self._record(key, payload, t)
                except OSError as exc:
                    # Keep draining (the commands still count for the metrics), stop writing.
                    self.error = self.error or exc
                    self.mcap.abandon(exc)
                    log.error("recording to %s failed: %s", self.mcap.path, exc)
                except Exception:  # a bug for one sample must not end the recording
                    self.failures += 1
                    log.exception("recording a sample on %s failed; going on", key)

    def _record(self, key: str, payload: bytes, t: float) -> None:
        self.samples += 1
        topic = key.removeprefix(self.keys.root + "/")
        if not self.mcap.write_raw(topic, payload, t):
            self.undecodable += 1
            return
        if key == self.keys.nmpc_cmd:
            try:
                command = decode(payload, Command)
            except ContractError:
                self.undecodable += 1
                return
            # The first command for a seq is the one recorded: a duplicate or forged one later
            # never overwrites it (it still is in the MCAP, and counted).
            if command.seq in self.commands:
                self.duplicates += 1
                return
            self.commands[command.seq] = command

    def close(self) -> None:
        self._sub.undeclare()
        self._stop.set()
        self._thread.join(timeout=10.0)


class CanRecorder(can.Listener):
    """Its own handle on the bus, unfiltered: what a `candump -L any` beside the tractor sees.

    `sim_time()` maps the moment a frame is seen to sim time for MCAP (files keep bus time)."""

    def __init__(
        self, bus: BusConfig, out_dir: Path, mcap: McapLog, sim_time: Callable[[], float]
    ) -> None:
        self.db = cantools.database.load_file(str(DEFAULT_DBC))
        self.mcap, self.sim_time = mcap, sim_time
        self.frames = 0
        self.error: OSError | None = None
        self._seen: list[tuple[can.Message, float]] = []
        self.paths = {"candump": out_dir / "can.log", "blf": out_dir / "can.blf"}
        self._bus = open_bus(bus, [])
        self._writers = [
            can.CanutilsLogWriter(self.paths["candump"]),
            can.BLFWriter(self.paths["blf"]),
        ]
        listeners = [self, *(_OnChannel(w, self) for w in self._writers)]
        self._notifier = can.Notifier(self._bus, listeners, timeout=0.05)

    def on_message_received(self, msg: can.Message) -> None:
        # Decoding is left to close(): on the hot path a frame costs one append.
        self.frames += 1
        self._seen.append((msg, self.sim_time()))

    def close(self) -> None:
        """Stop listening, finish the log files, then decode every frame into the MCAP file."""
        self._notifier.stop()
        self._bus.shutdown()
        for writer in self._writers:
            try:
                writer.stop()
            except OSError as exc:
                self.error = self.error or exc
        try:
            for msg, t in self._seen:
                self._decode_to_mcap(msg, t)
        except OSError as exc:
            self.error = self.error or exc
            self.mcap.abandon(exc)
        self._seen.clear()

    def _decode_to_mcap(self, msg: can.Message, t: float) -> None:
        try:
            message = self.db.get_message_by_frame_id(msg.arbitration_id)
            signals = message.decode(bytes(msg.data), decode_choices=True)
        except (KeyError, ValueError, cantools.database.DecodeError) as exc:
            self.mcap.write("can/undecoded", "can_raw", _raw(msg, str(exc)), t)
            return
        values = {k: (v if isinstance(v, int | float) else str(v)) for k, v in signals.items()}
        self.mcap.write(f"can/{message.name}", message.name, {"t": t, **values}, t)


class _OnChannel(can.Listener):
    """Log every frame as channel 0 / can0: the in-process channel name means nothing to a
    log reader (and BLF stores channels as small integers)."""

    def __init__(self, writer: can.Listener, owner: CanRecorder) -> None:
        self.writer, self.owner = writer, owner

    def on_message_received(self, msg: can.Message) -> None:
        if self.owner.error is not None:
            return
        try:
            self.writer.on_message_received(_with_channel(msg))
        except OSError as exc:  # disk full: say so, and let the runner stop the loop
            self.owner.error = exc
            log.error("writing the CAN log failed: %s", exc)


def _with_channel(msg: can.Message) -> can.Message:
    return can.Message(
        timestamp=msg.timestamp,
        arbitration_id=msg.arbitration_id,
        is_extended_id=msg.is_extended_id,
        is_remote_frame=msg.is_remote_frame,
        is_error_frame=msg.is_error_frame,
        is_fd=msg.is_fd,
        bitrate_switch=msg.bitrate_switch,
        error_state_indicator=msg.error_state_indicator,
        dlc=msg.dlc,
        data=msg.data,
        channel=0,
        is_rx=msg.is_rx,
    )


def _raw(msg: can.Message, reason: str) -> dict[str, object]:
    return {"id": msg.arbitration_id, "data": bytes(msg.data).hex(), "reason": reason}
