"""The vehicle on a steady circle, and the front-body speed a reference needs (speed feedforward).

On a circle every body turns at the same yaw rate, so each point's speed is its distance from the
centre times that rate. The trailer axle drives radius R, the rear axle sqrt(R^2 + d2^2 - d1^2),
the front axle farther out: the front wheels (v_f, the NMPC's speed input) must run faster than
the trailer's reference speed in a turn (7 % on the paper field's R = 5 m). The split of the turn
between gamma and phi is free in the kinematics; the NMPC weighs both alike (Q), so gamma = phi.
"""

from __future__ import annotations

import math

import numpy as np

from controller.model import VehicleParams

FIXED_POINT_ITERATIONS = 30  # gamma = alpha_F(gamma) / 2 contracts by ~L_f / R per iteration
MIN_CHORD_M = 1e-9  # a reference sample this close to the next one stands still


def steady_hitch_angle(d1: float, d2: float, kappa: float) -> float:
    """The hitch angle beta of a trailer whose axle drives a circle of curvature kappa (sign of
    kappa, + left), rear body hitched d1 behind its axle: atan(d2 / R) + asin(d1 / |OH|), with
    the hitch at |OH| = sqrt(R^2 + d2^2) from the centre. 0 on a straight."""
    if kappa == 0.0:
        return 0.0
    radius = 1.0 / abs(kappa)
    hitch = math.hypot(radius, d2)
    return math.copysign(math.atan(d2 / radius) + math.asin(min(1.0, d1 / hitch)), kappa)


def steady_turn(vehicle: VehicleParams, kappa: float) -> tuple[float, float, float, float]:
    """(beta, gamma, phi, front-axle radius) of the vehicle whose trailer axle drives a circle
    of curvature kappa (+ left), with gamma = phi; on a straight (0, 0, 0, inf). A curve so tight
    that the hitch is nearer the centre than d1 (sqrt(R^2 + d2^2) < d1) has no steady circle: the
    rear axle is then taken at the centre, the limit steady_hitch_angle clamps to as well (beta
    with asin(1)), so a feedforward on such a reference gets a finite, bounded value, not a crash."""
    if kappa == 0.0:
        return 0.0, 0.0, 0.0, math.inf
    p, radius = vehicle, 1.0 / abs(kappa)
    beta = steady_hitch_angle(p.d1, p.d2, abs(kappa))
    # centre at the origin, rear axle at (R_r, 0) heading +y: the joint is L_r ahead of it
    rear = math.sqrt(max(0.0, radius**2 + p.d2**2 - p.d1**2))  # 0: no steady circle (above)
    gamma = 0.0
    for _ in range(FIXED_POINT_ITERATIONS):
        front = (rear - p.L_f * math.sin(gamma), p.L_r + p.L_f * math.cos(gamma))
        # the front wheels run along the circle through the front axle: gamma + phi is its
        # polar angle from the rear axle's
        gamma = 0.5 * math.atan2(front[1], front[0])
    front = (rear - p.L_f * math.sin(gamma), p.L_r + p.L_f * math.cos(gamma))
    sign = math.copysign(1.0, kappa)
    return sign * beta, sign * gamma, sign * gamma, math.hypot(*front)


def front_speed_ratio(vehicle: VehicleParams, kappa: float) -> float:
    """Front-axle speed per unit trailer-axle speed on a steady circle of curvature kappa."""
    if kappa == 0.0:
        return 1.0
    return steady_turn(vehicle, kappa)[3] * abs(kappa)


def front_speed_reference(
    states: np.ndarray, Ts: float, vehicle: VehicleParams, model: str
) -> np.ndarray:
    """(K,) v_f reference of each sample of a time-indexed reference (K, >= 3: x, y, yaw of the
    controlled point): the controlled point's speed to the next sample, times the steady
    front-speed ratio of the curvature there (trailer model; the tractor model controls the
    front axle itself). The last sample stands (0): the reference holds there."""
    ref = np.asarray(states, dtype=float)
    chord = np.linalg.norm(np.diff(ref[:, 0:2], axis=0), axis=1)
    dyaw = np.diff(ref[:, 2])
    moving = chord > MIN_CHORD_M
    kappa = np.where(moving, dyaw / np.where(moving, chord, 1.0), 0.0)
    speed = chord / Ts
    if model == "trailer":
        speed = speed * np.array([front_speed_ratio(vehicle, float(k)) for k in kappa])
    return np.append(speed, 0.0)
