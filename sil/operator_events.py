"""Plant-side operator events and off-path starts for closed-loop runs.

An operator stop holds the vehicle where the applied command reaches the plant: from `at_s` for
`stop_for_s` seconds the ECU applies v_f = 0 and no steering rates whatever the controller asks,
then control is handed back. A start offset places the vehicle relative to the path start:
`offset_m` to the left of the path (negative: right), the tractor's heading `heading_deg` from
the path direction, the articulation beta `beta_deg`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MAX_OFFSET_M = 1e3  # farther than any field: a typo, not a start


@dataclass(frozen=True)
class OperatorStop:
    at_s: float
    stop_for_s: float

    def __post_init__(self) -> None:
        _check_finite("at_s", self.at_s, minimum=0.0)
        _check_finite("stop_for_s", self.stop_for_s, minimum=0.0, open_lower=True)

    def holds(self, t: float) -> bool:
        return self.at_s - 1e-9 <= t < self.at_s + self.stop_for_s - 1e-9


def held_command(stops: tuple[OperatorStop, ...], t: float, u: np.ndarray) -> np.ndarray:
    """The command the plant gets at time t: u, or all zeros while an operator stop holds."""
    if any(stop.holds(t) for stop in stops):
        return np.zeros_like(np.asarray(u, dtype=float))
    return np.asarray(u, dtype=float)


def total_hold_s(stops: tuple[OperatorStop, ...]) -> float:
    return float(sum(stop.stop_for_s for stop in stops))


@dataclass(frozen=True)
class StartOffset:
    offset_m: float = 0.0
    heading_deg: float = 0.0
    beta_deg: float = 0.0

    def __post_init__(self) -> None:
        _check_finite("offset_m", self.offset_m, limit=MAX_OFFSET_M)
        _check_finite("heading_deg", self.heading_deg, limit=180.0)
        _check_finite("beta_deg", self.beta_deg, limit=89.0)

    @property
    def is_nominal(self) -> bool:
        return self.offset_m == 0.0 and self.heading_deg == 0.0 and self.beta_deg == 0.0

    def apply(self, point: np.ndarray, yaw: float) -> tuple[np.ndarray, float, float]:
        """(controlled point, theta_r, beta) for a path start at `point` with direction `yaw`."""
        left = np.array([-math.sin(yaw), math.cos(yaw)])
        return (
            np.asarray(point, dtype=float) + self.offset_m * left,
            yaw + math.radians(self.heading_deg),
            math.radians(self.beta_deg),
        )


def _check_finite(
    name: str,
    value: object,
    *,
    minimum: float | None = None,
    open_lower: bool = False,
    limit: float | None = None,
) -> None:
    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if minimum is not None and (value < minimum or (open_lower and value <= minimum)):
        raise ValueError(f"{name} must be {'>' if open_lower else '>='} {minimum:g}, got {value}")
    if limit is not None and abs(value) > limit:
        raise ValueError(f"{name} must be within ±{limit:g}, got {value}")


def scenario_stops(events: list) -> tuple[OperatorStop, ...]:
    """A scenario's `[[events]]` (objects with at_s, stop_for_s) as operator stops."""
    return tuple(OperatorStop(float(e.at_s), float(e.stop_for_s)) for e in events)
