"""The receiver rules of a steering ECU for ArticulatedCmd, as a pure state machine; time injected.

States: off -> armed -> engaged, and fault. It starts off; it engages only after a valid
off -> armed -> engaged sequence of consecutive valid frames; a 200 ms timeout, a bad CRC, a repeated
or jumping alive counter, an out-of-range value or a malformed frame puts it in fault, and from
fault only an "off" frame leads back (to off, then the sequence again). While not engaged the
outputs are zero rates and v_f ramped to 0 at the deceleration limit. The exit code says why it
last left engaged (or could not engage); it is cleared on the next engage."""

from __future__ import annotations

import math
from dataclasses import dataclass

from gateway.e2e import CounterCheck
from gateway.frames import ArticulatedCmd, Rejected

TIME_EPS = 1e-6  # sim times k*Ts are floats: 0.6 - 0.4 must count as 0.2

# Off frames carrying a gateway stop reason are reported as a remote command timeout.
_OFF_EXIT = {"none": "commanded_off", "command_timeout": "remote_command_timeout"}
_OFF_EXIT["controller_lost"] = "remote_command_timeout"
_FAULT_EXIT = {"bad_crc": "bad_crc", "out_of_range": "out_of_range", "bad_frame": "bad_frame"}


@dataclass(frozen=True)
class EcuRulesConfig:
    timeout_s: float = 0.2  # no valid ArticulatedCmd for longer than this while armed/engaged
    max_delta_counter: int = 2  # counter steps accepted (2: one lost frame tolerated)
    v_f_decel: float = 5.0  # m/s^2 when disengaged: 0.5 m/s per 0.1 s
    min_armed_s: float = 0.0  # dwell in armed before engaged is accepted


@dataclass(frozen=True)
class EcuOutput:
    """What the ECU applies to the machine now (the FMU inputs) and what it reports."""

    v_f: float
    omega1: float
    omega2: float
    state: str
    exit_code: str

    @property
    def engaged(self) -> bool:
        return self.state == "engaged"


@dataclass
class EcuCounts:
    accepted: int = 0  # valid frames (CRC, counter, range all fine)
    rejected: int = 0  # corrupt frames and counter errors
    applied: int = 0  # frames whose values were applied (engaged)
    faults: int = 0


class EcuRules:
    def __init__(self, config: EcuRulesConfig | None = None) -> None:
        self.config = config or EcuRulesConfig()
        self.state = "off"
        self.exit_code = "none"
        self.counts = EcuCounts()
        self._counter = CounterCheck(self.config.max_delta_counter)
        self._last_rx: float | None = None  # time of the last valid frame
        self._last_mode: str | None = None  # mode of the last valid frame (for the sequence)
        self._armed_since = 0.0
        self._latched = (0.0, 0.0, 0.0)  # (v_f, omega1, omega2) of the last engaged frame
        self._applied_v_f = 0.0
        self._last_update: float | None = None

    # ---- inputs -----------------------------------------------------------------------------
    def on_frame(self, now: float, frame: ArticulatedCmd | Rejected) -> None:
        """One received ArticulatedCmd frame (decoded, or the codec's rejection of it)."""
        self._check_timeout(now)
        if isinstance(frame, Rejected):
            if frame.kind != "foreign":
                self._reject(_FAULT_EXIT[frame.kind])
            return
        verdict = self._counter.check(frame.counter)
        if verdict in ("repeated", "jump"):
            self._reject(f"counter_{verdict}")
            return
        self.counts.accepted += 1
        self._transition(now, frame)
        self._last_rx, self._last_mode = now, frame.mode

    def update(self, now: float) -> EcuOutput:
        """The outputs at time `now` (applies the timeout and the v_f ramp)."""
        self._check_timeout(now)
        dt = 0.0 if self._last_update is None else max(0.0, now - self._last_update)
        self._last_update = now
        if self.state == "engaged":
            v_f, omega1, omega2 = self._latched
        else:
            step = self.config.v_f_decel * dt
            v_f = math.copysign(max(0.0, abs(self._applied_v_f) - step), self._applied_v_f)
            omega1 = omega2 = 0.0
        self._applied_v_f = v_f
        return EcuOutput(v_f, omega1, omega2, self.state, self.exit_code)

    # ---- the state machine ------------------------------------------------------------------
    def _transition(self, now: float, frame: ArticulatedCmd) -> None:
        mode, state = frame.mode, self.state
        if mode == "off":
            if state == "engaged" or (state == "armed" and frame.stop_reason != "none"):
                self.exit_code = _OFF_EXIT[frame.stop_reason]
            self.state = "off"
        elif state == "fault":
            return  # only "off" leaves fault
        elif mode == "armed":
            self._on_armed(now, state)
        else:
            self._on_engaged(now, state, frame)

    def _on_armed(self, now: float, state: str) -> None:
        if state == "engaged":
            self.state, self.exit_code = "armed", "commanded_off"
        elif state == "off":
            if self._last_mode == "off" and self._recent(now):
                self.state, self._armed_since = "armed", now
            else:
                self.exit_code = "sequence_error"

    def _on_engaged(self, now: float, state: str, frame: ArticulatedCmd) -> None:
        if state == "armed" and now - self._armed_since >= self.config.min_armed_s:
            self.state, self.exit_code = "engaged", "none"
        elif state == "off":
            self.exit_code = "sequence_error"
        if self.state == "engaged":
            self._latched = (frame.v_f, frame.omega1, frame.omega2)
            self.counts.applied += 1

    def _reject(self, exit_code: str) -> None:
        self.counts.rejected += 1
        self._fault(exit_code)

    def _fault(self, exit_code: str) -> None:
        self.counts.faults += 1
        self.state, self.exit_code = "fault", exit_code
        self._counter.resync()
        self._last_mode = None

    def _check_timeout(self, now: float) -> None:
        if self.state in ("armed", "engaged") and not self._recent(now):
            self._fault("can_timeout")

    def _recent(self, now: float) -> bool:
        return self._last_rx is not None and now - self._last_rx <= self.config.timeout_s + TIME_EPS
