"""The whole loop: FMU plant + virtual ECU -> Zenoh -> NMPC -> Zenoh -> gateway -> CAN -> ECU.

Every component has its own Zenoh session on explicit loopback endpoints (a full mesh of peers,
no router), and the gateway and the ECU share a python-can bus. Layouts:
- `inline`: controller and gateway are threads of this process (virtual CAN bus by default);
- `processes`: they are `tractor-sil controller|gateway` child processes; the CAN bus then has to
  cross processes: socketcan (vcan0) where the kernel has it, else a loopback `tcphub` bus;
- `external`: only the plant side runs here (`tractor-sil plant`); controller and gateway are
  started elsewhere, on the Zenoh endpoints and CAN channel given."""

from __future__ import annotations

import logging
import math
import os
import shutil
import socket
import time
import uuid
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import can
import numpy as np

from can_tcp import CanHub
from contract import Command, KeySpace
from contract.zenoh_session import config_from
from controller.config import NmpcConfig
from controller.model import STATE_NAMES
from controller.reference import ReferencePath
from gateway.bus import BusConfig, open_bus
from gateway.codec import CanCodec
from gateway.core import CoreConfig
from gateway.e2e import counter_tolerance
from gateway.ecu_rules import EcuRulesConfig
from scenario import ScenarioError
from sil.closed_loop import ClosedLoopLog, default_steps, start_state, write_outputs
from sil.components import BusWrapper, Components, ComponentSpec, mesh
from sil.credentials import RunCredentials
from sil.engagement import engagement_metrics
from sil.estimation_metrics import EstimateLog, estimation_metrics
from sil.faults.bus import FaultyBus
from sil.fmu_check import FmuCheckError, check_plant_fmu
from sil.fmu_locator import fmu_path
from sil.fmu_plant import FmuError
from sil.fmu_variables import VariableNames
from sil.gc_freeze import start_up_heap_frozen
from sil.mcap_log import McapLog
from sil.metrics import compute_metrics
from sil.operator_events import OperatorStop, StartOffset, scenario_stops
from sil.path_end import PathEnd
from sil.plant_node import PlantNode, PlantNodeConfig, StepRecord
from sil.ports import free_loopback_ports
from sil.progress import Progress
from sil.realism import Realism, realism_for
from sil.recorders import CanRecorder, ZenohRecorder
from sil.servo_identification import servo_identification

if TYPE_CHECKING:
    from scenario import Scenario

log = logging.getLogger("tractor_sil.run")
Layout = Literal["inline", "processes", "external"]
READY_TIMEOUT_S = 60.0
CHILD_READY_TIMEOUT_S = 300.0  # a child process we started, still alive, still building


@dataclass(frozen=True)
class RunConfig:
    out: Path
    scenario: str = "paper-field"  # a built-in name or a scenario file
    controller: str = "trailer"
    solver: str = "fast"
    mode: Literal["lockstep", "realtime"] = "lockstep"
    layout: Layout = "inline"
    steps: int | None = None  # default: the whole reference plus a stop tail
    horizon: int = 60
    can_interface: str = "virtual"
    can_channel: str | None = None  # default: a fresh channel name per run (virtual)
    deadline_s: float = 2.0
    vehicle_id: str = "sil"
    prefix: str = "tractor"
    noise_std: tuple[float, ...] = (0.0,) * 6
    latency_steps: int = 0
    fmu_params: dict[str, float] = field(default_factory=dict)
    progress: bool = True
    plant_zenoh: str | Path | None = None  # external layout: the plant's Zenoh config
    allow_remote: bool = False
    fmu: Path | None = None  # the plant FMU (default: the scenario's, else the built one)
    resolved: Scenario | None = field(default=None, compare=False, repr=False)  # loaded already
    reference: str | None = None  # NMPC formulation override: "path" or "time" (the paper's)
    v_max: float | None = None  # NMPC speed bound override
    allow_reverse: bool = False
    start: StartOffset | None = None  # start offset override (default: the scenario's)
    stops: tuple[OperatorStop, ...] = ()  # operator stops (the ECU output is held at zero)
    realism: Realism | None = None  # default: the scenario's ([sensors] model, sil.realism)
    robust: bool = True  # False: a realistic plant with today's controller (handed the truth)


@dataclass
class RunResult:
    metrics: dict
    out: Path
    exit_reason: str


class RunError(RuntimeError):
    """The run could not start (bad output folder, missing FMU, a component did not come up)."""


@dataclass
class RunContext:
    """What a hook can reach while the loop runs."""

    config: RunConfig
    keys: KeySpace
    plant: PlantNode
    components: Components
    outputs: tuple = ()  # recorders and files with an `error` attribute (None while fine)


class RunHooks:
    """Extension points (fault injection); the defaults do nothing."""

    wrap_gateway_bus: BusWrapper | None = None

    def on_start(self, context: RunContext) -> None:
        """After every component is up, before step 0."""

    def on_step(self, k: int, context: RunContext, record: StepRecord) -> bool:
        """After step k; return False to end the run there."""
        return True


def run_sil(config: RunConfig, hooks: RunHooks | None = None) -> RunResult:
    """Everything is validated before the output folder is created: a refused run writes nothing."""
    hooks = hooks or RunHooks()
    scenario = _scenario(config)
    if not config.stops and scenario.spec.events:  # the command line's stops win over the file's
        config = replace(config, stops=scenario_stops(scenario.spec.events))
    nmpc = scenario.nmpc_config(model=config.controller, solver=config.solver, N=config.horizon)
    nmpc = nmpc.updated(
        **({} if config.reference is None else {"reference": config.reference}),
        **({} if config.v_max is None else {"v_max": config.v_max}),
        **({"allow_reverse": True} if config.allow_reverse else {}),
    )
    realism = _realism(config, scenario, nmpc)
    nmpc = realism.nmpc_config(nmpc)
    if realism.sensing is not None and config.layout == "external":
        raise RunError("the sensed (robust) controller runs in the inline or processes layout")
    if config.realism is not None and config.layout == "processes":  # the child cannot get it
        raise RunError("a realism given in code runs in the inline layout; processes: a scenario's")
    reference = scenario.reference(nmpc.Ts)
    steps = (
        config.steps if config.steps is not None else default_steps(nmpc, reference, config.stops)
    )
    if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
        raise RunError(f"steps must be an integer >= 1, got {config.steps!r}")
    PlantNodeConfig(  # the plant's own checks (noise, latency, deadline), before any file
        deadline_s=config.deadline_s,
        noise_std=config.noise_std,
        latency_steps=config.latency_steps,
    )
    if config.plant_zenoh is not None:  # a leaky or unreadable Zenoh config, before any file
        config_from(config.plant_zenoh, allow_remote=config.allow_remote)
    _check_can_interface(config)
    params = {**scenario.plant_params(), **realism.fmu_params, **config.fmu_params}
    fmu = _plant_fmu(config, scenario, params)
    created = _first_missing(config.out)
    out = prepare_output_dir(config.out)
    started: list[bool] = []  # set once step 0 runs: from then on every output is kept
    try:
        check_free_space(out, steps)
        scenario_file = scenario.write(out / "scenario.toml")
        setup = (scenario, scenario_file, nmpc, reference, steps, params, fmu, realism)
        return _run(config, hooks, setup, started)
    except BaseException:
        if created is not None and not started:
            shutil.rmtree(created, ignore_errors=True)  # nothing ran: leave no half folder
        raise


def _realism(config: RunConfig, scenario: Scenario, nmpc: NmpcConfig) -> Realism:
    """What the run adds to the ideal loop: the config's, else the scenario's (none: ideal)."""
    try:
        realism = config.realism or realism_for(scenario, nmpc)
    except ValueError as exc:
        raise RunError(f"scenario {scenario.label}: {exc}") from exc
    if not config.robust:
        return realism.with_controller(False)
    if config.mode == "realtime" and realism.sensing is not None:
        # real time: the plant applies what the ECU holds as it publishes the state, so the
        # command computed from that state takes effect one cycle later than in lockstep
        sensing = replace(
            realism.sensing, command_delay_s=realism.sensing.command_delay_s + nmpc.Ts
        )
        return replace(realism, sensing=sensing)
    return realism


def _first_missing(path: Path) -> Path | None:
    """The outermost folder of `path` that does not exist yet (what a clean-up may remove)."""
    missing = None
    for folder in (path, *path.parents):
        if folder.exists():
            break
        missing = folder
    return missing


def _scenario(config: RunConfig) -> Scenario:
    from scenario import load_scenario  # loaded on use: pydantic and shapely start slowly

    try:
        return config.resolved or load_scenario(config.scenario)
    except ScenarioError as exc:
        raise RunError(str(exc)) from exc


def _plant_fmu(config: RunConfig, scenario: Scenario, params: dict[str, float]) -> Path:
    try:
        path = config.fmu or scenario.fmu or fmu_path(2)
        return check_plant_fmu(path, params, VariableNames(scenario.plant_variables))
    except (FmuCheckError, FileNotFoundError, ValueError) as exc:
        raise RunError(str(exc)) from exc


def _check_can_interface(config: RunConfig) -> None:
    if config.can_interface == "socketcan" and not _has_socketcan():
        raise RunError(
            "--can-interface socketcan: this host has no SocketCAN (AF_CAN); use the default "
            "virtual bus or tcphub, or run on Linux with vcan0/can0"
        )
    hub = config.layout == "processes" and config.can_interface == "tcphub"
    if config.can_channel is None and config.can_interface != "virtual" and not hub:
        raise RunError(f"--can-channel is needed with the {config.can_interface} interface")


def _has_socketcan() -> bool:
    try:
        with socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW):
            return True
    except (AttributeError, OSError):
        return False


def _run(config: RunConfig, hooks: RunHooks, setup: tuple, started: list[bool]) -> RunResult:
    scenario, scenario_file, nmpc, reference, steps, params, fmu, realism = setup
    out = config.out
    keys = KeySpace(prefix=config.prefix, vehicle_id=config.vehicle_id)
    ports = dict(zip(("plant", "controller", "gateway"), free_loopback_ports(3), strict=True))
    with ExitStack() as stack:
        credentials = _credentials(stack, config)
        bus = _bus(stack, config)
        x0 = start_state(nmpc, reference, config.start or scenario.start_offset)
        plant = stack.enter_context(
            _plant(
                config,
                keys,
                bus,
                ports,
                nmpc,
                x0,
                params,
                (fmu, scenario.plant_variables),
                credentials,
                realism,
            )
        )
        mcap = stack.enter_context(McapLog(out / "run.mcap"))
        estimates = EstimateLog(plant.session, keys)
        stack.callback(estimates.close)
        recorder = ZenohRecorder(
            plant.session, keys, mcap, lambda: plant.plant.time
        )  # the plant's session sees all
        stack.callback(recorder.close)
        can_log = CanRecorder(bus, out, mcap, lambda: plant.plant.time)
        stack.callback(can_log.close)
        spec = ComponentSpec(
            config.layout,
            config.mode,
            nmpc.model,
            nmpc.solver,
            scenario.label if scenario.is_builtin else str(scenario_file.resolve()),
            nmpc.N,
            nmpc,
            keys,
            bus,
            ports,
            wrap_gateway_bus=_gateway_bus_wrapper(hooks, realism, config.mode),
            credentials=credentials,
            reference=reference.states(),
            sensing=realism.sensing,
            realistic=scenario.realistic,
        )
        components = Components(spec)
        stack.callback(components.close)
        components.start()
        _wait_ready(plant, keys, components)
        context = RunContext(config, keys, plant, components, (recorder, can_log, mcap))
        hooks.on_start(context)
        started.append(True)
        # the path formulation ends at the path end, as closed-loop does (unless --steps is given)
        path_end = None
        if nmpc.reference == "path" and config.steps is None:
            path_end = PathEnd(nmpc, reference.states())
        with start_up_heap_frozen():  # no 100 ms collector pause mid-run (real time)
            loop = _run_loop(context, steps, reference, hooks, path_end)
        gateway_counts = components.gateway_counts() or plant.last_gateway_counts
    if loop.exit_reason == "completed" and (error := _output_error(context)):
        loop.exit_reason = f"output_error: {error}"  # failed while the files were closed
    clock = _reference_clock_s(plant, realism)  # the reference clock the controller tracked
    metrics = _metrics(
        loop, reference, recorder.commands, plant, gateway_counts, can_log.frames, clock
    )
    if realism.sensing is not None:
        truth = np.array([r.x_true for r in loop.records])
        metrics["estimation"] = estimation_metrics(estimates.snapshot(), truth, nmpc.Ts)
    if realism.sensors is not None and loop.records:  # the servo lags from what was measured
        metrics["identification"] = servo_identification(
            [r.readings for r in loop.records],
            np.array([r.delivered for r in loop.records]),
            nmpc.Ts,
        )
    metrics["link"]["duplicate_commands"] = recorder.duplicates
    try:
        _write(out, loop, reference, recorder.commands, metrics, config, realism, clock)
    except OSError as exc:
        raise RunError(
            f"the run ended ({loop.exit_reason}) but its results could not be written to {out}: "
            f"{exc}; the CAN logs and MCAP written until then are kept"
        ) from exc
    return RunResult(metrics, out, loop.exit_reason)


# The SIL models the ECU's operator: a fault is acknowledged 0.5 s after the ECU went off, so it
# stays visible in ecu/status that long and motion resumes only after it (ramped up).
SIL_ECU = EcuRulesConfig(auto_acknowledge_s=0.5)


def sil_ecu(mode: str, Ts: float) -> EcuRulesConfig:
    """The SIL's ECU for a run: its alive-counter check tolerates the losses its timeout does
    (gateway.e2e.counter_tolerance), for the cycle the gateway sends at in this mode:
    one frame per step in lockstep (2: one lost frame), the 50 ms cycle in real time (4)."""
    cycle = CoreConfig().cmd_cycle_s if mode == "realtime" else Ts
    return replace(SIL_ECU, max_delta_counter=counter_tolerance(SIL_ECU.timeout_s, cycle))


BYTES_PER_STEP = 30_000  # MCAP + candump + BLF + trajectory, measured ~12 kB; twice for margin
SPARE_BYTES = 5 << 20


def check_free_space(out: Path, steps: int) -> None:
    """Refuse to start a run that cannot be written whole."""
    need = steps * BYTES_PER_STEP + SPARE_BYTES
    free = shutil.disk_usage(out).free
    if free < need:
        raise RunError(
            f"only {free / 1e6:.1f} MB free in {out}; a run of {steps} steps needs about "
            f"{need / 1e6:.0f} MB"
        )


def _output_error(context: RunContext) -> str | None:
    errors = [r.error for r in context.outputs if r.error is not None]
    return str(errors[0]) if errors else None


def prepare_output_dir(out: Path) -> Path:
    """Create the folder and prove it is writable before anything runs (no silent loss later)."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.write_bytes(b"x" * 4096)
        probe.unlink()
    except OSError as exc:
        raise RunError(f"output directory {out} is not writable: {exc}") from exc
    return out


# -- components -------------------------------------------------------------------------------
def _credentials(stack: ExitStack, config: RunConfig) -> RunCredentials | None:
    """Fresh Zenoh credentials for a run whose components all start here; none for the plant
    alone (`tractor-sil plant` authenticates with its own --auth-file, if any)."""
    if config.layout == "external":
        return None
    credentials = RunCredentials.create(
        KeySpace(prefix=config.prefix, vehicle_id=config.vehicle_id)
    )
    stack.callback(credentials.remove)
    return credentials


@contextmanager
def _plant(
    config: RunConfig,
    keys: KeySpace,
    bus: BusConfig,
    ports: dict[str, int],
    nmpc: NmpcConfig,
    x0: np.ndarray,
    params: dict[str, float],
    fmu: tuple[Path, dict[str, str]],  # the file and its names for ours (fmu_variables)
    credentials: RunCredentials | None,
    realism: Realism,
) -> Iterator[PlantNode]:
    fmu_file, variables = fmu
    # A lost CAN frame makes the lockstep ECU wait out the deadline: keep that wait short.
    deadline_s = min(config.deadline_s, 1.0) if realism.can_loss > 0 else config.deadline_s
    node_config = PlantNodeConfig(
        stops=config.stops,
        keys=keys,
        zenoh_config=config.plant_zenoh or mesh(ports, "plant", credentials),
        allow_remote=config.allow_remote,
        bus=bus,
        mode=config.mode,
        Ts=nmpc.Ts,
        deadline_s=deadline_s,
        params=params,
        variables=variables,
        initial=dict(zip(STATE_NAMES, map(float, x0), strict=True)),
        noise_std=config.noise_std,
        latency_steps=config.latency_steps,
        ecu=sil_ecu(config.mode, nmpc.Ts),
        sensors=realism.sensors,
        actuators=realism.actuators,
    )
    ecu_bus = _ecu_bus_with_loss(config, bus, realism)
    try:
        node = PlantNode(node_config, fmu=fmu_file, bus=ecu_bus)
    except BaseException:
        if ecu_bus is not None:
            ecu_bus.shutdown()
        raise
    try:
        yield node
    finally:
        node.close()
        if ecu_bus is not None:
            ecu_bus.shutdown()


def _ecu_bus_with_loss(config: RunConfig, bus: BusConfig, realism: Realism) -> can.BusABC | None:
    """processes layout: the gateway is a child process, so the profile's frame loss goes on the
    ECU's side of the bus (the same frames, both directions); else None (the node opens its own)."""
    if config.layout != "processes" or realism.can_loss == 0:
        return None
    return _profile_loss(open_bus(bus, [CanCodec().cmd.frame_id]), realism, config.mode)


def _gateway_bus_wrapper(hooks: RunHooks, realism: Realism, mode: str) -> BusWrapper | None:
    """The hooks' wrapper, else the profile's frame loss (both directions) on the gateway's bus."""
    if hooks.wrap_gateway_bus is not None or realism.can_loss == 0:
        return hooks.wrap_gateway_bus
    return lambda bus: _profile_loss(bus, realism, mode)


def _profile_loss(bus: can.BusABC, realism: Realism, mode: str) -> FaultyBus:
    """bus losing the profile's share of frames both ways; drawn per frame stream in real time,
    so the same frames are lost in every real-time run (lockstep: one seeded generator)."""
    p = realism.can_loss
    return FaultyBus(bus, drop_p=p, drop_rx_p=p, seed=7, per_frame=mode == "realtime")


def _bus(stack: ExitStack, config: RunConfig) -> BusConfig:
    """The CAN bus of the run; for child processes without a channel given, a loopback hub."""
    if config.can_channel is not None:
        return BusConfig(config.can_interface, config.can_channel)
    if config.layout == "processes" and config.can_interface in ("virtual", "tcphub"):
        hub = CanHub().start()
        stack.callback(hub.stop)
        return BusConfig("tcphub", hub.channel)
    if config.can_interface != "virtual":
        raise RunError(f"--can-channel is needed with the {config.can_interface} interface")
    return BusConfig("virtual", f"tractor-sil-{uuid.uuid4().hex[:8]}")


def _wait_ready(plant: PlantNode, keys: KeySpace, components: Components) -> None:
    """Both the controller's and the gateway's liveliness tokens are visible to the plant.

    Components started elsewhere get READY_TIMEOUT_S; our own child processes may take longer
    on a loaded machine (the controller compiles its solver), as long as they are alive: one
    that exits ends the wait at once with its return code."""
    timeout = CHILD_READY_TIMEOUT_S if components.processes else READY_TIMEOUT_S
    deadline = time.monotonic() + timeout
    missing = ["controller", "gateway"]
    while missing and time.monotonic() < deadline:
        missing = [c for c in missing if not _alive(plant, keys.alive(c))]
        for name, process in components.processes.items():
            if name in missing and process.poll() is not None:
                raise RunError(f"the {name} process exited with rc {process.returncode}")
        if missing:
            time.sleep(0.05)
    if missing:
        raise RunError(f"component(s) {missing} did not come up within {timeout:.0f} s")


def _alive(plant: PlantNode, key: str) -> bool:
    return any(r.ok is not None for r in plant.session.liveliness().get(key, timeout=1.0))


# -- the loop ---------------------------------------------------------------------------------
DISENGAGED_STOP_S = 2.0  # a run ends once the ECU has been disengaged and at rest this long


@dataclass
class LoopLog:
    records: list = field(default_factory=list)  # sil.plant_node.StepRecord per step
    wall_s: float = 0.0
    exit_reason: str = "completed"


def _run_loop(
    context: RunContext,
    steps: int,
    reference: ReferencePath,
    hooks: RunHooks,
    path_end: PathEnd | None = None,
) -> LoopLog:
    plant = context.plant
    loop = LoopLog()
    progress = Progress(steps, plant.config.Ts, enabled=context.config.progress)
    engaged_once, idle_since = False, None
    start = time.perf_counter()
    try:
        for k in range(steps):
            if context.config.mode == "realtime":  # paced by the wall clock, never waits
                time.sleep(max(0.0, start + k * plant.config.Ts - time.perf_counter()))
            record = plant.step(k)
            loop.records.append(record)
            progress.update(k, time.perf_counter() - start, _reference_error(record, reference, k))
            engaged_once |= record.applied.engaged
            idle = engaged_once and not record.applied.engaged and abs(record.applied.v_f) < 1e-9
            idle_since = (idle_since if idle_since is not None else record.t) if idle else None
            if idle_since is not None and record.t - idle_since >= DISENGAGED_STOP_S:
                loop.exit_reason = record.applied.exit_code
                break
            if not hooks.on_step(k, context, record):
                loop.exit_reason = "stopped_by_hook"
                break
            if path_end is not None and path_end.update(record.x_true, record.applied.v_f):
                log.info("path completed at step %d: the run ends", k)
                break
            if error := _output_error(context):
                loop.exit_reason = f"output_error: {error}"
                log.error("stopping the run at step %d: outputs cannot be written: %s", k, error)
                break
    except FmuError as exc:
        loop.exit_reason = f"fmu_error: {exc}"
        log.error(
            "plant FMU failed at step %d: %s (outputs so far are kept)", len(loop.records), exc
        )
    except KeyboardInterrupt:
        loop.exit_reason = "interrupted"
    except can.CanError as exc:  # e.g. the CAN hub went away mid-run
        loop.exit_reason = f"can_error: {' '.join(str(exc).split())}"
        log.error("CAN failed at step %d: %s (outputs so far are kept)", len(loop.records), exc)
    except Exception as exc:  # a bug mid-run: the steps so far are still written
        loop.exit_reason = f"error: {type(exc).__name__}: {exc}"
        log.exception("the run failed at step %d (outputs so far are kept)", len(loop.records))
    finally:
        loop.wall_s = time.perf_counter() - start
        progress.close()
    if loop.exit_reason == "completed" and loop.records:
        loop.exit_reason = end_verdict(loop.records)
    return loop


COMMANDS_LOST = "remote_command_timeout"  # the ECU's exit code when the command stream stopped


def end_verdict(records: list) -> str:
    """The exit reason of a run that ran all its steps (docs/running.md, "Exit reasons").

    `completed` needs the ECU to have driven the vehicle, and not to have been left disengaged
    for good because the controller's commands stopped: if the last step finds the ECU not
    engaged with exit code remote_command_timeout (and it did not re-engage before the end),
    the run ends with that code, as it would have after DISENGAGED_STOP_S at rest."""
    if not any(r.applied.engaged for r in records):
        return "never_engaged"  # the ECU never drove the vehicle: no success
    last = records[-1].applied
    if not last.engaged and last.exit_code == COMMANDS_LOST:
        return COMMANDS_LOST
    return "completed"


def _reference_error(record: object, reference: ReferencePath, k: int) -> float:
    """Distance of the trailer axle from its time-indexed reference sample (progress line)."""
    i = min(k, len(reference) - 1)
    return float(np.hypot(*(record.x_true[:2] - reference.xy[i])))  # type: ignore[attr-defined]


@dataclass(frozen=True)
class _Applied:
    """A logged step in the closed loop's log format: what the ECU applied, and why."""

    u: np.ndarray
    mode: str
    status: str
    solve_ms: float
    iterations: int = 0


def _reference_clock_s(plant: PlantNode, realism: Realism) -> float:
    """When the reference clock started, in sim time: the first step the engaged ECU applied a
    speed (the plant's clock waits for it; lockstep: step 0) plus the sensed controller's start
    delay."""
    start = plant.clock_start if plant.clock_start is not None else 0
    return start * plant.config.Ts + realism.clock_delay_s


def _as_log(loop: LoopLog, commands: dict[int, Command], clock_s: float = 0.0) -> ClosedLoopLog:
    log_ = ClosedLoopLog()
    for r in loop.records:
        cmd = commands.get(r.seq)
        applied = _Applied(
            np.array([r.applied.v_f, r.applied.omega1, r.applied.omega2]),
            cmd.mode if cmd else "missing",
            f"ecu={r.applied.state}/{r.applied.exit_code} solver={cmd.solver_status if cmd else '-'}",
            cmd.solve_ms if cmd else math.nan,
        )
        log_.record(r.t - clock_s, r.x_true, r.outputs, applied)  # type: ignore[arg-type]
    return log_


def _metrics(
    loop: LoopLog,
    reference: ReferencePath,
    commands: dict[int, Command],
    plant: PlantNode,
    gateway_counts: dict[str, int],
    frames_on_bus: int,
    clock_s: float = 0.0,
) -> dict:
    if not loop.records:
        raise RunError(f"the run produced no step ({loop.exit_reason})")
    time_ = np.array([r.t for r in loop.records]) - clock_s
    trailer = np.array([r.x_true[:2] for r in loop.records])
    solve_ms = np.array([commands[r.seq].solve_ms for r in loop.records if r.seq in commands])
    failures = sum(1 for c in commands.values() if c.mode != "track")
    try:
        metrics = compute_metrics(
            reference, time_, trailer, solve_ms, failures, steps=len(loop.records)
        )
    except Exception as exc:  # any metrics error: the run's other outputs are still written
        log.exception("computing the metrics failed")
        loop.exit_reason = f"metrics_error: {type(exc).__name__}: {exc}"
        metrics = {"timing": {}, "error": f"{type(exc).__name__}: {exc}"}
    sim_s = len(loop.records) * plant.config.Ts
    metrics["timing"]["realtime_factor"] = sim_s / loop.wall_s if loop.wall_s > 0 else None
    metrics["timing"]["wall_s"] = loop.wall_s
    ecu = plant.ecu.counts
    metrics["link"] = {
        "frames_sent": int(gateway_counts.get("frames_sent", 0)),
        "frames_received": int(ecu.frames_received),
        "frames_rejected": int(ecu.frames_rejected + gateway_counts.get("frames_rejected", 0)),
        "deadline_misses": int(plant.deadline_misses + gateway_counts.get("deadline_misses", 0)),
        "commands_missing": int(sum(1 for r in loop.records if r.seq not in commands)),
        "frames_on_bus": int(frames_on_bus),
        "gateway": {k: int(v) for k, v in gateway_counts.items()},
    }
    metrics["engagement"] = engagement_metrics(loop.records)
    last = loop.records[-1].applied
    metrics["exit"] = {
        "reason": loop.exit_reason,
        "ecu_state": last.state,
        "ecu_exit_code": last.exit_code,
    }
    return metrics


def _write(
    out: Path,
    loop: LoopLog,
    reference: ReferencePath,
    commands: dict[int, Command],
    metrics: dict,
    config: RunConfig,
    realism: Realism,
    clock: float,
) -> None:
    values = {f.name: getattr(config, f.name) for f in fields(config)}
    info = {k: (str(v) if isinstance(v, Path) else v) for k, v in values.items()}
    del info["resolved"]
    info["realism"] = _json_safe(asdict(realism))
    info["reference_clock_delay_s"] = realism.clock_delay_s
    info["reference_clock_start_s"] = clock
    write_outputs(out, _as_log(loop, commands, clock), reference, metrics, {"run": info})


def _json_safe(value: object) -> object:
    """Infinity (an unlimited valve rate) as null: run.json stays strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value
