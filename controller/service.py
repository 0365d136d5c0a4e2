"""The NMPC as a Zenoh service.

- subscribes `plant/state`, answers each state with `nmpc/cmd` (same seq) and `nmpc/plan`;
- queryables `nmpc/solve` (one-shot: state + optional reference in, command out) and
  `nmpc/config` (read or update options and the reference path);
- holds the liveliness token `alive/controller` while healthy (not in a latched controlled stop).

Zenoh callbacks never run controller code: each subscriber and queryable callback only drops the
sample into a Mailbox, drained by a worker thread (see contract.mailbox for why not zenoh's channels).
"""

from __future__ import annotations

import dataclasses
import logging
import threading
from collections.abc import Mapping
from typing import Any

import numpy as np
import zenoh

from contract import (
    Command,
    ConfigMessage,
    ContractError,
    KeySpace,
    Measurement,
    Plan,
    PlantState,
    SolveReply,
    SolveRequest,
    StateEstimate,
    decode,
    encode,
    encoding,
)
from contract.mailbox import Mailbox
from controller.config import NmpcConfig
from controller.guidance import Command as GuidanceCommand
from controller.guidance import Guidance
from controller.model import VehicleParams
from controller.reference import scenario_reference
from controller.sensed import SensedGuidance, SensingConfig

log = logging.getLogger("tractor_sil.controller")

MODES = {"nmpc": "track", "fallback": "fallback", "stop": "stop"}
POLL_S = 0.05  # worker wake-up to notice a stop request


@dataclasses.dataclass
class ServiceStats:
    states: int = 0
    commands: int = 0
    rejected: int = 0  # payloads that failed decoding or validation
    skipped: int = 0  # stale states dropped because a newer one was already waiting
    queries: int = 0


class NmpcService:
    """Owns one Zenoh session's entities; `start()` runs workers, `close()` stops them."""

    def __init__(
        self,
        session: zenoh.Session,
        config: NmpcConfig,
        *,
        keys: KeySpace | None = None,
        scenario: str = "paper-field",
        reference: np.ndarray | None = None,
        sensing: SensingConfig | None = None,
    ) -> None:
        self.session = session
        self.sensing = sensing  # None: steer by plant/state; else by plant/measurement via an EKF
        self.keys = keys or KeySpace()
        self.stats = ServiceStats()
        self._lock = threading.Lock()  # guards the guidance objects against a config swap
        self._stop = threading.Event()
        self._scenario = scenario
        self._reference = reference
        self.guidance, self._oneshot = self._build(config)
        self.sensed = SensedGuidance(self.guidance, sensing) if sensing is not None else None
        self._token: zenoh.LivelinessToken | None = None
        self._threads: list[threading.Thread] = []
        self._declare()

    # -- set-up ---------------------------------------------------------------------------
    def _build(self, config: NmpcConfig) -> tuple[Guidance, Guidance]:
        reference = self._reference
        if reference is None:
            reference = scenario_reference(self._scenario, config.Ts).states()
        return Guidance(config, reference), Guidance(config, reference)

    def _declare(self) -> None:
        s, k = self.session, self.keys
        cyclic = {
            "congestion_control": zenoh.CongestionControl.DROP,
            "priority": zenoh.Priority.REAL_TIME,
            "express": True,
        }
        self._cmd_pub = s.declare_publisher(k.nmpc_cmd, encoding=encoding(Command), **cyclic)
        self._plan_pub = s.declare_publisher(k.nmpc_plan, encoding=encoding(Plan), **cyclic)
        self._estimate_pub = s.declare_publisher(
            k.nmpc_estimate, encoding=encoding(StateEstimate), **cyclic
        )
        self._states: Mailbox[bytes] = Mailbox(256)
        self._queries: Mailbox[tuple[str, zenoh.Query]] = Mailbox(32)
        self._state_sub = s.declare_subscriber(
            k.plant_state if self.sensing is None else k.plant_measurement,
            lambda sample: self._states.put(sample.payload.to_bytes()),
        )
        self._solve_q = s.declare_queryable(
            k.nmpc_solve, lambda query: self._queries.put(("solve", query))
        )
        self._config_q = s.declare_queryable(
            k.nmpc_config, lambda query: self._queries.put(("config", query))
        )
        self._set_healthy(True)

    def _set_healthy(self, healthy: bool) -> None:
        if healthy and self._token is None:
            self._token = self.session.liveliness().declare_token(self.keys.alive("controller"))
        elif not healthy and self._token is not None:
            self._token.undeclare()
            self._token = None

    def start(self) -> NmpcService:
        for target, name in ((self._state_loop, "nmpc-state"), (self._query_loop, "nmpc-query")):
            thread = threading.Thread(target=target, name=name, daemon=True)
            thread.start()
            self._threads.append(thread)
        return self

    def close(self) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=5.0)
        self._set_healthy(False)
        for entity in (
            self._state_sub,
            self._solve_q,
            self._config_q,
            self._cmd_pub,
            self._plan_pub,
            self._estimate_pub,
        ):
            entity.undeclare()

    def __enter__(self) -> NmpcService:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- cyclic path: plant state -> command -------------------------------------------------
    def _state_loop(self) -> None:
        if self.sensed is not None:
            self._measurement_loop()
            return
        while not self._stop.is_set():
            states = [s for s in map(self._decode_state, self._states.get_all(POLL_S)) if s]
            if states:
                # Answer only the newest state: in real-time mode a stale command is worse than none.
                self.stats.skipped += len(states) - 1
                self._on_state(states[-1])

    def _decode_state(self, payload: bytes) -> PlantState | None:
        try:
            return decode(payload, PlantState)
        except ContractError as exc:
            self.stats.rejected += 1
            log.error("rejected plant state: %s", exc)
            return None

    def _on_state(self, state: PlantState) -> None:
        try:
            with self._lock:
                cmd = self.guidance.step(
                    np.array(state.x), state.seq, u_applied=np.array(state.u_applied)
                )
                stopping = self.guidance.stopping
                config = self.guidance.config
        except ValueError as exc:
            self.stats.rejected += 1
            log.error("rejected plant state seq %d: %s", state.seq, exc)
            return
        self.stats.states += 1
        self.stats.commands += 1  # counted first: a subscriber may look as soon as it is out
        self._cmd_pub.put(encode(to_command(cmd, state.seq, state.t)))
        plan = to_plan(cmd, state.seq, state.t, config.Ts, config.vehicle, config.model)
        if plan is not None:
            self._plan_pub.put(encode(plan))
        self._set_healthy(not stopping)

    # -- cyclic path with sensing: plant measurement -> estimate -> command -----------------
    def _measurement_loop(self) -> None:
        """Every measurement is fused (readings must not be lost), only the newest is answered."""
        while not self._stop.is_set():
            messages = [m for m in map(self._decode_measurement, self._states.get_all(POLL_S)) if m]
            for i, m in enumerate(messages):
                self._on_measurement(m, answer=i == len(messages) - 1)
            self.stats.skipped += max(0, len(messages) - 1)

    def _decode_measurement(self, payload: bytes) -> Measurement | None:
        try:
            return decode(payload, Measurement)
        except ContractError as exc:
            self.stats.rejected += 1
            log.error("rejected plant measurement: %s", exc)
            return None

    def _on_measurement(self, m: Measurement, answer: bool) -> None:
        assert self.sensed is not None
        if not answer:  # fused, not answered: no command was sent for it
            with self._lock:
                self.sensed.ekf.receive(m.readings, m.t)
            self.stats.states += 1
            return
        try:
            with self._lock:
                cmd = self.sensed.step(m.readings, m.seq, m.t)
                stopping = self.guidance.stopping
                config = self.guidance.config
                estimate = self.sensed.last_estimate
                ekf = self.sensed.ekf
                counts = (ekf.accepted, dict(ekf.rejected))
        except ValueError as exc:
            self.stats.rejected += 1
            log.error("no command for measurement seq %d: %s", m.seq, exc)
            return
        self.stats.states += 1
        self.stats.commands += 1
        self._cmd_pub.put(encode(to_command(cmd, m.seq, m.t)))
        plan = to_plan(cmd, m.seq, m.t, config.Ts, config.vehicle, config.model)
        if plan is not None:
            self._plan_pub.put(encode(plan))
        if estimate is not None:
            message = StateEstimate(
                m.seq,
                m.t,
                estimate.t_est,
                estimate.t_state,
                tuple(map(float, estimate.x)),
                tuple(map(float, estimate.std)),
                counts[0],
                counts[1],
            )
            self._estimate_pub.put(encode(message))
        self._set_healthy(not stopping)

    # -- queries --------------------------------------------------------------------------
    def _query_loop(self) -> None:
        handlers = {"solve": self._on_solve, "config": self._on_config}
        while not self._stop.is_set():
            item = self._queries.get(POLL_S)
            if item is None:
                continue
            kind, query = item
            self.stats.queries += 1
            with query:  # the reply is sent when the query is finalised
                handlers[kind](query)

    def _on_solve(self, query: zenoh.Query) -> None:
        try:
            request = decode(_query_payload(query), SolveRequest)
            reply = self._solve_once(request)
        except (ContractError, ValueError) as exc:
            self.stats.rejected += 1
            reply = SolveReply(ok=False, error=str(exc))
        query.reply(self.keys.nmpc_solve, encode(reply), encoding=encoding(SolveReply))

    def _solve_once(self, request: SolveRequest) -> SolveReply:
        with self._lock:
            config = self._oneshot.config
            if request.reference is not None:
                if len(request.reference) != config.N + 1:
                    raise ValueError(f"reference needs N+1 = {config.N + 1} rows")
                guidance = Guidance(config, np.array(request.reference), self._oneshot.solver)
                step = 0
            else:
                guidance, step = self._oneshot, request.step or 0
            guidance.reset()
            cmd = guidance.step(np.array(request.x), step, u_applied=np.array(request.u_prev))
        command = to_command(cmd, step, step * config.Ts)
        plan = to_plan(cmd, step, step * config.Ts, config.Ts, config.vehicle, config.model)
        return SolveReply(
            ok=cmd.solve_ok, command=command, plan=plan, error="" if cmd.solve_ok else cmd.status
        )

    def _on_config(self, query: zenoh.Query) -> None:
        try:
            payload = _query_payload(query)
            changes = decode(payload, ConfigMessage).changes if payload else {}
            if changes:
                self._apply(changes)
            reply = ConfigMessage(config=config_to_dict(self.guidance.config, self._scenario))
        except (ContractError, ValueError, TypeError) as exc:
            self.stats.rejected += 1
            log.error("rejected config change: %s", exc)
            reply = ConfigMessage(
                ok=False,
                error=str(exc),
                config=config_to_dict(self.guidance.config, self._scenario),
            )
        query.reply(self.keys.nmpc_config, encode(reply), encoding=encoding(ConfigMessage))

    def _apply(self, changes: Mapping[str, Any]) -> None:
        """Validate everything, build the new solvers, then swap: a bad change changes nothing."""
        changes = dict(changes)
        scenario = changes.pop("scenario", self._scenario)
        reference = changes.pop("reference", None)
        config = config_from_dict(self.guidance.config, changes)
        old = (self._scenario, self._reference)
        self._scenario = scenario
        if reference is not None:
            self._reference = _reference_rows(reference)
        elif "scenario" in changes or scenario != old[0]:
            self._reference = None
        try:
            guidance, oneshot = self._build(config)
        except ValueError:
            self._scenario, self._reference = old
            raise
        with self._lock:
            self.guidance, self._oneshot = guidance, oneshot
            if self.sensed is not None:
                self.sensed.guidance = guidance
        log.info("controller config updated: %s", sorted(changes))


def to_command(cmd: GuidanceCommand, seq: int, t: float) -> Command:
    return Command(
        seq=seq,
        t=t,
        u=tuple(float(v) for v in cmd.u),
        mode=MODES[cmd.mode],
        solver_status=cmd.status[:200],
        solve_ms=float(cmd.solve_ms),
        failures=int(cmd.consecutive_failures),
    )


def to_plan(
    cmd: GuidanceCommand, seq: int, t: float, Ts: float, vehicle: VehicleParams, model: str
) -> Plan | None:
    """The plan in the plant's state order (trailer axle), or None when there is none."""
    x_plan, u_plan = np.asarray(cmd.x_plan, dtype=float), np.asarray(cmd.u_plan, dtype=float)
    if x_plan.size == 0 or not (np.all(np.isfinite(x_plan)) and np.all(np.isfinite(u_plan))):
        return None
    states = plant_states(vehicle, model, x_plan)
    return Plan(
        seq=seq,
        t=t,
        Ts=Ts,
        states=tuple(map(tuple, states.tolist())),
        inputs=tuple(map(tuple, u_plan.tolist())),
    )


def plant_states(vehicle: VehicleParams, model: str, z: np.ndarray) -> np.ndarray:
    """Controller-model states (rows) to plant states: vectorised controller_to_plant, since a
    plan is converted every sample."""
    if model == "trailer":
        return z
    x = z.copy()
    theta_r, gamma, beta = z[:, 2], z[:, 3], z[:, 4]
    for length, angle in (
        (vehicle.L_f, theta_r + gamma),
        (vehicle.L_r + vehicle.d1, theta_r),
        (vehicle.d2, theta_r - beta),
    ):
        x[:, 0] -= length * np.cos(angle)
        x[:, 1] -= length * np.sin(angle)
    return x


def config_to_dict(config: NmpcConfig, scenario: str) -> dict[str, Any]:
    out = dataclasses.asdict(config)
    out["scenario"] = scenario
    return out


def config_from_dict(base: NmpcConfig, changes: Mapping[str, Any]) -> NmpcConfig:
    """A validated NmpcConfig from JSON-shaped changes (lists for weights, an object for vehicle)."""
    converted: dict[str, Any] = {}
    for name, value in changes.items():
        if name == "vehicle":
            if not isinstance(value, Mapping):
                raise ValueError("config 'vehicle' must be an object of lengths")
            converted[name] = dataclasses.replace(base.vehicle, **value)
        elif name in ("Q", "P", "R"):
            if not isinstance(value, list | tuple):
                raise ValueError(f"config {name!r} must be a list of weights")
            converted[name] = tuple(value)
        else:
            converted[name] = value
    return base.updated(**converted)


def _reference_rows(value: Any) -> np.ndarray:
    rows = np.asarray(value, dtype=float)
    if rows.ndim != 2 or rows.shape[1] != 6 or len(rows) < 2 or not np.all(np.isfinite(rows)):
        raise ValueError("config 'reference' must be a list of at least 2 rows of 6 finite numbers")
    return rows


def _query_payload(query: zenoh.Query) -> bytes:
    return b"" if query.payload is None else bytes(query.payload.to_bytes())
