"""What the hydraulic valves and the ECU add on top of the FMU's first-order lags (tau_gamma,
tau_phi, tau_v are FMU parameters): a rate limit and a deadband on omega1 and omega2, and a
command delay of whole CAN cycles (the ECU applies a command one cycle late at best)."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from sil.sensors.base import check_number


@dataclass(frozen=True)
class ActuatorConfig:
    rate_limit: float = math.inf  # rad/s, |omega1|, |omega2| the valves can deliver
    deadband: float = 0.0  # rad/s; smaller commanded rates do not move the valve
    delay_steps: int = 0  # plant steps (CAN cycles of Ts) between the ECU's latch and the valve

    def __post_init__(self) -> None:
        if not (isinstance(self.rate_limit, int | float) and self.rate_limit > 0):
            raise ValueError(f"actuators.rate_limit must be > 0 rad/s, got {self.rate_limit!r}")
        check_number("actuators", "deadband", self.deadband)
        if self.deadband >= self.rate_limit:
            raise ValueError("actuators.deadband must be below the rate limit")
        if isinstance(self.delay_steps, bool) or not isinstance(self.delay_steps, int):
            raise ValueError(f"actuators.delay_steps must be an integer, got {self.delay_steps!r}")
        if not 0 <= self.delay_steps <= 50:
            raise ValueError(f"actuators.delay_steps must be in [0, 50], got {self.delay_steps}")

    @property
    def ideal(self) -> bool:
        return math.isinf(self.rate_limit) and self.deadband == 0.0 and self.delay_steps == 0


def valve(rate: float, config: ActuatorConfig) -> float:
    """The rate a valve delivers for a commanded one: nothing inside the deadband, then clipped."""
    if abs(rate) <= config.deadband:
        return 0.0
    return max(-config.rate_limit, min(config.rate_limit, rate))


class Actuators:
    """ECU output (v_f, omega1, omega2) -> FMU inputs, step by step."""

    def __init__(self, config: ActuatorConfig) -> None:
        self.config = config
        self._queue: deque[tuple[float, float, float]] = deque(
            [(0.0, 0.0, 0.0)] * config.delay_steps
        )

    def apply(self, v_f: float, omega1: float, omega2: float) -> tuple[float, float, float]:
        self._queue.append((v_f, omega1, omega2))
        v, w1, w2 = self._queue.popleft()
        return v, valve(w1, self.config), valve(w2, self.config)
