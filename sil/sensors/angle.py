"""An angle encoder on a joint: articulation gamma, steering phi, or the hitch (beta)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from contract.measurement import Reading
from controller.model import STATE_NAMES, VehicleParams
from sil.sensors.base import Timing, check_number

JOINTS = ("gamma", "phi", "beta")


@dataclass(frozen=True)
class AngleSensor:
    joint: str  # "gamma", "phi" or "beta" (hitch angle)
    sigma: float = math.radians(0.1)
    bias: float = 0.0
    timing: Timing = field(default_factory=Timing)

    def __post_init__(self) -> None:
        if self.joint not in JOINTS:
            raise ValueError(f"angle sensor joint must be one of {JOINTS}, got {self.joint!r}")
        check_number(f"{self.joint} sensor", "sigma", self.sigma)
        check_number(f"{self.joint} sensor", "bias", self.bias, low=-math.inf)

    def sample(
        self, t: float, x_true: np.ndarray, plant: VehicleParams, rng: np.random.Generator
    ) -> Reading:
        del plant
        true = float(x_true[STATE_NAMES.index(self.joint)])
        value = true + self.bias + self.sigma * float(rng.standard_normal())
        return Reading(self.joint, t, {self.joint: value}, {self.joint: self.sigma})
