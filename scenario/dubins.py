"""Shortest paths of bounded curvature between two poses (Dubins), as reference segments.

Used for every headland connection that is not a plain U-turn between neighbouring rows: bulb
(Omega) turns between rows narrower than 2 R, and joins between row pieces split by holes.
Each of the six words (LSL, RSR, LSR, RSL, RLR, LRL) is built as segments and kept only if it
really ends on the target pose, so a formula slip can never produce a wrong path.
"""

from __future__ import annotations

import math

import numpy as np

from controller.reference import TURN, Arc, Line, Segment

TWO_PI = 2 * math.pi
Pose = tuple[float, float, float]  # x, y, heading (rad)


def _mod(a: float) -> float:
    return a % TWO_PI


def _words(alpha: float, beta: float, d: float) -> list[tuple[str, float, float, float]]:
    """Normalised (R = 1) lengths t, p, q of each feasible word."""
    sa, sb, ca, cb = math.sin(alpha), math.sin(beta), math.cos(alpha), math.cos(beta)
    cab = math.cos(alpha - beta)
    out = []
    tmp = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    if tmp >= 0:
        th = math.atan2(cb - ca, d + sa - sb)
        out.append(("LSL", _mod(-alpha + th), math.sqrt(tmp), _mod(beta - th)))
    tmp = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    if tmp >= 0:
        th = math.atan2(ca - cb, d - sa + sb)
        out.append(("RSR", _mod(alpha - th), math.sqrt(tmp), _mod(-beta + th)))
    tmp = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if tmp >= 0:
        p = math.sqrt(tmp)
        th = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out.append(("LSR", _mod(-alpha + th), p, _mod(-_mod(beta) + th)))
    tmp = d * d - 2 + 2 * cab - 2 * d * (sa + sb)
    if tmp >= 0:
        p = math.sqrt(tmp)
        th = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out.append(("RSL", _mod(alpha - th), p, _mod(beta - th)))
    tmp = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
    if abs(tmp) <= 1:
        p = _mod(TWO_PI - math.acos(tmp))
        t = _mod(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2)
        out.append(("RLR", t, p, _mod(alpha - beta - t + p)))
    tmp = (6 - d * d + 2 * cab + 2 * d * (-sa + sb)) / 8
    if abs(tmp) <= 1:
        p = _mod(TWO_PI - math.acos(tmp))
        t = _mod(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2)
        out.append(("LRL", t, p, _mod(_mod(beta) - alpha - t + p)))
    return out


def _build(start: Pose, word: str, lengths: tuple[float, ...], radius: float, speed: float):
    x, y, h = start
    segments: list[Segment] = []
    for letter, length in zip(word, lengths, strict=True):
        if length * radius < 1e-9:
            continue
        pos = np.array([x, y])
        if letter == "S":
            end = pos + length * radius * np.array([math.cos(h), math.sin(h)])
            segments.append(Line(pos, end, speed, label=TURN))
            x, y = end
            continue
        side = 1.0 if letter == "L" else -1.0
        centre = pos + side * radius * np.array([-math.sin(h), math.cos(h)])
        arc = Arc(centre, radius, h - side * math.pi / 2, side * length, speed)
        segments.append(arc)
        x, y = arc.point(np.array([arc.length]))[0]
        h = float(arc.yaw(arc.length))
    return segments, (float(x), float(y), h)


def dubins(start: Pose, goal: Pose, radius: float, speed: float) -> list[Segment]:
    """The shortest curvature-bounded chain of arcs and lines from `start` to `goal`."""
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    d = math.hypot(dx, dy) / radius
    theta = _mod(math.atan2(dy, dx)) if d > 0 else 0.0
    alpha, beta = _mod(start[2] - theta), _mod(goal[2] - theta)
    best: list[Segment] | None = None
    best_len = math.inf
    for word, t, p, q in sorted(_words(alpha, beta, d), key=lambda w: sum(w[1:])):
        segments, end = _build(start, word, (t, p, q), radius, speed)
        miss = math.hypot(end[0] - goal[0], end[1] - goal[1])
        kink = abs(math.remainder(end[2] - goal[2], TWO_PI))
        length = sum(s.length for s in segments)
        if segments and miss < 1e-6 and kink < 1e-6 and length < best_len:
            best, best_len = segments, length
    if best is None:
        raise ValueError(f"no curvature-bounded path from {start} to {goal}")
    return best
