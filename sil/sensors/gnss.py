"""A GNSS antenna on the front or rear body, with a heading from a dual antenna (or IMU).

The antenna sits `lever_arm` metres from the articulation joint along its body's axis (positive:
towards the front axle for "front", towards the rear axle for "rear"). Its quality follows a
schedule: RTK fixed by default, float stretches (a larger white-noise sigma) and dropouts
(a reading with null values and quality "none", as a receiver without a fix reports)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from contract.measurement import Reading
from controller.model import VehicleParams
from sil.sensors.base import Timing, check_number, wrap_angle

BODIES = ("front", "rear")


@dataclass(frozen=True)
class Outage:
    """[start_s, end_s) of a float stretch (sigma_m) or a dropout (sigma_m is ignored)."""

    start_s: float
    end_s: float
    sigma_m: float = 0.2

    def __post_init__(self) -> None:
        check_number("gnss outage", "start_s", self.start_s)
        if check_number("gnss outage", "end_s", self.end_s) <= self.start_s:
            raise ValueError(f"gnss outage needs end_s > start_s, got {self.start_s}..{self.end_s}")
        check_number("gnss outage", "sigma_m", self.sigma_m)

    def covers(self, t: float) -> bool:
        return self.start_s <= t < self.end_s


def antenna_pose(x: np.ndarray, p: VehicleParams, body: str, lever_arm: float) -> np.ndarray:
    """[x, y, heading] of an antenna on `body` from a trailer-aware state (numpy)."""
    theta_r, gamma, beta = x[2], x[3], x[4]
    theta_t = theta_r - beta
    joint = x[0:2] + p.d2 * _e(theta_t) + (p.d1 + p.L_r) * _e(theta_r)
    if body == "front":
        heading = theta_r + gamma
        pos = joint + lever_arm * _e(heading)
    else:
        heading = theta_r
        pos = joint - lever_arm * _e(heading)
    return np.array([pos[0], pos[1], heading])


def _e(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


@dataclass(frozen=True)
class GnssSensor:
    body: str = "front"
    lever_arm: float = 1.5
    sigma_m: float = 0.01  # RTK fixed
    heading_sigma: float = math.radians(0.1)
    bias_m: tuple[float, float] = (0.0, 0.0)
    heading_bias: float = 0.0
    floats: tuple[Outage, ...] = ()
    dropouts: tuple[Outage, ...] = ()
    timing: Timing = field(default_factory=Timing)

    def __post_init__(self) -> None:
        if self.body not in BODIES:
            raise ValueError(f"gnss.body must be one of {BODIES}, got {self.body!r}")
        check_number("gnss", "lever_arm", self.lever_arm, low=-10.0)
        if self.lever_arm > 10.0:
            raise ValueError(f"gnss.lever_arm must be within ±10 m, got {self.lever_arm}")
        check_number("gnss", "sigma_m", self.sigma_m)
        check_number("gnss", "heading_sigma", self.heading_sigma)
        check_number("gnss", "heading_bias", self.heading_bias, low=-math.pi)
        if len(self.bias_m) != 2:
            raise ValueError("gnss.bias_m needs 2 values (east, north)")
        for b in self.bias_m:
            check_number("gnss", "bias_m", b, low=-100.0)

    def quality(self, t: float) -> tuple[str, float]:
        if any(o.covers(t) for o in self.dropouts):
            return "none", math.nan
        for o in self.floats:
            if o.covers(t):
                return "float", o.sigma_m
        return "fixed", self.sigma_m

    def sample(
        self, t: float, x_true: np.ndarray, plant: VehicleParams, rng: np.random.Generator
    ) -> Reading:
        quality, sigma = self.quality(t)
        if quality == "none":
            nan = {"x": math.nan, "y": math.nan, "heading": math.nan}
            return Reading("gnss", t, nan, {}, "none")
        pose = antenna_pose(x_true, plant, self.body, self.lever_arm)
        noise = rng.standard_normal(3)
        xy = pose[:2] + np.asarray(self.bias_m) + sigma * noise[:2]
        heading = wrap_angle(pose[2] + self.heading_bias + self.heading_sigma * noise[2])
        values = {"x": float(xy[0]), "y": float(xy[1]), "heading": heading}
        std = {"x": sigma, "y": sigma, "heading": self.heading_sigma}
        return Reading("gnss", t, values, std, quality)
