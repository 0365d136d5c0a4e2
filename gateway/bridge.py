"""The gateway process: Zenoh commands -> CAN frames, CAN ArticulatedState -> Zenoh ecu/status.

Threads: Zenoh callbacks (which only enqueue, never block) and one CAN reader feed a single event
queue; one core thread owns GatewayCore and the bus writes, so the logic is single-threaded
(deterministic under the lockstep clock). In real time the core thread is also
the cyclic sender: when it dies the bus goes silent (no kernel-side periodic send).

Clocks: `realtime` uses the wall clock (seconds since start); `lockstep` uses sim time, the
largest `t` seen on plant/state and on accepted nmpc/cmd (a future-dated command is refused and
never moves the clock), so timeouts run in sim time. The `run` id of the samples tells plant runs
apart: a new one restarts the clock at its own time and the link from "off" (a second
`tractor-sil plant` against a running gateway); late samples of a replaced run are ignored.

A lost bus (a restarted tcphub, an unplugged adapter): the CAN reader reopens a bus it opened
itself with bounded back-off; once a bus is back the core restarts the engage sequence, so the
first ArticulatedCmd on it is "off" (the ECU meanwhile timed out to its safe state by itself).
After `bus_lost_s` without a bus the gateway withdraws `alive/gateway`, sets `failed` with the
reason in `failure`, and its command exits non-zero: never a token without a bus behind it."""

from __future__ import annotations

import contextlib
import logging
import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import can
import zenoh

from contract import (
    Command,
    ContractError,
    EcuStatus,
    GatewayAck,
    KeySpace,
    PlantState,
    decode,
    encode,
    loopback,
)
from contract import encoding as contract_encoding
from contract.runs import RunTracker
from contract.zenoh_session import config_from
from gateway.bus import BusConfig, open_bus
from gateway.core import CoreConfig, Emission, GatewayCore

log = logging.getLogger(__name__)
ClockMode = Literal["realtime", "lockstep"]
PENDING_ALIVE_S = 0.5  # a command may precede its liveliness sample on another channel
READ_TIMEOUT_S = 0.05
RECONNECT_FIRST_S = 0.05  # back-off before the first reopen, doubled after each failure
RECONNECT_MAX_S = 1.0


@dataclass(frozen=True)
class GatewayConfig:
    keys: KeySpace = field(default_factory=KeySpace)
    zenoh_config: str | Path = field(default_factory=lambda: loopback(None))  # JSON5 text or file
    allow_remote: bool = False  # endpoints off loopback (field links between machines)
    bus: BusConfig = field(default_factory=BusConfig)
    clock: ClockMode = "lockstep"
    core: CoreConfig = field(default_factory=CoreConfig)
    bus_lost_s: float = 10.0  # give up (token withdrawn, `failed` set) after this long without bus

    def __post_init__(self) -> None:
        if self.clock not in ("realtime", "lockstep"):
            raise ValueError(f"clock must be 'realtime' or 'lockstep', got {self.clock!r}")
        lost = self.bus_lost_s
        if isinstance(lost, bool) or not (isinstance(lost, int | float) and 0.1 <= lost <= 3600):
            raise ValueError(f"bus_lost_s must be in [0.1, 3600] s, got {self.bus_lost_s!r}")


@dataclass(frozen=True)
class _Event:
    kind: str  # cmd | state | alive | can | bus_up | stop
    value: Any = None
    wall: float = 0.0


class Gateway:
    """Start with `start()` (or `with Gateway(...)`), stop with `stop()`. `bus` may be injected
    (e.g. a fault-injecting wrapper); then the caller owns it and closes it."""

    def __init__(self, config: GatewayConfig, bus: can.BusABC | None = None) -> None:
        self.config = config
        self.core = GatewayCore(config.core)
        self._own_bus = bus is None
        self._bus = bus
        self._events: queue.Queue[_Event] = queue.Queue()
        self._threads: list[threading.Thread] = []
        self._stopping = threading.Event()
        self._session: zenoh.Session | None = None
        self._subscribers: list[Any] = []
        self._declared: list[Any] = []
        self._t0 = time.monotonic()
        self._sim_now = 0.0
        self.handler_errors = 0  # events whose handling raised (logged with traceback)
        self._pending: _Event | None = None
        self._acked_seq: int | None = None
        self.runs = RunTracker()  # plant runs served one after another
        self._token: Any = None
        self.failed = threading.Event()  # the gateway gave up (its token is withdrawn)
        self.failure = ""  # why, in one line
        self.reconnects = 0  # buses reopened after a loss
        self.bus_lost_at: float | None = None  # monotonic time the bus went, while it is gone

    # ---- lifecycle --------------------------------------------------------------------------
    def __enter__(self) -> Gateway:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start(self) -> None:
        if self._bus is None:
            self._bus = open_bus(self.config.bus, self.core.codec.ecu_ids)
        zenoh_config = config_from(self.config.zenoh_config, allow_remote=self.config.allow_remote)
        self._session = zenoh.open(zenoh_config)
        keys = self.config.keys
        self._publishers = {
            "status": self._publisher(keys.ecu_status, contract_encoding(EcuStatus)),
            "ack": self._publisher(keys.gateway_ack, contract_encoding(GatewayAck)),
        }
        self._subscribe(self._session.declare_subscriber(keys.nmpc_cmd, self._enqueue("cmd")))
        if self.config.clock == "lockstep":
            self._subscribe(
                self._session.declare_subscriber(keys.plant_state, self._enqueue("state"))
            )
        liveliness = self._session.liveliness()
        self._subscribe(
            liveliness.declare_subscriber(
                keys.alive("controller"), self._enqueue("alive"), history=True
            )
        )
        self._token = liveliness.declare_token(keys.alive("gateway"))
        self._spawn(self._read_can, "gateway-can-rx")
        self._spawn(self._run, "gateway-core")

    def stop(self) -> None:
        if self._stopping.is_set():
            return
        self._stopping.set()
        self._events.put(_Event("stop"))
        for sub in self._subscribers:
            sub.undeclare()  # no more callbacks after this
        for thread in self._threads:
            thread.join(timeout=5.0)
        self._withdraw_token()
        for item in self._declared:
            item.undeclare()
        if self._session is not None:
            self._session.close()
        if self._own_bus and self._bus is not None:
            with contextlib.suppress(can.CanError, OSError, ValueError):
                self._bus.shutdown()  # may be a bus already lost and shut down

    def stats(self) -> dict[str, int]:
        return self.core.counts.as_dict()

    # ---- wiring -----------------------------------------------------------------------------
    def _publisher(self, key: str, encoding: str) -> zenoh.Publisher:
        assert self._session is not None
        publisher = self._session.declare_publisher(
            key,
            encoding=zenoh.Encoding(encoding),
            congestion_control=zenoh.CongestionControl.DROP,
            priority=zenoh.Priority.REAL_TIME,
            express=True,
        )
        self._declared.append(publisher)
        return publisher

    def _subscribe(self, subscriber: Any) -> None:
        self._subscribers.append(subscriber)

    def _spawn(self, target: Callable[[], None], name: str) -> None:
        thread = threading.Thread(target=target, name=name, daemon=True)
        self._threads.append(thread)
        thread.start()

    def _enqueue(self, kind: str) -> Callable[[zenoh.Sample], None]:
        """A Zenoh callback that only queues the sample for the core thread: it never blocks
        (the queue is unbounded) and never calls back into Zenoh; one thread hop fewer than a
        channel plus a forwarding thread."""

        def callback(sample: zenoh.Sample) -> None:
            if kind == "alive":
                value: Any = sample.kind == zenoh.SampleKind.PUT
            else:
                value = sample.payload.to_bytes()
            self._events.put(_Event(kind, value, time.monotonic()))

        return callback

    def _read_can(self) -> None:
        while not self._stopping.is_set():
            bus = self._bus
            assert bus is not None
            try:
                msg = bus.recv(timeout=READ_TIMEOUT_S)
            except (can.CanError, OSError, ValueError) as exc:
                log.error("gateway: CAN receive failed: %s; reconnecting", exc)
                self._reconnect(str(exc))
                if self.failed.is_set():
                    return  # gave up: the token is withdrawn, the owner stops the gateway
                continue
            if msg is not None:
                self._events.put(_Event("can", msg, time.monotonic()))

    def _reconnect(self, error: str) -> None:
        """Reopen the bus (or, when injected, wait for it) with bounded back-off; after
        `bus_lost_s` without one, give up."""
        lost_at, delay = time.monotonic(), RECONNECT_FIRST_S
        self.bus_lost_at = lost_at
        while not self._stopping.wait(delay):
            try:
                self._reopen_bus()
                self.reconnects += 1
                self.bus_lost_at = None
                log.warning("gateway: CAN bus back after %.1f s", time.monotonic() - lost_at)
                self._events.put(_Event("bus_up", None, time.monotonic()))
                return
            except (can.CanError, OSError, ValueError) as exc:
                error = str(exc)
            if time.monotonic() - lost_at >= self.config.bus_lost_s:
                self._give_up(f"CAN bus lost for {self.config.bus_lost_s:g} s: {error}")
                return
            delay = min(2.0 * delay, RECONNECT_MAX_S)

    def _reopen_bus(self) -> None:
        """An own bus is shut down and opened again; an injected one must answer a receive.
        Until a new bus is in place, sends go to the dead one and fail (counted)."""
        assert self._bus is not None
        if not self._own_bus:
            msg = self._bus.recv(timeout=0.0)
            if msg is not None:
                self._events.put(_Event("can", msg, time.monotonic()))
            return
        with contextlib.suppress(can.CanError, OSError, ValueError):
            self._bus.shutdown()
        self._bus = open_bus(self.config.bus, self.core.codec.ecu_ids)

    def _give_up(self, reason: str) -> None:
        log.error("gateway: %s; withdrawing alive/gateway", reason)
        self.failure = " ".join(reason.split())
        self._withdraw_token()
        self.failed.set()

    def _withdraw_token(self) -> None:
        token, self._token = self._token, None
        if token is not None:
            with contextlib.suppress(zenoh.ZError):
                token.undeclare()

    # ---- the core thread --------------------------------------------------------------------
    def _run(self) -> None:
        cycle = self.config.core.cmd_cycle_s
        next_cycle = self._wall()
        while True:
            timeout = max(0.0, next_cycle - self._wall()) if self._realtime else None
            try:
                event = self._events.get(timeout=timeout)
            except queue.Empty:
                event = None
            if event is not None and event.kind == "stop":
                self._send(self.core.shutdown(self._now()))
                return
            try:
                if self._realtime and self._wall() >= next_cycle:
                    next_cycle = self._on_cycle(next_cycle, cycle)
                if event is not None:
                    self._handle(event)
            except Exception:  # a bug for one event must not stop the CAN side (issue 13)
                self.handler_errors += 1
                log.exception("gateway: handling %s failed; going on", event and event.kind)

    def _on_cycle(self, scheduled: float, cycle: float) -> float:
        now = self._wall()
        if now - scheduled > 0.5 * cycle:
            self.core.counts.deadline_misses += 1
        self._send(self.core.cycle(now))
        # Stay on the cycle grid: a late cycle does not push every later one back (no drift);
        # slots missed entirely are skipped, not sent in a burst.
        scheduled += cycle
        if scheduled <= now:
            scheduled += (math.floor((now - scheduled) / cycle) + 1) * cycle
        return scheduled

    def _handle(self, event: _Event) -> None:
        if event.kind == "cmd":
            self._on_command(event)
        elif event.kind == "state":
            self._on_state(event.value)
        elif event.kind == "alive":
            self._on_alive(event.value)
        elif event.kind == "bus_up":
            # A new bus: the ECU on it starts from off, so the handshake does too ("off" first).
            self._send(self.core.new_run(self._now()))
        elif event.kind == "can":
            status = self.core.on_frame(self._now(), event.value)
            if status is not None:
                self._publishers["status"].put(encode(status))

    def _on_command(self, event: _Event) -> None:
        try:
            command = decode(event.value, Command)
        except ContractError as exc:
            self.core.counts.commands_rejected += 1
            self.core.last_error = str(exc)
            log.warning("gateway: rejected nmpc/cmd payload: %s", exc)
            return
        if not self._in_run(command.run, command.t):
            return
        if not self.core.watch.alive:
            if self._pending is not None:
                self._refuse_pending()
            self._pending = _Event("cmd", command, event.wall)  # liveliness may be in flight
            return
        self._command(command)

    def _command(self, command: Command) -> None:
        lockstep = not self._realtime
        emission = self.core.on_command(self._now(), command, lockstep=lockstep)
        if lockstep and self.core.watch.latest is command:
            # Only an accepted command (at most the timeout ahead) may move the sim clock.
            self._sim_now = max(self._sim_now, command.t)
        self._send(emission)

    def _on_state(self, payload: bytes) -> None:
        try:
            state = decode(payload, PlantState)
        except ContractError as exc:
            log.warning("gateway: ignored plant/state payload: %s", exc)
            return
        if not self._in_run(state.run, state.t):
            return
        self._sim_now = max(self._sim_now, state.t)
        self._send(self.core.on_tick(self._sim_now))

    def _in_run(self, run: str, t: float) -> bool:
        """False for a late sample of a replaced run. A new run (its state or, racing it, its
        first command) restarts the lockstep clock at its time and the link from "off"."""
        verdict = self.runs.classify(run)
        if verdict == "old":
            log.debug("gateway: ignored a late sample of a replaced run %s", run)
            return False
        if verdict == "new":
            log.info("gateway: new run %s at t=%g: clock reset, handshake from off", run, t)
            self._sim_now = t
            self._acked_seq, self._pending = None, None
            self._send(self.core.new_run(self._now()))
        return True

    def _on_alive(self, alive: bool) -> None:
        self._send(self.core.set_alive(self._now(), alive))
        pending, self._pending = self._pending, None
        if alive and pending is not None and time.monotonic() - pending.wall <= PENDING_ALIVE_S:
            self._command(pending.value)
        elif pending is not None:
            self._pending = pending
            self._refuse_pending()

    def _refuse_pending(self) -> None:
        self._pending = None
        self.core.counts.commands_received += 1
        self.core.counts.commands_rejected += 1
        self.core.last_error = "command without the controller's liveliness token"

    def _send(self, emission: Emission) -> None:
        assert self._bus is not None
        for msg in emission.messages:
            try:
                self._bus.send(msg, timeout=0.01)
                self.core.counts.frames_sent += 1
            except (can.CanError, OSError, ValueError) as exc:  # a lost bus: counted, not fatal
                self.core.counts.send_errors += 1
                self.core.last_error = f"CAN send failed: {exc}"
        seq = emission.command_seq
        if seq is not None and seq != self._acked_seq and emission.cmd_counter is not None:
            self._acked_seq = seq
            command = self.core.watch.latest
            t = command.t if command is not None else 0.0
            run = command.run if command is not None else ""
            ack = GatewayAck(seq, t, emission.cmd_counter, emission.clamped, self.stats(), run)
            self._publishers["ack"].put(encode(ack))

    # ---- clocks -----------------------------------------------------------------------------
    @property
    def _realtime(self) -> bool:
        return self.config.clock == "realtime"

    def _wall(self) -> float:
        return time.monotonic() - self._t0

    def _now(self) -> float:
        return self._wall() if self._realtime else self._sim_now
