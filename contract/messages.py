"""The payload types exchanged over Zenoh, each with its strict reader.

Every payload is a JSON object {"type": <TYPE>, "version": <VERSION>, ...fields}. State and input
vectors are objects keyed by name, so a third-party tool never depends on an order.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from contract import fields as f
from contract.measurement import Measurement, StateEstimate, reference_clock

STATE_NAMES = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")
INPUT_NAMES = ("v_f", "omega1", "omega2")
COMMAND_MODES = ("track", "fallback", "stop")
ECU_STATES = ("off", "armed", "engaged", "fault")

# Sanity bounds of the contract itself; the gateway applies the physical ranges (and flags clamps).
MAX_POSITION = 1e6  # m
MAX_ANGLE = 1e4  # rad; headings are unwrapped, so they may grow
MAX_RATE = 1e3  # m/s or rad/s
MAX_TIME = 1e9  # s


def _time(obj: Mapping[str, Any]) -> float:
    return f.finite(f.require(obj, "t"), "t", low=0.0, high=MAX_TIME)


def _state(value: Any, name: str) -> tuple[float, ...]:
    x = f.named_vector(value, name, STATE_NAMES)
    if max(abs(x[0]), abs(x[1])) > MAX_POSITION or max(abs(a) for a in x[2:]) > MAX_ANGLE:
        raise f.ContractError(f"field {name!r} is out of range: {x}")
    return x


def _inputs(value: Any, name: str) -> tuple[float, ...]:
    u = f.named_vector(value, name, INPUT_NAMES)
    if max(abs(v) for v in u) > MAX_RATE:
        raise f.ContractError(f"field {name!r} is out of range: {u}")
    return u


def _named(names: tuple[str, ...], values: tuple[float, ...]) -> dict[str, float]:
    return dict(zip(names, values, strict=True))


@dataclass(frozen=True)
class PlantState:
    """Measured plant state at sim time t (published by the plant, seq k at t = k·Ts)."""

    TYPE: ClassVar[str] = "plant_state"
    FIELDS: ClassVar[frozenset[str]] = frozenset(("seq", "t", "state", "u_applied", "run", "clock"))
    seq: int
    t: float
    x: tuple[float, ...]  # STATE_NAMES order
    u_applied: tuple[float, ...] = (0.0, 0.0, 0.0)  # what the plant applied over the last step
    run: str = ""  # the plant run's id (fresh per run); "" = not given
    clock: int | None = None  # the reference step (see reference_clock); None: seq

    def to_payload(self) -> dict[str, Any]:
        payload = {
            "seq": self.seq,
            "t": self.t,
            "state": _named(STATE_NAMES, self.x),
            "u_applied": _named(INPUT_NAMES, self.u_applied),
            "run": self.run,
        }
        return payload if self.clock is None else {**payload, "clock": self.clock}

    @classmethod
    def from_payload(cls, obj: Mapping[str, Any]) -> PlantState:
        seq = f.integer(f.require(obj, "seq"), "seq")
        return cls(
            seq=seq,
            t=_time(obj),
            x=_state(f.require(obj, "state"), "state"),
            u_applied=_inputs(obj.get("u_applied", dict.fromkeys(INPUT_NAMES, 0.0)), "u_applied"),
            run=f.run_id(obj.get("run", "")),
            clock=reference_clock(obj, seq),
        )


@dataclass(frozen=True)
class Command:
    """The NMPC's command for state seq (v_f m/s, omega1 articulation rate, omega2 steering rate)."""

    TYPE: ClassVar[str] = "command"
    FIELDS: ClassVar[frozenset[str]] = frozenset(
        ("seq", "t", "u", "mode", "solver_status", "solve_ms", "failures", "run")
    )
    seq: int
    t: float
    u: tuple[float, ...]  # INPUT_NAMES order
    mode: str = "track"  # track | fallback (shifted old plan) | stop (controlled stop)
    solver_status: str = ""
    solve_ms: float = 0.0
    failures: int = 0  # consecutive failed solves so far
    run: str = ""  # the run of the state it answers

    def to_payload(self) -> dict[str, Any]:
        return {
            "seq": self.seq,
            "t": self.t,
            "u": _named(INPUT_NAMES, self.u),
            "mode": self.mode,
            "solver_status": self.solver_status,
            "solve_ms": self.solve_ms,
            "failures": self.failures,
            "run": self.run,
        }

    @classmethod
    def from_payload(cls, obj: Mapping[str, Any]) -> Command:
        return cls(
            seq=f.integer(f.require(obj, "seq"), "seq"),
            t=_time(obj),
            u=_inputs(f.require(obj, "u"), "u"),
            mode=f.text(f.require(obj, "mode"), "mode", choices=COMMAND_MODES),
            solver_status=f.text(obj.get("solver_status", ""), "solver_status"),
            solve_ms=f.finite(obj.get("solve_ms", 0.0), "solve_ms", low=0.0, high=MAX_TIME),
            failures=f.integer(obj.get("failures", 0), "failures"),
            run=f.run_id(obj.get("run", "")),
        )


@dataclass(frozen=True)
class Plan:
    """The predicted horizon of the solve for state seq: N+1 states, N inputs, step Ts."""

    TYPE: ClassVar[str] = "plan"
    FIELDS: ClassVar[frozenset[str]] = frozenset(
        ("seq", "t", "Ts", "state_names", "input_names", "states", "inputs")
    )
    seq: int
    t: float
    Ts: float
    states: tuple[tuple[float, ...], ...]
    inputs: tuple[tuple[float, ...], ...]

    def to_payload(self) -> dict[str, Any]:
        return {
            "seq": self.seq,
            "t": self.t,
            "Ts": self.Ts,
            "state_names": list(STATE_NAMES),
            "input_names": list(INPUT_NAMES),
            "states": [list(r) for r in self.states],
            "inputs": [list(r) for r in self.inputs],
        }

    @classmethod
    def from_payload(cls, obj: Mapping[str, Any]) -> Plan:
        states = f.matrix(f.require(obj, "states"), "states", len(STATE_NAMES))
        inputs = f.matrix(f.require(obj, "inputs"), "inputs", len(INPUT_NAMES))
        if len(states) != len(inputs) + 1:
            raise f.ContractError(
                "a plan needs exactly one more state row than input rows, got "
                f"{len(states)} 'states' and {len(inputs)} 'inputs'"
            )
        return cls(
            seq=f.integer(f.require(obj, "seq"), "seq"),
            t=_time(obj),
            Ts=f.finite(f.require(obj, "Ts"), "Ts", low=1e-6, high=60.0),
            states=states,
            inputs=inputs,
        )


@dataclass(frozen=True)
class EcuStatus:
    """What the tractor ECU reports back over CAN (ArticulatedState), republished by the gateway."""

    TYPE: ClassVar[str] = "ecu_status"
    FIELDS: ClassVar[frozenset[str]] = frozenset(
        ("seq", "t", "state", "exit_code", "gamma", "phi", "v_f", "frames_ok", "frames_rejected")
    )
    seq: int  # alive counter of the frame, or a running count
    t: float
    state: str  # off | armed | engaged | fault
    exit_code: str  # e.g. "none", "remote_command_timeout", "bad_crc"
    gamma: float
    phi: float
    v_f: float
    frames_ok: int = 0
    frames_rejected: int = 0

    def to_payload(self) -> dict[str, Any]:
        return {
            "seq": self.seq,
            "t": self.t,
            "state": self.state,
            "exit_code": self.exit_code,
            "gamma": self.gamma,
            "phi": self.phi,
            "v_f": self.v_f,
            "frames_ok": self.frames_ok,
            "frames_rejected": self.frames_rejected,
        }

    @classmethod
    def from_payload(cls, obj: Mapping[str, Any]) -> EcuStatus:
        return cls(
            seq=f.integer(f.require(obj, "seq"), "seq"),
            t=_time(obj),
            state=f.text(f.require(obj, "state"), "state", choices=ECU_STATES),
            exit_code=f.text(f.require(obj, "exit_code"), "exit_code", max_len=64),
            gamma=f.finite(f.require(obj, "gamma"), "gamma", low=-math.pi, high=math.pi),
            phi=f.finite(f.require(obj, "phi"), "phi", low=-math.pi, high=math.pi),
            v_f=f.finite(f.require(obj, "v_f"), "v_f", low=-MAX_RATE, high=MAX_RATE),
            frames_ok=f.integer(obj.get("frames_ok", 0), "frames_ok"),
            frames_rejected=f.integer(obj.get("frames_rejected", 0), "frames_rejected"),
        )


@dataclass(frozen=True)
class SolveRequest:
    """One-shot solve: a state, optionally the last applied input and a reference window.

    Without a reference the service uses its configured path at step index `step` (default: the
    nearest sample in time `t`)."""

    TYPE: ClassVar[str] = "solve_request"
    FIELDS: ClassVar[frozenset[str]] = frozenset(("state", "u_prev", "step", "reference"))
    x: tuple[float, ...]
    u_prev: tuple[float, ...] = (0.0, 0.0, 0.0)
    step: int | None = None
    reference: tuple[tuple[float, ...], ...] | None = None  # (N+1) rows in STATE_NAMES order

    def to_payload(self) -> dict[str, Any]:
        payload: dict[str, Any] = {
            "state": _named(STATE_NAMES, self.x),
            "u_prev": _named(INPUT_NAMES, self.u_prev),
        }
        if self.step is not None:
            payload["step"] = self.step
        if self.reference is not None:
            payload["reference"] = [list(r) for r in self.reference]
        return payload

    @classmethod
    def from_payload(cls, obj: Mapping[str, Any]) -> SolveRequest:
        reference = obj.get("reference")
        step = obj.get("step")
        return cls(
            x=_state(f.require(obj, "state"), "state"),
            u_prev=_inputs(obj.get("u_prev", dict.fromkeys(INPUT_NAMES, 0.0)), "u_prev"),
            step=None if step is None else f.integer(step, "step"),
            reference=None
            if reference is None
            else f.matrix(reference, "reference", len(STATE_NAMES)),
        )


@dataclass(frozen=True)
class SolveReply:
    TYPE: ClassVar[str] = "solve_reply"
    FIELDS: ClassVar[frozenset[str]] = frozenset(("ok", "command", "plan", "error"))
    ok: bool
    command: Command | None = None
    plan: Plan | None = None
    error: str = ""

    def to_payload(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "command": None if self.command is None else self.command.to_payload(),
            "plan": None if self.plan is None else self.plan.to_payload(),
            "error": self.error,
        }

    @classmethod
    def from_payload(cls, obj: Mapping[str, Any]) -> SolveReply:
        command, plan = obj.get("command"), obj.get("plan")
        return cls(
            ok=f.flag(f.require(obj, "ok"), "ok"),
            command=None if command is None else Command.from_payload(_object(command, "command")),
            plan=None if plan is None else Plan.from_payload(_object(plan, "plan")),
            error=f.text(obj.get("error", ""), "error", max_len=2000),
        )


@dataclass(frozen=True)
class ConfigMessage:
    """Read (no `changes`) or update the controller's options; the reply carries the result."""

    TYPE: ClassVar[str] = "config"
    FIELDS: ClassVar[frozenset[str]] = frozenset(("changes", "config", "ok", "error", "status"))
    changes: Mapping[str, Any] = field(default_factory=dict)
    config: Mapping[str, Any] = field(default_factory=dict)
    ok: bool = True
    error: str = ""
    status: Mapping[str, int] = field(default_factory=dict)  # the service's counters (replies)

    def to_payload(self) -> dict[str, Any]:
        return {
            "changes": dict(self.changes),
            "config": dict(self.config),
            "ok": self.ok,
            "error": self.error,
            "status": dict(self.status),
        }

    @classmethod
    def from_payload(cls, obj: Mapping[str, Any]) -> ConfigMessage:
        return cls(
            changes=f.plain_json(_object(obj.get("changes", {}), "changes"), "changes"),
            config=f.plain_json(_object(obj.get("config", {}), "config"), "config"),
            ok=f.flag(obj.get("ok", True), "ok"),
            error=f.text(obj.get("error", ""), "error", max_len=2000),
            status={
                str(k): f.integer(v, f"status.{k}")
                for k, v in _object(obj.get("status", {}), "status").items()
            },
        )


def _object(value: Any, name: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise f.ContractError(f"field {name!r} must be an object")
    return value


# The gateway's word that the frames of a command are on the bus (lockstep synchronisation):
# published right after the bus accepted the ArticulatedCmd carrying command `seq`; the plant then
# reads the bus until the ArticulatedCmd with alive counter `counter` arrived.
@dataclass(frozen=True)
class GatewayAck:
    TYPE: ClassVar[str] = "gateway_ack"
    FIELDS: ClassVar[frozenset[str]] = frozenset(
        ("seq", "t", "counter", "clamped", "counts", "run")
    )
    seq: int  # the command's seq (= the plant state it answers)
    t: float  # the command's sim time
    counter: int  # alive counter of the last ArticulatedCmd sent for it
    clamped: tuple[str, ...] = ()  # signals limited to their physical range
    counts: Mapping[str, int] = field(default_factory=dict)  # the gateway's LinkCounts so far
    run: str = ""  # the command's run

    def to_payload(self) -> dict[str, Any]:
        return {
            "seq": self.seq,
            "t": self.t,
            "counter": self.counter,
            "clamped": list(self.clamped),
            "counts": dict(self.counts),
            "run": self.run,
        }

    @classmethod
    def from_payload(cls, obj: Mapping[str, Any]) -> GatewayAck:
        clamped = f.require(obj, "clamped")
        counts = f.require(obj, "counts")
        if not isinstance(clamped, list) or not isinstance(counts, dict):
            raise f.ContractError("gateway_ack: clamped must be a list, counts an object")
        return cls(
            seq=f.integer(f.require(obj, "seq"), "seq"),
            t=f.finite(f.require(obj, "t"), "t", low=0.0),
            counter=f.integer(f.require(obj, "counter"), "counter", high=15),
            clamped=tuple(f.text(c, "clamped", max_len=64) for c in clamped),
            counts={str(k): f.integer(v, f"counts.{k}") for k, v in counts.items()},
            run=f.run_id(obj.get("run", "")),
        )


MESSAGE_TYPES: tuple[type, ...] = (
    PlantState,
    Command,
    Plan,
    EcuStatus,
    SolveRequest,
    SolveReply,
    ConfigMessage,
    GatewayAck,
    Measurement,
    StateEstimate,
)
