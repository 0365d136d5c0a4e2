"""The receiver rules of a steering ECU for ArticulatedCmd, as a pure state machine; time injected.

States: off -> armed -> engaged, and fault. It starts off with a random session token (announced
in EcuSession; an armed or engaged frame must carry it in its CRC, so a frame of another session,
e.g. a replayed log, never engages). It engages only after a valid off -> armed -> engaged sequence
of consecutive valid frames; a 200 ms timeout, a bad CRC, a repeated or jumping alive counter, an
out-of-range value, a malformed frame or a broken bus puts it in fault. From fault only an "off"
frame leads back (to off), and the next sequence is accepted only once the operator acknowledged
the fault at the ECU (`acknowledge`; in the SIL optionally automatic after `auto_acknowledge_s`).
Leaving engaged by "armed" or "off" ends in off. While not engaged the outputs are zero rates and
v_f ramped to 0 at the deceleration limit; after a re-engage, |v_f| rises at most at `v_f_accel`.
The exit code says why it last left engaged (or could not engage); a fault's code stays until the
fault is acknowledged, others until the next engage."""

from __future__ import annotations

import math
import secrets
from dataclasses import dataclass

from gateway.e2e import CounterCheck
from gateway.frames import ArticulatedCmd, Rejected

TIME_EPS = 1e-6  # sim times k*Ts are floats: 0.6 - 0.4 must count as 0.2
TOKEN_LIMIT = 1 << 32

# Off frames carrying a gateway stop reason are reported as a remote command timeout.
_OFF_EXIT = {"none": "commanded_off", "command_timeout": "remote_command_timeout"}
_OFF_EXIT["controller_lost"] = "remote_command_timeout"
_FAULT_EXIT = {"bad_crc": "bad_crc", "out_of_range": "out_of_range", "bad_frame": "bad_frame"}


@dataclass(frozen=True)
class EcuRulesConfig:
    timeout_s: float = 0.2  # no valid ArticulatedCmd for longer than this while armed/engaged
    max_delta_counter: int = 2  # counter steps accepted (2: one lost frame tolerated)
    v_f_decel: float = 5.0  # m/s^2 when disengaged: 0.5 m/s per 0.1 s
    v_f_accel: float = 1.0  # m/s^2: the fastest |v_f| rises after a re-engage, until it caught up
    min_armed_s: float = 0.0  # dwell in armed before engaged is accepted
    # SIL only: the modelled operator acknowledges a fault this long after it (None: never by
    # itself; `EcuRules.acknowledge` is the operator's button).
    auto_acknowledge_s: float | None = None
    session_token: int | None = None  # None: random at power-up (fixed: replay of a recorded ECU)

    def __post_init__(self) -> None:
        if self.auto_acknowledge_s is not None and not self.auto_acknowledge_s >= 0:
            raise ValueError(f"auto_acknowledge_s must be >= 0, got {self.auto_acknowledge_s!r}")
        if not self.v_f_accel > 0 or not math.isfinite(self.v_f_accel):
            raise ValueError(f"v_f_accel must be a finite number > 0, got {self.v_f_accel!r}")
        token = self.session_token
        valid = isinstance(token, int) and not isinstance(token, bool) and 0 < token < TOKEN_LIMIT
        if token is not None and not valid:
            raise ValueError(f"session_token must be in 1..2^32-1, got {token!r}")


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
    engagements: int = 0
    acknowledged: int = 0


class EcuRules:
    def __init__(self, config: EcuRulesConfig | None = None) -> None:
        self.config = config or EcuRulesConfig()
        token = self.config.session_token
        self.session_token = token if token is not None else 1 + secrets.randbelow(TOKEN_LIMIT - 1)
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
        self._fault_since: float | None = None  # a fault not yet acknowledged, since when
        self._ramping = False  # re-engaged: v_f still rate-limited towards the command

    @property
    def fault_pending(self) -> bool:
        """A fault happened and the operator has not acknowledged it yet (no engage until then)."""
        return self._fault_since is not None

    # ---- inputs -----------------------------------------------------------------------------
    def on_frame(self, now: float, frame: ArticulatedCmd | Rejected) -> None:
        """One received ArticulatedCmd frame (decoded, or the codec's rejection of it)."""
        self._check_timeout(now)
        self._auto_acknowledge(now)
        if isinstance(frame, Rejected):
            if frame.kind != "foreign":
                self._reject(_FAULT_EXIT[frame.kind], now)
            return
        if frame.mode != "off" and frame.session != self.session_token:
            self._reject(
                "bad_crc", now
            )  # the codec checks this; a frame built by hand is caught here
            return
        if not self._recent(now):
            self._counter.resync()  # after a silence a restarted sender's counter is a new start
        verdict = self._counter.check(frame.counter)
        if verdict in ("repeated", "jump"):
            self._reject(f"counter_{verdict}", now)
            return
        self.counts.accepted += 1
        self._transition(now, frame)
        self._last_rx, self._last_mode = now, frame.mode

    def acknowledge(self, now: float) -> bool:
        """The operator's input at the ECU: acknowledges a pending fault once the ECU is off (the
        fault's exit code then clears and a new engage sequence is accepted). False if refused."""
        self._check_timeout(now)
        if self._fault_since is None or self.state == "fault":
            return False
        self._fault_since, self.exit_code = None, "none"
        self.counts.acknowledged += 1
        return True

    def bus_lost(self, now: float) -> None:
        """The bus itself failed (receive error): nothing can be received any more."""
        if self.state != "fault":
            self._fault("can_timeout", now)

    def update(self, now: float) -> EcuOutput:
        """The outputs at time `now` (applies the timeout, the auto-acknowledge and the ramps)."""
        self._check_timeout(now)
        self._auto_acknowledge(now)
        dt = 0.0 if self._last_update is None else max(0.0, now - self._last_update)
        self._last_update = now
        if self.state == "engaged":
            v_f, omega1, omega2 = self._latched
            v_f = self._ramp_up(v_f, dt)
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
            if not self.fault_pending and (
                state == "engaged" or (state == "armed" and frame.stop_reason != "none")
            ):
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
            # Re-arming is a disengage: engaging again needs off -> armed -> engaged.
            self.state, self.exit_code = "off", "commanded_off"
        elif state == "off" and not self.fault_pending:
            if self._last_mode == "off" and self._recent(now):
                self.state, self._armed_since = "armed", now
            else:
                self.exit_code = "sequence_error"

    def _on_engaged(self, now: float, state: str, frame: ArticulatedCmd) -> None:
        if state == "armed" and now - self._armed_since >= self.config.min_armed_s - TIME_EPS:
            self.state, self.exit_code = "engaged", "none"
            self._ramping = self.counts.engagements > 0  # a re-engage starts from the applied v_f
            self.counts.engagements += 1
        elif state == "off" and not self.fault_pending:
            self.exit_code = "sequence_error"
        if self.state == "engaged":
            self._latched = (frame.v_f, frame.omega1, frame.omega2)
            self.counts.applied += 1

    def _ramp_up(self, target: float, dt: float) -> float:
        """After a re-engage: |v_f| rises at most v_f_accel·dt per update until it reaches the
        command; falling speeds and the first engage after power-up follow the command at once."""
        if not self._ramping:
            return target
        current = self._applied_v_f
        rising = abs(target) > abs(current) or target * current < 0
        if not rising:
            self._ramping = False
            return target
        step = self.config.v_f_accel * dt
        limited = min(max(target, current - step), current + step)
        self._ramping = limited != target
        return limited

    def _reject(self, exit_code: str, now: float) -> None:
        self.counts.rejected += 1
        self._fault(exit_code, now)

    def _fault(self, exit_code: str, now: float) -> None:
        self.counts.faults += 1
        self.state, self.exit_code = "fault", exit_code
        self._fault_since = now
        self._counter.resync()
        self._last_mode = None

    def _auto_acknowledge(self, now: float) -> None:
        delay = self.config.auto_acknowledge_s
        since = self._fault_since
        due = delay is not None and since is not None and now - since >= delay - TIME_EPS
        if due and self.state == "off":
            self.acknowledge(now)

    def _check_timeout(self, now: float) -> None:
        if self.state in ("armed", "engaged") and not self._recent(now):
            self._fault("can_timeout", now)

    def _recent(self, now: float) -> bool:
        return self._last_rx is not None and now - self._last_rx <= self.config.timeout_s + TIME_EPS
