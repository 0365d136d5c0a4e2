"""What every sensor shares: rate, latency, noise and bias, and the one method the suite calls."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from contract.measurement import Reading
from controller.model import VehicleParams


def check_number(owner: str, name: str, value: object, *, low: float = 0.0) -> float:
    """A finite number >= low, or a ValueError naming the option."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{owner}.{name} must be a finite number, got {value!r}")
    if value < low:
        raise ValueError(f"{owner}.{name} must be >= {low}, got {value}")
    return float(value)


@dataclass(frozen=True)
class Timing:
    """rate_hz: samples per second (at most the plant's 1/Ts); latency_s: measured -> delivered."""

    rate_hz: float = 10.0
    latency_s: float = 0.0

    def __post_init__(self) -> None:
        if check_number("sensor", "rate_hz", self.rate_hz) <= 0:
            raise ValueError(f"sensor.rate_hz must be > 0, got {self.rate_hz}")
        check_number("sensor", "latency_s", self.latency_s)

    def due(self, k: int, Ts: float) -> bool:
        """Sampled at plant step k (rates are rounded to whole steps)."""
        every = max(1, round(1.0 / (self.rate_hz * Ts)))
        return k % every == 0


class Sensor(Protocol):
    """A sensor turns the plant's true state at time t into one reading (or None: no sample)."""

    timing: Timing

    def sample(
        self, t: float, x_true: np.ndarray, plant: VehicleParams, rng: np.random.Generator
    ) -> Reading | None: ...


def wrap_angle(a: float) -> float:
    """To (-pi, pi]: a heading sensor reports its angle wrapped."""
    return math.pi - (math.pi - a) % (2 * math.pi)
