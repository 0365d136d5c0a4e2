"""Ellipse obstacles (paper §3) as smooth NMPC path constraints on body positions."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

BODIES = ("trailer", "front")


@dataclass(frozen=True)
class Ellipse:
    """Keep-out ellipse: centre (cx, cy), semi-axes a, b (m), rotated by `angle` (rad).

    `bodies` names the points that must stay outside ("trailer" axle and/or "front" axle).
    """

    cx: float
    cy: float
    a: float
    b: float
    angle: float = 0.0
    bodies: tuple[str, ...] = ("trailer",)

    def __post_init__(self) -> None:
        for name in ("cx", "cy", "a", "b", "angle"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or isinstance(value, bool):
                raise ValueError(f"Ellipse.{name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"Ellipse.{name} must be finite, got {value!r}")
        if self.a <= 0 or self.b <= 0:
            raise ValueError(f"Ellipse semi-axes must be > 0, got a={self.a}, b={self.b}")
        if not self.bodies or any(b not in BODIES for b in self.bodies):
            raise ValueError(f"Ellipse.bodies must be a non-empty subset of {BODIES}")

    def level(self, point: ca.SX | ca.MX) -> ca.SX | ca.MX:
        """>= 0 outside the ellipse, < 0 inside (the constraint is level >= 0)."""
        dx, dy = point[0] - self.cx, point[1] - self.cy
        c, s = math.cos(self.angle), math.sin(self.angle)
        along = (c * dx + s * dy) / self.a
        across = (-s * dx + c * dy) / self.b
        return along**2 + across**2 - 1.0

    def contains(self, x: float, y: float) -> bool:
        return float(self.level(ca.DM([x, y]))) < 0.0
