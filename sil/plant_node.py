"""The plant side of the loop: the FMU through fmpy plus the virtual tractor ECU on the CAN bus.

Each step k (sim time t = k·Ts): publish `plant/state` seq k; in lockstep, wait (wall-clock
deadline) for the gateway's ack that the frames of command k are on the bus and let the ECU read
them; the ECU's receiver rules give the FMU inputs; step the FMU by Ts; report ArticulatedState.
A command that misses its deadline is lost: the ECU keeps its last one until its own timeout,
which runs in sim time. In real time the ECU runs on the wall clock (seconds since the first
step), so a plant lagging behind the wall clock cannot understate frame ages. The ECU announces
its session token before the first plant/state, so the gateway can engage at step 0.
Each state also carries the reference clock: steps since the engaged ECU first applied a speed
(0 before), so a time-indexed reference waits until the vehicle moves (real time: the engage
sequence and the first commands take wall-clock time while the steps run on; lockstep: the ECU
drives from step 0, the clock is seq)."""

from __future__ import annotations

import logging
import secrets
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import can
import numpy as np
import zenoh

from contract import (
    ContractError,
    GatewayAck,
    KeySpace,
    Measurement,
    PlantState,
    decode,
    encode,
    encoding,
    loopback,
)
from contract.mailbox import Mailbox
from contract.zenoh_session import open_session
from controller.model import VehicleParams
from gateway.bus import BusConfig, open_bus
from gateway.codec import CanCodec
from gateway.ecu_rules import EcuOutput, EcuRulesConfig
from sil.actuators import ActuatorConfig, Actuators
from sil.fmu_plant import FmuPlant
from sil.fmu_variables import VariableNames
from sil.operator_events import OperatorStop
from sil.sensors import SensorsConfig, SensorSuite
from sil.virtual_ecu import VirtualEcu

log = logging.getLogger("tractor_sil.plant")
Mode = Literal["lockstep", "realtime"]


@dataclass(frozen=True)
class PlantNodeConfig:
    keys: KeySpace = field(default_factory=KeySpace)
    zenoh_config: str | Path = field(default_factory=lambda: loopback(None))
    allow_remote: bool = False
    bus: BusConfig = field(default_factory=BusConfig)
    mode: Mode = "lockstep"
    Ts: float = 0.1
    deadline_s: float = 2.0  # lockstep: wall time to wait for the command of a step
    params: Mapping[str, float] = field(default_factory=dict)  # FMU parameters
    variables: Mapping[str, str] = field(default_factory=dict)  # the FMU's names (fmu_variables)
    initial: Mapping[str, float] = field(default_factory=dict)  # start pose by state name
    noise_std: tuple[float, ...] = (0.0,) * 6  # measurement noise per state (m, rad)
    latency_steps: int = 0  # the published measurement is this many steps old
    seed: int = 0
    ecu: EcuRulesConfig = field(default_factory=EcuRulesConfig)
    sensors: SensorsConfig | None = None  # publish plant/measurement from these sensors
    actuators: ActuatorConfig = field(default_factory=ActuatorConfig)
    stops: tuple[OperatorStop, ...] = ()  # operator stops: the ECU output is held at zero

    def __post_init__(self) -> None:
        if self.mode not in ("lockstep", "realtime"):
            raise ValueError(f"mode must be 'lockstep' or 'realtime', got {self.mode!r}")
        if not (self.Ts > 0 and self.deadline_s > 0):
            raise ValueError("Ts and deadline_s must be > 0")
        if len(self.noise_std) != 6 or any(not 0 <= s < float("inf") for s in self.noise_std):
            raise ValueError("noise_std needs 6 finite values >= 0")
        if not isinstance(self.latency_steps, int) or self.latency_steps < 0:
            raise ValueError("latency_steps must be an integer >= 0")


@dataclass(frozen=True)
class StepRecord:
    """What happened in one step: the true state at t, what was published, what was applied."""

    seq: int
    t: float
    x_true: np.ndarray
    outputs: dict[str, float]
    x_published: np.ndarray
    applied: EcuOutput
    acked: bool  # lockstep: the command of this step reached the bus in time
    readings: tuple = ()  # the sensors' readings published at this step (realistic sensors)
    delivered: tuple[float, float, float] = (0.0, 0.0, 0.0)  # what the valves gave the FMU


class PlantNode:
    """Own Zenoh session, own FMU, own CAN bus handle (or an injected one, owned by the caller)."""

    def __init__(
        self, config: PlantNodeConfig, *, fmu: Path | None = None, bus: can.BusABC | None = None
    ) -> None:
        self.config = config
        self.deadline_misses = 0
        self.last_gateway_counts: dict[str, int] = {}  # from the gateway's latest ack
        self._rng = np.random.default_rng(config.seed)
        self._history: list[np.ndarray] = []
        self._u_applied = (0.0, 0.0, 0.0)
        self._wall0: float | None = None  # real time: the wall clock of the first step
        self.run_id = secrets.token_hex(8)  # in every sample: controller and gateway reset for it
        self.clock_start: int | None = None  # the first step the engaged ECU applied a speed
        self.plant = FmuPlant(
            fmu,
            params=config.params,
            initial=config.initial,
            names=VariableNames(config.variables),
        )
        try:
            self._own_bus = bus is None
            codec = CanCodec()
            self.ecu_bus = bus if bus is not None else open_bus(config.bus, [codec.cmd.frame_id])
            self.ecu = VirtualEcu(self.ecu_bus, config.ecu, codec)
            self.session = open_session(config.zenoh_config, allow_remote=config.allow_remote)
        except BaseException:
            self.plant.close()
            raise
        self._acks: Mailbox[bytes] = Mailbox(64)
        self._ack_sub = self.session.declare_subscriber(
            config.keys.gateway_ack, lambda sample: self._acks.put(sample.payload.to_bytes())
        )
        self._state_pub = self._cyclic_publisher(config.keys.plant_state, PlantState)
        self._measurement_pub = self._cyclic_publisher(config.keys.plant_measurement, Measurement)
        self.actuators = Actuators(config.actuators)
        self.sensors = (
            SensorSuite(config.sensors, _plant_geometry(config.params), config.Ts)
            if config.sensors is not None
            else None
        )
        self._token = self.session.liveliness().declare_token(config.keys.alive("plant"))

    def _cyclic_publisher(self, key: str, message: type) -> zenoh.Publisher:
        """A per-step sample: dropped rather than queued when late, at real-time priority."""
        return self.session.declare_publisher(
            key,
            encoding=encoding(message),
            congestion_control=zenoh.CongestionControl.DROP,
            priority=zenoh.Priority.REAL_TIME,
            express=True,
        )

    def step(self, k: int) -> StepRecord:
        """One sample; raises sil.fmu_plant.FmuError if the FMU refuses (the caller stops)."""
        t = k * self.config.Ts
        if self._wall0 is None:
            self._wall0 = time.monotonic()
            self.ecu.announce()  # the session token, before the gateway sees the first command
        x_true = self.plant.state()
        outputs = self.plant.outputs()
        x_pub = self._measure(x_true)
        clock = self.reference_clock(k)
        u = self._u_applied
        state = PlantState(
            seq=k, t=t, x=tuple(map(float, x_pub)), u_applied=u, clock=clock, run=self.run_id
        )
        self._state_pub.put(encode(state))
        readings: tuple = ()
        if self.sensors is not None:  # published after the truth: the sensed controller's trigger
            readings = tuple(self.sensors.step(k, x_true))
            message = Measurement(
                seq=k, t=t, readings=readings, u_applied=u, clock=clock, run=self.run_id
            )
            self._measurement_pub.put(encode(message))
        acked = self._receive_command(k, t)
        ecu_t = self._ecu_time(t)
        applied = self.ecu.inputs(ecu_t)
        if self.clock_start is None and applied.engaged and applied.v_f != 0.0:
            self.clock_start = k
            log.info("plant: the vehicle moves from step %d: the reference clock starts", k)
        if any(stop.holds(t) for stop in self.config.stops):  # the operator holds the machine
            applied = replace(applied, v_f=0.0, omega1=0.0, omega2=0.0)
        inputs = self.actuators.apply(applied.v_f, applied.omega1, applied.omega2)
        self.plant.set_inputs(*inputs)
        self.plant.do_step(self.config.Ts)
        self._u_applied = inputs
        after = self.plant.outputs()
        self.ecu.send_state(ecu_t, after["gamma"], after["phi"], applied.v_f)
        return StepRecord(
            k, t, x_true, outputs, x_pub, applied, acked, readings, tuple(map(float, inputs))
        )

    def reference_clock(self, k: int) -> int:
        """The reference step of plant step k: steps since the vehicle first moved, 0 before."""
        return 0 if self.clock_start is None else k - self.clock_start

    def _ecu_time(self, t: float) -> float:
        """The ECU's clock: sim time in lockstep, wall time since the first step in real time."""
        if self.config.mode == "realtime" and self._wall0 is not None:
            return time.monotonic() - self._wall0
        return t

    def _receive_command(self, k: int, t: float) -> bool:
        if self.config.mode == "realtime":
            self._drain_acks()  # nothing waits for them here, but they carry the link counts
            self.ecu.receive(self._ecu_time(t))
            return True
        ack = self._wait_ack(k)
        if ack is None:
            self.deadline_misses += 1
            self.ecu.receive(t)  # whatever is there; the ECU's sim-time timeout does the rest
            return False
        self.ecu.receive(t, until_counter=ack.counter, timeout=self.config.deadline_s)
        return True

    def _drain_acks(self) -> None:
        for payload in self._acks.get_all(0.0):
            self._take_ack(payload)

    def _take_ack(self, payload: bytes) -> GatewayAck | None:
        """Decode an ack and keep its link counts; None (logged) for a malformed one."""
        try:
            ack = decode(payload, GatewayAck)
        except ContractError as exc:
            log.error("plant: ignored a malformed gateway ack: %s", exc)
            return None
        self.last_gateway_counts = dict(ack.counts)
        return ack

    def _wait_ack(self, k: int) -> GatewayAck | None:
        deadline = time.monotonic() + self.config.deadline_s
        while (left := deadline - time.monotonic()) > 0:
            payload = self._acks.get(left)
            if payload is None:
                return None
            ack = self._take_ack(payload)
            if ack is not None and ack.seq == k and ack.run in (self.run_id, ""):
                return ack
            # acks of earlier steps (or of another run) arrive late: stale, dropped
        return None

    def _measure(self, x_true: np.ndarray) -> np.ndarray:
        noisy = x_true + self._rng.normal(0.0, 1.0, 6) * np.asarray(self.config.noise_std)
        self._history.append(noisy)
        lag = self.config.latency_steps
        if len(self._history) > lag + 1:
            self._history.pop(0)
        return self._history[0]

    def close(self) -> None:
        self.session.close()  # undeclares the token, publisher and subscriber with it
        if self._own_bus:
            self.ecu_bus.shutdown()
        self.plant.close()

    def __enter__(self) -> PlantNode:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _plant_geometry(params: Mapping[str, float]) -> VehicleParams:
    """The true geometry the sensors see: the FMU's parameters over the paper's defaults."""
    names = ("L_f", "L_r", "d1", "d2")
    return VehicleParams(**{n: float(params[n]) for n in names if n in params})
