"""The sensor suite of a plant: samples each sensor at its rate and delivers each reading once its
latency has passed (latencies are rounded up to whole plant steps: the plant steps every Ts)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from contract.measurement import Reading
from controller.model import VehicleParams
from sil.sensors.angle import AngleSensor
from sil.sensors.base import Sensor
from sil.sensors.gnss import GnssSensor


def _default_angles() -> tuple[AngleSensor, ...]:
    return (AngleSensor("gamma"), AngleSensor("phi"))


@dataclass(frozen=True)
class SensorsConfig:
    """The tractor's sensors; `plant` is the true geometry the sensors see (it may differ from the
    controller's)."""

    gnss: GnssSensor | None = field(default_factory=GnssSensor)
    angles: tuple[AngleSensor, ...] = field(default_factory=_default_angles)
    seed: int = 0

    def __post_init__(self) -> None:
        joints = [a.joint for a in self.angles]
        if len(set(joints)) != len(joints):
            raise ValueError(f"one sensor per joint, got {joints}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"sensors.seed must be an integer >= 0, got {self.seed!r}")

    @property
    def sensors(self) -> tuple[Sensor, ...]:
        return ((self.gnss,) if self.gnss is not None else ()) + tuple(self.angles)


class SensorSuite:
    def __init__(self, config: SensorsConfig, plant: VehicleParams, Ts: float) -> None:
        self.config, self.plant, self.Ts = config, plant, Ts
        self._rng = np.random.default_rng(config.seed)
        self._in_flight: list[tuple[float, Reading]] = []  # (deliver at, reading)

    def step(self, k: int, x_true: np.ndarray) -> tuple[Reading, ...]:
        """Sample the sensors due at step k (time k·Ts); return the readings delivered now."""
        t = k * self.Ts
        for sensor in self.config.sensors:
            if sensor.timing.due(k, self.Ts):
                reading = sensor.sample(t, x_true, self.plant, self._rng)
                if reading is not None:
                    steps = math.ceil(sensor.timing.latency_s / self.Ts - 1e-9)
                    self._in_flight.append((t + steps * self.Ts, reading))
        now = [r for due, r in self._in_flight if due <= t + 1e-9]
        self._in_flight = [(due, r) for due, r in self._in_flight if due > t + 1e-9]
        return tuple(sorted(now, key=lambda r: r.t))
