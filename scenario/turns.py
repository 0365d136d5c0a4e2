"""Turn feasibility of the vehicle and the headland U-turn between two parallel rows."""

from __future__ import annotations

import math

import numpy as np

from controller.model import VehicleParams
from controller.reference import TURN, Arc, Line, Segment


def min_turn_radius(
    vehicle: VehicleParams, gamma_max: float, phi_max: float, usable: float = 0.5
) -> float:
    """Smallest steady-circle radius of trailer and front axles using `usable` of the angle bounds.

    Steady circle: omega1 = omega2 = 0; the rear block turns about a centre on its axle line.
    The margin (usable < 1) leaves steering authority for transients and disturbances.
    """
    if not 0.0 < usable <= 1.0:
        raise ValueError(f"usable fraction must be in (0, 1], got {usable}")
    p = vehicle
    best = math.inf
    for gamma in np.linspace(0.0, usable * gamma_max, 61):
        for phi in np.linspace(0.0, usable * phi_max, 61):
            if gamma + phi <= 1e-6:
                continue
            denom = p.L_r + p.L_f * math.cos(gamma)
            rear = denom * math.cos(gamma + phi) / math.sin(gamma + phi) + p.L_f * math.sin(gamma)
            hitch_sq = rear**2 + p.d1**2
            trailer = math.sqrt(max(hitch_sq - p.d2**2, 0.0))
            front = math.hypot(denom, p.L_f * math.sin(gamma) - rear)
            best = min(best, max(trailer, front))
    return best


def u_turn(p: np.ndarray, heading: np.ndarray, spacing: float, radius: float, speed: float):
    """U-turn from `p` (driving along unit vector `heading`) to the parallel row `spacing` m to
    the left (> 0) or right (< 0): a semicircle, or quarter + straight + quarter when wider.

    Built from exact vectors (no angle sums) so the paper's field comes out bit for bit.
    """
    side = 1.0 if spacing > 0 else -1.0
    normal = side * np.array([-heading[1], heading[0]])
    gap = abs(spacing) - 2 * radius
    centre = p + radius * normal
    start_angle = math.atan2(*(p - centre)[::-1])
    if gap <= 1e-9:
        return [Arc(centre, radius, start_angle, side * math.pi, speed)]
    q1 = Arc(centre, radius, start_angle, side * math.pi / 2, speed)
    mid0 = q1.point(np.array([q1.length]))[0]
    mid1 = mid0 + gap * normal
    q2_start = math.atan2(*(mid1 - (centre + gap * normal))[::-1])
    q2 = Arc(centre + gap * normal, radius, q2_start, side * math.pi / 2, speed)
    segments: list[Segment] = [q1, Line(mid0, mid1, speed, label=TURN), q2]
    return segments
