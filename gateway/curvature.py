"""Curvature of the front axle's path for the ISOBUS Guidance System Command.

Chosen: from the command (v_f, omega1, omega2) and the measured gamma, phi (ArticulatedState), with
the model of ARCHITECTURE.md section 3. The front axle moves along heading theta_r + gamma + phi, so
its path curvature is (theta_r_dot + omega1 + omega2) / v_f. The command carries no predicted state,
and the plan (nmpc/plan) is not subscribed, so the measured angles stand in for the state."""

from __future__ import annotations

import math
from dataclasses import dataclass

MIN_SPEED = 0.05  # m/s; below this the curvature is undefined and the last one is held


@dataclass(frozen=True)
class Geometry:
    L_f: float = 0.8  # front axle to articulation joint, m
    L_r: float = 1.3  # articulation joint to rear axle, m


def front_axle_curvature(
    v_f: float, omega1: float, omega2: float, gamma: float, phi: float, geometry: Geometry
) -> float | None:
    """1/m, positive left; None where undefined (|v_f| < MIN_SPEED)."""
    if abs(v_f) < MIN_SPEED:
        return None
    cos_g = math.cos(gamma)
    theta_r_dot = (v_f * math.sin(gamma + phi) - geometry.L_f * cos_g * omega1) / (
        geometry.L_r + geometry.L_f * cos_g
    )
    return (theta_r_dot + omega1 + omega2) / v_f
