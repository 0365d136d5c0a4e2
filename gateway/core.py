"""The gateway's logic without I/O: commands and ECU frames in, CAN frames and status out.

Single-threaded and clock-agnostic: every call passes `now` (sim time in lockstep, wall time in
real time), so the same code runs deterministically under a sim clock and in a cyclic thread.

- A command for state k is accepted only while the controller's liveliness token exists, if it is
  newer than the last and (lockstep) neither older than the timeout nor more than the timeout
  ahead of the gateway's clock. It is clamped once to the DBC ranges; every frame
  (ArticulatedCmd, GSC, MSSC) carries that clamped command.
- The ECU is bound by its session token (EcuSession), folded into every ArticulatedCmd's CRC;
  without a current token (none heard yet, or the ECU silent for its DBC timeout) only "off" is
  sent. ArticulatedState is checked (CRC, alive counter, timeout) before it is believed.
- ArticulatedCmd carries the latest command while the stream is fresh, after the engage sequence;
  otherwise "off" frames: zero rates, v_f = 0, with the stop reason. Never silence.
- When the ECU reports it is not engaged while the gateway engaged it, the sequence restarts at
  once with `auto_reengage` (a SIL option), else "off" is held until the ECU reports off with
  no fault pending (exit code none after its operator acknowledged the fault, or a refused
  sequence) or a new session. While the ECU reports an unacknowledged fault no sequence starts.
- In lockstep `on_command` puts the command's frames out at once (the whole off->armed->engaged
  handshake in one burst when (re)engaging), `on_tick` sends "off" frames once the stream is stale.
  In real time `cycle` sends what is due; a command only updates what the next cycle sends."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace

import can

from contract import Command, EcuStatus
from gateway.codec import CanCodec
from gateway.curvature import Geometry, front_axle_curvature
from gateway.e2e import CounterCheck, counter_tolerance
from gateway.engage import EngageSequencer
from gateway.frames import (
    NO_SESSION,
    ArticulatedCmd,
    ArticulatedState,
    EcuSession,
    Encoded,
    GuidanceCommand,
    Heartbeat,
    Rejected,
    SpeedCommand,
)
from gateway.schedule import Schedule
from gateway.watch import TIME_EPS, CommandWatch

log = logging.getLogger(__name__)
HEARTBEAT_INITIAL = 251
# ECU exit codes that carry no fault to acknowledge: an "off" ECU showing one accepts a new engage
# sequence (sequence_error: it refused an out-of-order one and waits for off -> armed -> engaged).
NO_FAULT_PENDING = frozenset({"none", "sequence_error", "commanded_off", "remote_command_timeout"})
# A held "off" ends when the ECU shows its fault acknowledged or an engage it refused; an ECU
# switched off at the cab (commanded_off) stays off until its operator or a new session.
HOLD_RELEASED_BY = frozenset({"none", "sequence_error"})
HEARTBEAT_WRAP = 251  # sequence runs 0..250
# Longer than this, a tractor would drive on a dead controller's last command for too long.
MAX_COMMAND_TIMEOUT_S = 2.0
MAX_CMD_CYCLE_S = 0.075
# ArticulatedState exit codes of a fault; the ECU keeps them until its operator acknowledges.
FAULT_EXITS = frozenset(
    ("can_timeout", "bad_crc", "counter_repeated", "counter_jump", "out_of_range", "bad_frame")
)


@dataclass(frozen=True)
class CoreConfig:
    command_timeout_s: float = 0.2
    cmd_cycle_s: float = 0.05  # ArticulatedCmd in real time (DBC range 20-100 ms)
    iso_cycle_s: float = 0.1  # GSC, MSSC, heartbeat
    speed_limit: float = 2.5  # m/s, MSSC SpeedLimit
    # SIL option: re-run the handshake as soon as the ECU reports not engaged (off by default:
    # in the field the ECU's operator acknowledges first, the ECU then reports off / none).
    auto_reengage: bool = False
    reengage_holdoff_s: float = 0.25  # ignore state reports this long after engaging (in flight)
    ecu_timeout_s: float | None = None  # no valid ECU frame this long: ECU lost (None: the DBC's)
    geometry: Geometry = field(default_factory=Geometry)

    def __post_init__(self) -> None:
        _check_range("command_timeout_s", self.command_timeout_s, 0.0, MAX_COMMAND_TIMEOUT_S)
        # DBC range 20-100 ms, but one lost frame must leave a gap clearly inside the ECU's
        # 200 ms timeout: 2 cycles + 50 ms of jitter.
        _check_range("cmd_cycle_s", self.cmd_cycle_s, 0.02, MAX_CMD_CYCLE_S, low_open=False)
        _check_range("iso_cycle_s", self.iso_cycle_s, 0.0, 1.0)
        _check_range("speed_limit", self.speed_limit, 0.0, 30.0)
        _check_range("reengage_holdoff_s", self.reengage_holdoff_s, 0.0, 5.0, low_open=False)
        if self.ecu_timeout_s is not None:
            _check_range("ecu_timeout_s", self.ecu_timeout_s, 0.0, 5.0)


def _check_range(
    name: str, value: float, low: float, high: float, *, low_open: bool = True
) -> None:
    """A finite number in (low, high] (or [low, high]), else a ValueError naming the option."""
    ok = isinstance(value, int | float) and math.isfinite(value) and value <= high
    if not (ok and (low < value if low_open else low <= value)):
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}]"
        raise ValueError(f"{name} must be a number in {interval}, got {value!r}")


@dataclass
class LinkCounts:
    frames_sent: int = 0
    frames_received: int = 0
    frames_rejected: int = 0
    commands_received: int = 0
    commands_rejected: int = 0
    clamped: int = 0  # commands with at least one value limited to the physical range
    off_frames: int = 0
    deadline_misses: int = 0  # real time: late cycles; lockstep: commands after their step
    send_errors: int = 0
    reengages: int = 0
    state_rejected: int = 0  # ArticulatedState/EcuSession with a bad CRC or counter
    ecu_timeouts: int = 0  # the ECU fell silent for its timeout (session forgotten)
    ecu_sessions: int = 0  # session tokens learned (a new one: the ECU restarted)

    def as_dict(self) -> dict[str, int]:
        return dict(vars(self))


@dataclass(frozen=True)
class Emission:
    """Frames to put on the bus now, and which command (if any) they carry."""

    messages: tuple[can.Message, ...]
    command_seq: int | None = None
    cmd_counter: int | None = None  # alive counter of the last ArticulatedCmd among them
    clamped: tuple[str, ...] = ()


class GatewayCore:
    def __init__(self, config: CoreConfig | None = None, codec: CanCodec | None = None) -> None:
        self.config = config or CoreConfig()
        self.codec = codec or CanCodec()
        self.counts = LinkCounts()
        self.watch = CommandWatch(self.config.command_timeout_s)
        self.sequencer = EngageSequencer()
        self.ecu: ArticulatedState | None = None
        self.session = NO_SESSION  # the ECU's token while it is heard, else NO_SESSION
        self.last_error = ""
        self._ecu_timeout = self.config.ecu_timeout_s or self.codec.timeout_s(self.codec.state)
        self._heard_at: float | None = None  # last valid ArticulatedState or EcuSession
        # Both come every state cycle: a counter step is fine while its gap fits the timeout.
        cycle = self.codec.cycle_s(self.codec.state)
        steps = counter_tolerance(max(self._ecu_timeout, cycle), cycle)
        self._ecu_counters = {"state": CounterCheck(steps), "session": CounterCheck(steps)}
        iso = self.config.iso_cycle_s
        self._schedule = Schedule({"gsc": iso, "mssc": iso, "heartbeat": iso})
        self._counter = 0
        self._heartbeat = HEARTBEAT_INITIAL
        self._curvature = 0.0
        self._sent_seq: int | None = None
        self._status_seq = 0
        self._shutting_down = False
        self._was_fresh = False

    # ---- events -----------------------------------------------------------------------------
    def set_alive(self, now: float, alive: bool) -> Emission:
        """The controller's liveliness token appeared or vanished; on loss, "off" at once."""
        was_alive = self.watch.alive
        self.watch.set_alive(alive)
        if was_alive and not alive:
            return self._emit(now, burst=False, with_iso=False)
        return Emission(())

    def on_command(self, now: float, command: Command, *, lockstep: bool) -> Emission:
        """`now`: wall time in real time; in lockstep the latest plant time seen (or 0)."""
        self.counts.commands_received += 1
        if lockstep and command.t < now - self.config.command_timeout_s:
            return self._refuse(f"stale command seq {command.seq} for t={command.t} at {now}")
        if lockstep and command.t > now + self.config.command_timeout_s:
            return self._refuse(
                f"future-dated command seq {command.seq} for t={command.t} at {now}"
            )
        if not all(math.isfinite(v) for v in command.u) or len(command.u) != 3:
            return self._refuse(f"command seq {command.seq} has non-finite inputs {command.u}")
        if lockstep and command.t < now - 1e-9:
            self.counts.deadline_misses += 1  # the plant already moved on to a later step
        # The "not newer" check runs on the gateway's clock, never a command's own time.
        reason = self.watch.accept(now, command, stamp=command.t if lockstep else now)
        if reason:
            return self._refuse(reason)
        if not lockstep:
            return Emission(())
        return self._emit(max(now, command.t), burst=True, with_iso=True)

    def on_tick(self, now: float) -> Emission:
        """Lockstep: the sim clock advanced to `now`; keep "off" frames flowing if stale."""
        self._check_ecu_timeout(now)
        if self.watch.fresh(now) and self.session != NO_SESSION:
            return Emission(())
        return self._emit(now, burst=False, with_iso=True)

    def cycle(self, now: float) -> Emission:
        """Real time: one ArticulatedCmd cycle (and the ISO frames when due)."""
        return self._emit(now, burst=False, with_iso=True)

    def shutdown(self, now: float) -> Emission:
        """The last frames before the gateway stops: "off" (reason none), so the ECU disengages
        at once instead of by its timeout."""
        self._shutting_down = True
        self.watch.set_alive(False)
        return self._emit(now, burst=False, with_iso=True)

    def new_run(self, now: float) -> Emission:
        """A new plant run (its clock may start over) or a new bus: the old command stream, the
        ECU's alive counters and a hold no longer apply, cyclic frames are due on the new clock;
        the frame returned is "off", so a new handshake starts from off. The ECU's session
        stays until it times out (its new one may already have arrived)."""
        self.watch.latest = None
        self.sequencer.restart()
        for check in self._ecu_counters.values():
            check.resync()
        self._heard_at = now if self._heard_at is not None else None
        self._schedule = Schedule(self._schedule.cycles_s)
        return self._emit(now, burst=False, with_iso=False)

    def on_frame(self, now: float, msg: can.Message) -> EcuStatus | None:
        """A frame read from the bus; a valid ArticulatedState becomes the EcuStatus to publish."""
        self.counts.frames_received += 1
        self._check_ecu_timeout(now)
        frame = self.codec.decode(msg)
        if isinstance(frame, Rejected):
            if frame.kind != "foreign":
                self._reject_state(frame.reason)
            return None
        if isinstance(frame, EcuSession):
            if frame.token != self.session and self.session != NO_SESSION:
                # A new token is a restarted ECU: its counters start afresh (both frames).
                for check in self._ecu_counters.values():
                    check.resync()
            if self._counter_ok(now, "session", frame.counter):
                self._on_session(now, frame.token)
            return None
        if not isinstance(frame, ArticulatedState) or not self._counter_ok(
            now, "state", frame.counter
        ):
            return None
        self.ecu, self._heard_at = frame, now
        self._maybe_reengage(now, frame)
        self._status_seq += 1
        return EcuStatus(
            seq=self._status_seq,
            t=max(0.0, now),
            state=frame.state,
            exit_code=frame.exit_code,
            gamma=frame.gamma,
            phi=frame.phi,
            v_f=frame.v_f,
            frames_ok=self.counts.frames_received - self.counts.frames_rejected,
            frames_rejected=self.counts.frames_rejected,
        )

    # ---- frames -----------------------------------------------------------------------------
    def _emit(self, now: float, *, burst: bool, with_iso: bool) -> Emission:
        self._check_ecu_timeout(now)
        fresh = self.watch.fresh(now)
        self._log_staleness(now, fresh)
        command = self.watch.latest if fresh else None
        want = fresh and self.session != NO_SESSION and not self._ecu_fault_pending()
        u, clamped = self.codec.clamp_command(command.u) if command is not None else ((), ())
        messages: list[can.Message] = []
        for _ in range(len(("off", "armed", "engaged"))):  # a burst walks the handshake once
            mode = self.sequencer.next_mode(now, want)
            messages.append(self._articulated(mode, u, fresh))
            if not burst or not want or mode == "engaged" or self.sequencer.held:
                break
        if with_iso:
            messages.extend(self._iso_frames(now, mode, u))
        carried = command.seq if command is not None and mode == "engaged" else None
        if clamped and carried is not None and carried != self._sent_seq:
            self.counts.clamped += 1
        self._sent_seq = carried if carried is not None else self._sent_seq
        clamped_out = clamped if carried is not None else ()
        return Emission(tuple(messages), carried, (self._counter - 1) % 16, clamped_out)

    def _articulated(self, mode: str, u: tuple[float, ...], fresh: bool) -> can.Message:
        if mode == "engaged" and u:
            v_f, omega1, omega2 = u
            frame = ArticulatedCmd("engaged", v_f, omega1, omega2, counter=self._counter)
        else:
            # A stale stream names its cause; an "off" the gateway chose with a fresh stream (held,
            # no session, the ECU's fault not yet acknowledged) is a plain commanded off.
            own_choice = mode == "armed" or self._shutting_down or fresh
            reason = "none" if own_choice else self.watch.stop_reason()
            frame = ArticulatedCmd(mode, 0.0, 0.0, 0.0, reason, counter=self._counter)
            self.counts.off_frames += mode == "off"
        self._counter = (self._counter + 1) % 16
        encoded: Encoded = self.codec.encode(replace(frame, session=self.session))
        return encoded.message

    def _iso_frames(self, now: float, mode: str, u: tuple[float, ...]) -> list[can.Message]:
        commanding = mode == "engaged" and bool(u)
        v_f, omega1, omega2 = u if commanding else (0.0, 0.0, 0.0)
        # The steering ECU is told to steer only while the tractor ECU confirms it is engaged.
        steer = commanding and self._ecu_engaged()
        frames = []
        for name in self._schedule.take_due(now):
            if name == "gsc":
                frames.append(GuidanceCommand(self._update_curvature(v_f, omega1, omega2), steer))
            elif name == "mssc":
                direction = "reverse" if v_f < 0 else "forward"
                frames.append(SpeedCommand(abs(v_f), self.config.speed_limit, direction))
            else:
                frames.append(Heartbeat(self._heartbeat))
                self._heartbeat = _next_heartbeat(self._heartbeat)
        return [self.codec.encode(f).message for f in frames]

    def _update_curvature(self, v_f: float, omega1: float, omega2: float) -> float:
        gamma, phi = (self.ecu.gamma, self.ecu.phi) if self.ecu is not None else (0.0, 0.0)
        kappa = front_axle_curvature(v_f, omega1, omega2, gamma, phi, self.config.geometry)
        if kappa is not None:
            self._curvature = kappa
        return self._curvature

    # ---- helpers ----------------------------------------------------------------------------
    def _log_staleness(self, now: float, fresh: bool) -> None:
        """One line when the stream goes stale: the off frames that follow name it."""
        if self._was_fresh and not fresh and not self._shutting_down:
            age, latest = self.watch.age(now), self.watch.latest
            log.warning(
                "gateway: command stream stale (%s): sending off (%s)",
                f"last seq {latest.seq} {age:.3f} s old, limit {self.watch.timeout_s:g} s"
                if latest is not None and age is not None
                else "controller liveliness token gone",
                self.watch.stop_reason(),
            )
        self._was_fresh = fresh

    def _refuse(self, reason: str) -> Emission:
        self.counts.commands_rejected += 1
        self.last_error = reason
        log.warning("gateway: refused a command: %s", reason)
        return Emission(())

    def _maybe_reengage(self, now: float, frame: ArticulatedState) -> None:
        """The ECU's report decides: engaged by us but not engaged there (fault, off after a lost
        frame, a power cycle) restarts the sequence, or holds "off" for its operator."""
        if self.sequencer.held:
            if frame.state == "off" and frame.exit_code in HOLD_RELEASED_BY:
                self.sequencer.restart()
                self.counts.reengages += 1
            return
        since = self.sequencer.engaged_since
        if since is None or frame.state == "engaged":
            return
        # A report may be in flight as long as the ECU's frames may be late (its timeout): one
        # sent before the ECU read our "engaged" must not read as a disengage.
        holdoff = max(self.config.reengage_holdoff_s, self._ecu_timeout)
        if now - since >= holdoff - TIME_EPS:
            if self.config.auto_reengage:
                self.sequencer.restart()
                self.counts.reengages += 1
            else:
                self.sequencer.hold()
            self.last_error = f"ECU reports {frame.state} ({frame.exit_code}) while engaged"
            log.warning(
                "gateway: %s: %s",
                self.last_error,
                "engage sequence restarted" if self.config.auto_reengage else "off held",
            )

    def _on_session(self, now: float, token: int) -> None:
        self._heard_at = now
        if token == self.session:
            return
        if self.session != NO_SESSION:  # the ECU restarted: whatever was engaged is gone
            self.last_error = "ECU announced a new session: engage sequence restarted"
        self.session = token
        self.counts.ecu_sessions += 1
        self.sequencer.restart()

    def _counter_ok(self, now: float, frame: str, counter: int) -> bool:
        check = self._ecu_counters[frame]
        if self._heard_at is None or now - self._heard_at > self._ecu_timeout + TIME_EPS:
            check.resync()
        verdict = check.check(counter)
        if verdict in ("repeated", "jump"):
            self._reject_state(f"{frame} frame: counter {verdict} ({counter})")
            return False
        return True

    def _reject_state(self, reason: str) -> None:
        self.counts.frames_rejected += 1
        self.counts.state_rejected += 1
        self.last_error = reason

    def _check_ecu_timeout(self, now: float) -> None:
        """No valid ECU frame for its timeout: forget the session and the state, send off."""
        if self._heard_at is None or now - self._heard_at <= self._ecu_timeout + TIME_EPS:
            return
        if self.session != NO_SESSION or self.ecu is not None:
            self.counts.ecu_timeouts += 1
            self.last_error = f"no valid frame from the ECU for {self._ecu_timeout:g} s"
        self.session, self.ecu = NO_SESSION, None

    def _ecu_fault_pending(self) -> bool:
        """The ECU's last report shows a fault its operator has not acknowledged: an engage
        sequence now would be ignored, and one straddling the acknowledgement is out of order."""
        if self.ecu is None:
            return False
        return self.ecu.state == "fault" or (
            self.ecu.state == "off" and self.ecu.exit_code not in NO_FAULT_PENDING
        )

    def _ecu_engaged(self) -> bool:
        return self.ecu is not None and self.ecu.state == "engaged"


def _next_heartbeat(sequence: int) -> int:
    """ISO 11783-7: 251 ("initial") once at start-up, then 0, 1, ..., 250, 0, ..."""
    return 0 if sequence == HEARTBEAT_INITIAL else (sequence + 1) % HEARTBEAT_WRAP
