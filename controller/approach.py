"""Approach manoeuvre: a lead-in path from an off-path start to the path start.

The shortest forward-only path of bounded curvature between two poses (Dubins: three pieces,
each a left arc, a right arc or a straight; six words, the shortest valid one wins), built from
the reference path's own Line and Arc segments so it is followed like any path.
"""

from __future__ import annotations

import math

import numpy as np

from controller.reference import STRAIGHT, Arc, Line, Segment

TWO_PI = 2 * math.pi
POSE_TOL = 1e-6  # end pose mismatch that rejects a candidate word (guards the closed forms)


def _mod(angle: float) -> float:
    return angle % TWO_PI


def _words(a: float, b: float, d: float) -> list[tuple[str, tuple[float, float, float]]]:
    """(word, (t, p, q)) in radius units for start/goal headings a, b relative to the line."""
    sa, sb, ca, cb = math.sin(a), math.sin(b), math.cos(a), math.cos(b)
    cab = math.cos(a - b)
    out = []
    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    if p2 >= 0:
        tmp = math.atan2(cb - ca, d + sa - sb)
        out.append(("LSL", (_mod(-a + tmp), math.sqrt(p2), _mod(b - tmp))))
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    if p2 >= 0:
        tmp = math.atan2(ca - cb, d - sa + sb)
        out.append(("RSR", (_mod(a - tmp), math.sqrt(p2), _mod(-b + tmp))))
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out.append(("LSR", (_mod(-a + tmp), p, _mod(-b + tmp))))
    p2 = -2 + d * d + 2 * cab - 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out.append(("RSL", (_mod(a - tmp), p, _mod(b - tmp))))
    tmp = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
    if abs(tmp) <= 1:
        p = _mod(TWO_PI - math.acos(tmp))
        t = _mod(a - math.atan2(ca - cb, d - sa + sb) + p / 2)
        out.append(("RLR", (t, p, _mod(a - b - t + p))))
    tmp = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8
    if abs(tmp) <= 1:
        p = _mod(TWO_PI - math.acos(tmp))
        t = _mod(-a - math.atan2(ca - cb, d + sa - sb) + p / 2)
        out.append(("LRL", (t, p, _mod(b - a - t + p))))
    return out


def _pieces(
    start: np.ndarray,
    yaw: float,
    word: str,
    lengths: tuple[float, ...],
    r: float,
    v: float,
    label: str,
) -> tuple[list[Segment], np.ndarray, float]:
    segments: list[Segment] = []
    p = np.asarray(start, dtype=float)
    for kind, length in zip(word, lengths, strict=True):
        if length * r < 1e-9:
            continue
        if kind == "S":
            end = p + length * r * np.array([math.cos(yaw), math.sin(yaw)])
            segments.append(Line(p, end, v, label=label))
            p = end
            continue
        side = 1.0 if kind == "L" else -1.0
        centre = p + side * r * np.array([-math.sin(yaw), math.cos(yaw)])
        arc = Arc(centre, r, yaw - side * math.pi / 2, side * length, v)
        segments.append(arc)
        p = arc.point(np.array([arc.length]))[0]
        yaw += side * length
    return segments, p, yaw


def dubins(
    start: np.ndarray,
    start_yaw: float,
    goal: np.ndarray,
    goal_yaw: float,
    radius: float,
    v: float,
    label: str = STRAIGHT,
) -> list[Segment]:
    """Shortest forward path start -> goal with curvature <= 1/radius, as segments at speed v.

    `label` goes to the straight pieces (arcs are turns): a lead-in's straight is path, a
    headland connection's straight is part of the turn."""
    delta = (np.asarray(goal, dtype=float) - np.asarray(start, dtype=float)) / radius
    d, theta = float(np.hypot(*delta)), math.atan2(delta[1], delta[0])
    a, b = _mod(start_yaw - theta), _mod(goal_yaw - theta)
    best: list[Segment] | None = None
    best_len = math.inf
    for word, lengths in _words(a, b, d):
        segments, end, end_yaw = _pieces(start, start_yaw, word, lengths, radius, v, label)
        miss = np.linalg.norm(end - goal) + abs(math.remainder(end_yaw - goal_yaw, TWO_PI))
        total = sum(lengths) * radius
        if segments and miss < POSE_TOL * max(1.0, radius) and total < best_len:
            best, best_len = segments, total
    if best is None:
        sx, sy = np.asarray(start, dtype=float)
        gx, gy = np.asarray(goal, dtype=float)
        raise ValueError(
            f"approach: no forward path of radius {radius} m from ({sx:.2f}, {sy:.2f}) "
            f"to ({gx:.2f}, {gy:.2f})"
        )
    return best
