"""The virtual tractor ECU on a python-can bus: ArticulatedCmd in, FMU inputs out, ArticulatedState
and EcuSession (its session token) back. It applies the receiver rules of gateway.ecu_rules with the time the caller passes (sim time
in lockstep, wall time in real time), and knows nothing of the FMU: the runner passes the
measurements in and applies the returned inputs. Only ArticulatedCmd frames (valid or corrupt)
reach the rules: any other frame, even a corrupt one of the DBC, is ignored. A failing bus
receive is a lost bus: the rules fault with can_timeout, and the caller's loop goes on."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import can

from gateway.codec import CanCodec
from gateway.ecu_rules import EcuOutput, EcuRules, EcuRulesConfig
from gateway.frames import ArticulatedCmd, ArticulatedState, EcuSession, Rejected

log = logging.getLogger(__name__)


@dataclass
class EcuLinkCounts:
    frames_received: int = 0  # frames delivered by the bus filter (ArticulatedCmd ID)
    frames_rejected: int = 0  # corrupt (CRC, DLC, range) or counter errors
    frames_applied: int = 0
    state_frames_sent: int = 0
    session_frames_sent: int = 0  # EcuSession announcements
    send_errors: int = 0
    receive_errors: int = 0


class VirtualEcu:
    def __init__(
        self,
        bus: can.BusABC,
        rules: EcuRulesConfig | None = None,
        codec: CanCodec | None = None,
    ) -> None:
        self.bus = bus
        self.codec = codec or CanCodec()
        self.rules = EcuRules(rules)
        self.counts = EcuLinkCounts()
        self.last_command: ArticulatedCmd | None = None
        self.last_reject: Rejected | None = None
        self._counter = 0
        self._session_counter = 0

    @property
    def receive_ids(self) -> tuple[int, ...]:
        """For the bus filter (gateway.bus.open_bus)."""
        return (self.codec.cmd.frame_id,)

    def receive(self, now: float, *, until_counter: int | None = None, timeout: float = 0.0) -> int:
        """Apply the frames waiting on the bus at time `now`. With `until_counter`, keep reading
        (up to `timeout` s of wall time) until the ArticulatedCmd with that alive counter came;
        without, read only what is already there. Returns the number of frames handled."""
        deadline = time.monotonic() + timeout
        handled = 0
        while True:
            wait = max(0.0, deadline - time.monotonic()) if until_counter is not None else 0.0
            try:
                msg = self.bus.recv(timeout=wait)
            except can.CanError as exc:
                self._bus_lost(now, exc)
                return handled
            if msg is None:
                return handled
            frame = self._on_message(now, msg)
            handled += frame is not None
            if until_counter is not None and frame is not None and frame.counter == until_counter:
                until_counter = None  # found: drain what else is already queued, then return

    def acknowledge(self, now: float) -> bool:
        """The operator acknowledges a fault at the ECU (see EcuRules.acknowledge)."""
        return self.rules.acknowledge(now)

    def announce(self) -> None:
        """EcuSession: the session token the gateway must fold into ArticulatedCmd."""
        frame = EcuSession(self.rules.session_token, counter=self._session_counter)
        self._session_counter = (self._session_counter + 1) % 16
        if self._send(self.codec.encode(frame).message):
            self.counts.session_frames_sent += 1

    def inputs(self, now: float) -> EcuOutput:
        """The FMU inputs (v_f, omega1, omega2) to apply from `now`, and the ECU's state."""
        return self.rules.update(now)

    def send_state(self, now: float, gamma: float, phi: float, v_f: float) -> None:
        """ArticulatedState with the measured gamma, phi, v_f and the current state/exit code."""
        frame = ArticulatedState(
            state=self.rules.state,
            exit_code=self.rules.exit_code,
            gamma=gamma,
            phi=phi,
            v_f=v_f,
            counter=self._counter,
        )
        self._counter = (self._counter + 1) % 16
        if self._send(self.codec.encode(frame).message):
            self.counts.state_frames_sent += 1
        self.announce()

    def _send(self, msg: can.Message) -> bool:
        try:
            self.bus.send(msg, timeout=0.01)
            return True
        except can.CanError:
            self.counts.send_errors += 1
            return False

    def _bus_lost(self, now: float, exc: can.CanError) -> None:
        if self.counts.receive_errors == 0:
            log.error("virtual ECU: CAN receive failed, the bus is lost: %s", exc)
        self.counts.receive_errors += 1
        self.rules.bus_lost(now)

    def step(self, now: float, gamma: float, phi: float, v_f: float) -> EcuOutput:
        """One real-time cycle: read what is there, report, return the inputs."""
        self.receive(now)
        self.send_state(now, gamma, phi, v_f)
        return self.inputs(now)

    def _on_message(self, now: float, msg: can.Message) -> ArticulatedCmd | None:
        if msg.arbitration_id != self.codec.cmd.frame_id or not msg.is_extended_id:
            return None  # only the command frame's own errors may fault the ECU
        frame = self.codec.decode(msg, self.rules.session_token)
        if isinstance(frame, Rejected) and frame.kind == "foreign":
            return None  # error and remote frames with the command's ID
        if not isinstance(frame, ArticulatedCmd | Rejected):
            return None
        self.counts.frames_received += 1
        before_rejected, before_applied = self.rules.counts.rejected, self.rules.counts.applied
        self.rules.on_frame(now, frame)
        self.counts.frames_rejected += self.rules.counts.rejected - before_rejected
        self.counts.frames_applied += self.rules.counts.applied - before_applied
        if isinstance(frame, Rejected):
            self.last_reject = frame
            return None
        self.last_command = frame
        return frame
