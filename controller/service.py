"""The NMPC as a Zenoh service.

- subscribes `plant/state`, answers each state with `nmpc/cmd` (same seq) and `nmpc/plan`;
- queryables `nmpc/solve` (one-shot: state + optional reference in, command out) and
  `nmpc/config` (read or update options and the reference path);
- holds the liveliness token `alive/controller` while healthy (not in a latched controlled stop).

Zenoh callbacks never run controller code: each subscriber and queryable callback only drops the
sample into a Mailbox, drained by a worker thread (see contract.mailbox for why not zenoh's channels).

No payload can stop a worker: a bug in a handler is logged with its traceback, counted in
`stats.errors` and the worker goes on; a worker that ends anyway withdraws the token and sets
`failed`, so the process exits non-zero instead of living on as a zombie. Queries beyond the
inbox capacity get an explicit "busy" reply; the cyclic path (plant state -> command) has its own
worker and lock, so a flood of one-shot solves never holds it up.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
from collections.abc import Callable, Mapping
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
    fields,
)
from contract.mailbox import Mailbox
from contract.runs import RunTracker
from controller.config import NmpcConfig
from controller.guidance import Command as GuidanceCommand
from controller.guidance import Guidance
from controller.model import VehicleParams
from controller.obstacles import Ellipse
from controller.reference import scenario_reference
from controller.sensed import SensedGuidance, SensingConfig

log = logging.getLogger("tractor_sil.controller")

MODES = {"nmpc": "track", "fallback": "fallback", "stop": "stop"}
POLL_S = 0.05  # worker wake-up to notice a stop request
SOLVE_INBOX = 16  # one-shot solves waiting; more get "busy" (a solve takes ~2-50 ms)
CONFIG_INBOX = 4  # config queries have their own inbox, so a solve flood cannot starve them
RUNNING_S = 2.0  # a plant state this recent means a run is in progress

# What one config change may cost (issue 13: Ts = 1e-5 took 2.6 GB, N = 500 blocked 7 s).
TS_RANGE = (0.01, 1.0)  # s; the reference is resampled at Ts, so memory grows with 1/Ts
MAX_N = 200  # horizon steps
MAX_HORIZON_S = 30.0  # N * Ts
MAX_REFERENCE_ROWS = 200_000
MAX_OBSTACLES = 100  # each adds a constraint per horizon node (and a rebuild of the solver)
# Changes that rebuild or re-time the loop: refused while a plant is running.
UNSAFE_WHILE_RUNNING = frozenset(
    (
        *("Ts", "N", "model", "solver", "vehicle", "scenario", "reference", "max_iter"),
        *("obstacles", "formulation"),
    )
)


@dataclasses.dataclass
class ServiceStats:
    states: int = 0
    commands: int = 0
    rejected: int = 0  # payloads that failed decoding or validation
    skipped: int = 0  # stale states dropped because a newer one was already waiting
    queries: int = 0
    busy: int = 0  # queries answered "busy" because their inbox was full
    dropped_states: int = 0  # states pushed out of a full inbox before the worker saw them
    errors: int = 0  # handler bugs caught (logged with traceback); the worker went on
    new_runs: int = 0  # new plant runs (a new run id, or seq going back): guidance reset
    old_run_samples: int = 0  # late states/measurements of a replaced run, ignored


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
        self._lock = threading.Lock()  # guards the cyclic guidance against a config swap
        self._oneshot_lock = threading.Lock()  # the one-shot solver, apart from the cyclic path
        self._stop = threading.Event()
        self.failed = threading.Event()  # a worker ended on its own: the process must exit
        self._last_seq = -1
        self._runs = RunTracker()
        self._last_state_at = -math.inf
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
        self._inboxes: dict[str, Mailbox[zenoh.Query]] = {
            "config": Mailbox(CONFIG_INBOX),
            "solve": Mailbox(SOLVE_INBOX),
        }
        self._state_sub = s.declare_subscriber(
            k.plant_state if self.sensing is None else k.plant_measurement,
            lambda sample: self._states.put(sample.payload.to_bytes()),
        )
        self._solve_q = s.declare_queryable(k.nmpc_solve, lambda q: self._admit("solve", q))
        self._config_q = s.declare_queryable(k.nmpc_config, lambda q: self._admit("config", q))
        self._set_healthy(True)

    def _set_healthy(self, healthy: bool) -> None:
        if healthy and self._token is None:
            self._token = self.session.liveliness().declare_token(self.keys.alive("controller"))
        elif not healthy and self._token is not None:
            self._token.undeclare()
            self._token = None

    def start(self) -> NmpcService:
        for body, name in ((self._state_once, "nmpc-state"), (self._query_once, "nmpc-query")):
            thread = threading.Thread(target=self._worker, args=(body,), name=name, daemon=True)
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

    def status(self) -> dict[str, int]:
        """The service's counters (also in every config reply), drops included."""
        self.stats.dropped_states = self._states.dropped
        return dataclasses.asdict(self.stats)

    # -- workers --------------------------------------------------------------------------
    def _worker(self, body: Callable[[], None]) -> None:
        """Run body until stopped; a bug in it is logged and counted, never the end of the loop."""
        try:
            while not self._stop.is_set():
                try:
                    body()
                except Exception:
                    self.stats.errors += 1
                    log.exception("controller worker: handler failed; going on")
        finally:
            if not self._stop.is_set():  # ended on its own (BaseException): no zombie
                log.critical("controller worker %s ended; withdrawing", threading.current_thread())
                self.failed.set()
                self._set_healthy(False)

    # -- cyclic path: plant state -> command -------------------------------------------------
    def _state_once(self) -> None:
        if self.sensed is not None:
            self._measurement_once()
            return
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
        if not self._same_run(state.run, state.seq):
            return
        self._last_state_at = time.monotonic()
        try:
            with self._lock:
                step = state.seq if state.clock is None else state.clock  # the reference's
                cmd = self.guidance.step(
                    np.array(state.x), step, u_applied=np.array(state.u_applied)
                )
                stopping = self.guidance.stopping
                config = self.guidance.config
        except ValueError as exc:
            self.stats.rejected += 1
            log.error("rejected plant state seq %d: %s", state.seq, exc)
            return
        self.stats.states += 1
        self.stats.commands += 1  # counted first: a subscriber may look as soon as it is out
        self._cmd_pub.put(encode(to_command(cmd, state.seq, state.t, state.run)))
        plan = to_plan(cmd, state.seq, state.t, config.Ts, config.vehicle, config.model)
        if plan is not None:
            self._plan_pub.put(encode(plan))
        self._set_healthy(not stopping)

    # -- cyclic path with sensing: plant measurement -> estimate -> command -----------------
    def _measurement_once(self) -> None:
        """Every measurement is fused (readings must not be lost), only the newest is answered."""
        decoded = [m for m in map(self._decode_measurement, self._states.get_all(POLL_S)) if m]
        messages = [m for m in decoded if self._same_run(m.run, m.seq)]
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
                self.sensed.history.correct(m.t - self.guidance.config.Ts, np.array(m.u_applied))
                self.sensed.ekf.receive(m.readings, m.t)
            self.stats.states += 1
            return
        try:
            with self._lock:
                u = np.array(m.u_applied)
                cmd = self.sensed.step(m.readings, m.seq, m.t, u, reference_step=m.clock)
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
        self._cmd_pub.put(encode(to_command(cmd, m.seq, m.t, m.run)))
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

    def _same_run(self, run: str, seq: int) -> bool:
        """False for a late sample of a replaced run (ignored); a new run id, or without ids a
        seq going back, resets the guidance first."""
        verdict = self._runs.classify(run)
        if verdict == "old":
            self.stats.old_run_samples += 1
            return False
        if verdict == "new" or (run == "" and seq < self._last_seq):
            self._new_run(seq)
        self._last_seq = seq
        return True

    def _new_run(self, seq: int) -> None:
        """seq went back: a new plant run. Only then is a latched stop cleared (the rule for
        far-off states: five of them latch a stop that lasts until the plant starts over; with
        per-run credentials only the run's own plant can publish states)."""
        self.stats.new_runs += 1
        log.info("plant state seq %d (last %d): a new run, guidance reset", seq, self._last_seq)
        with self._lock:
            self.guidance.reset()
            if self.sensed is not None and self.sensing is not None:  # a fresh estimator too
                self.sensed = SensedGuidance(self.guidance, self.sensing)

    # -- queries --------------------------------------------------------------------------
    def _admit(self, kind: str, query: zenoh.Query) -> None:
        """Zenoh callback: queue the query, or answer "busy" at once when its inbox is full."""
        if self._inboxes[kind].offer(query):
            return
        self.stats.busy += 1
        with query:
            self._reply_error(kind, query, "busy: too many queries in flight, retry later")

    def _query_once(self) -> None:
        # Config first: a read or change is never queued behind a flood of solves.
        query = self._inboxes["config"].get(0.0) if len(self._inboxes["config"]) else None
        kind = "config"
        if query is None:
            kind = "solve"
            query = self._inboxes["solve"].get(POLL_S)
        if query is None:
            return
        self.stats.queries += 1
        with query:  # the reply is sent when the query is finalised
            try:
                (self._on_solve if kind == "solve" else self._on_config)(query)
            except Exception as exc:
                self._reply_error(kind, query, f"internal error: {type(exc).__name__}: {exc}")
                raise

    def _reply_error(self, kind: str, query: zenoh.Query, error: str) -> None:
        if kind == "solve":
            key, data, enc = self.keys.nmpc_solve, SolveReply(ok=False, error=error), SolveReply
        else:
            key, enc = self.keys.nmpc_config, ConfigMessage
            data = ConfigMessage(ok=False, error=error, status=self.status())
        query.reply(key, encode(data), encoding=encoding(enc))

    def _on_solve(self, query: zenoh.Query) -> None:
        try:
            request = decode(_query_payload(query), SolveRequest)
            reply = self._solve_once(request)
        except (ContractError, ValueError) as exc:
            self.stats.rejected += 1
            reply = SolveReply(ok=False, error=str(exc))
        query.reply(self.keys.nmpc_solve, encode(reply), encoding=encoding(SolveReply))

    def _solve_once(self, request: SolveRequest) -> SolveReply:
        with self._oneshot_lock:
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
            reply = ConfigMessage(
                config=config_to_dict(self.guidance.config, self._scenario), status=self.status()
            )
        except (ContractError, ValueError, TypeError) as exc:
            self.stats.rejected += 1
            log.error("rejected config change: %s", exc)
            reply = ConfigMessage(
                ok=False,
                error=str(exc),
                config=config_to_dict(self.guidance.config, self._scenario),
                status=self.status(),
            )
        query.reply(self.keys.nmpc_config, encode(reply), encoding=encoding(ConfigMessage))

    def _apply(self, changes: Mapping[str, Any]) -> None:
        """Validate everything, build the new solvers, then swap: a bad change changes nothing."""
        changes = dict(changes)
        running = time.monotonic() - self._last_state_at < RUNNING_S
        unsafe = sorted(UNSAFE_WHILE_RUNNING & set(changes))
        if running and unsafe:
            raise ValueError(f"cannot change {unsafe} while a plant is running; stop it first")
        names = sorted(changes)
        scenario = changes.pop("scenario", self._scenario)
        reference = changes.pop("reference", None)
        config = config_from_dict(self.guidance.config, changes)
        check_cost(config)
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
        with self._lock, self._oneshot_lock:
            self.guidance, self._oneshot = guidance, oneshot
            if self.sensed is not None:
                self.sensed.guidance = guidance
        log.info("controller config updated: %s", describe_change(names, self._reference))


def to_command(cmd: GuidanceCommand, seq: int, t: float, run: str = "") -> Command:
    return Command(
        run=run,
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


def check_cost(config: NmpcConfig) -> None:
    """Refuse a configuration whose solver or reference would cost unbounded memory or time."""
    low, high = TS_RANGE
    if not low <= config.Ts <= high:
        raise ValueError(f"config 'Ts' must be in [{low}, {high}] s, got {config.Ts}")
    if config.N > MAX_N:
        raise ValueError(f"config 'N' must be at most {MAX_N}, got {config.N}")
    if config.N * config.Ts > MAX_HORIZON_S:
        raise ValueError(
            f"config horizon N*Ts = {config.N * config.Ts:g} s exceeds {MAX_HORIZON_S:g} s"
        )


def describe_change(names: list[str], reference: np.ndarray | None) -> str:
    """The log line's list of changed options; a new reference also says its size."""
    shown = [n for n in names if n != "reference"]
    if "reference" in names and reference is not None:
        shown.append(f"reference ({len(reference)} rows)")
    return ", ".join(shown) if shown else "nothing"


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
            try:
                converted[name] = dataclasses.replace(base.vehicle, **value)
            except TypeError as exc:  # an unknown length name
                raise ValueError(f"config 'vehicle': {exc}") from None
        elif name in ("Q", "P", "R"):
            if not isinstance(value, list | tuple):
                raise ValueError(f"config {name!r} must be a list of weights")
            converted[name] = tuple(value)
        elif name == "obstacles":
            converted[name] = _obstacles(value)
        elif name == "formulation":  # NmpcConfig.reference; `reference` carries the rows
            converted["reference"] = value
        else:
            converted[name] = value
    return base.updated(**converted)


def _obstacles(value: Any) -> tuple[Ellipse, ...]:
    """Keep-out ellipses from objects {cx, cy, a, b[, angle][, bodies]} (config_to_dict's form)."""
    if not isinstance(value, list | tuple) or len(value) > MAX_OBSTACLES:
        raise ValueError(f"config 'obstacles' must be a list of at most {MAX_OBSTACLES} objects")
    out = []
    for i, item in enumerate(value):
        if not isinstance(item, Mapping):
            raise ValueError(f"config 'obstacles[{i}]' must be an object {{cx, cy, a, b}}")
        item = dict(item)
        if isinstance(item.get("bodies"), list):
            item["bodies"] = tuple(item["bodies"])
        try:
            out.append(Ellipse(**item))
        except TypeError as exc:  # a missing or unknown key
            raise ValueError(f"config 'obstacles[{i}]': {exc}") from None
        except ValueError as exc:
            raise ValueError(f"config 'obstacles[{i}]': {exc}") from None
    return tuple(out)


def _reference_rows(value: Any) -> np.ndarray:
    # The contract's reader: numbers only ("1.5" and true are no coordinates), rows of 6.
    rows = np.array(fields.matrix(value, "reference", 6, max_rows=MAX_REFERENCE_ROWS), dtype=float)
    if rows.ndim != 2 or rows.shape[1] != 6 or len(rows) < 2 or not np.all(np.isfinite(rows)):
        raise ValueError("config 'reference' must be a list of at least 2 rows of 6 finite numbers")
    return rows


def _query_payload(query: zenoh.Query) -> bytes:
    return b"" if query.payload is None else bytes(query.payload.to_bytes())
