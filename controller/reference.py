"""Time-indexed reference paths: the segment chain, its sampling, and the paper's field.

A path is a chain of segments (straight lines and circular arcs), each with a label ("straight"
or "turn") and a speed. Sampling it every Ts gives the time-indexed reference the NMPC tracks:
node i of the horizon at step t gets sample t + i. The path yaw (reference for theta_r) is
unwrapped so that it is continuous over the whole field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.model import NX

STRAIGHT, TURN = "straight", "turn"
FOLLOW_SPACING = 0.05  # m; candidate spacing of ReferencePath.follow's search
FOLLOW_NEAR = 1.0  # m; ReferencePath.follow advances progress only this close to the path


def _cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z component of the cross product of 2-D vectors (row-wise)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _e(theta: float) -> np.ndarray:
    return np.array([math.cos(theta), math.sin(theta)])


@dataclass(frozen=True)
class Line:
    start: np.ndarray
    end: np.ndarray
    speed: float
    label: str = STRAIGHT

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.end - self.start))

    @property
    def heading(self) -> float:
        d = self.end - self.start
        return math.atan2(d[1], d[0])

    def point(self, s: np.ndarray) -> np.ndarray:
        return self.start + np.outer(s, _e(self.heading))

    def yaw(self, s: np.ndarray) -> np.ndarray:
        return np.full(np.shape(s), self.heading)

    def project(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Arc length along the segment (clamped) and signed lateral offset (left > 0)."""
        d = _e(self.heading)
        rel = p - self.start
        s = np.clip(rel @ d, 0.0, self.length)
        foot = self.point(s)
        lateral = _cross2(np.broadcast_to(d, p.shape), p - foot)
        return s, lateral


@dataclass(frozen=True)
class Arc:
    center: np.ndarray
    radius: float
    start_angle: float  # polar angle of the start point seen from the centre
    sweep: float  # signed: > 0 counter-clockwise (left turn)
    speed: float
    label: str = TURN

    @property
    def length(self) -> float:
        return self.radius * abs(self.sweep)

    def _angle(self, s: np.ndarray) -> np.ndarray:
        return self.start_angle + np.sign(self.sweep) * np.asarray(s) / self.radius

    def point(self, s: np.ndarray) -> np.ndarray:
        a = self._angle(s)
        return self.center + self.radius * np.stack([np.cos(a), np.sin(a)], axis=-1)

    def yaw(self, s: np.ndarray) -> np.ndarray:
        return self._angle(s) + np.sign(self.sweep) * math.pi / 2

    def project(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rel = p - self.center
        angle = np.arctan2(rel[:, 1], rel[:, 0])
        travelled = np.sign(self.sweep) * (angle - self.start_angle)
        # Put the angle travelled in [-(2pi - |sweep|)/2, |sweep| + (2pi - |sweep|)/2).
        gap = (2 * math.pi - abs(self.sweep)) / 2
        travelled = np.mod(travelled + gap, 2 * math.pi) - gap
        s = np.clip(travelled * self.radius, 0.0, self.length)
        foot = self.point(s)
        d = np.stack([np.cos(self.yaw(s)), np.sin(self.yaw(s))], axis=-1)
        lateral = _cross2(d, p - foot)
        return s, lateral


Segment = Line | Arc


@dataclass(frozen=True)
class ReferencePath:
    """Samples every Ts of a segment chain; arrays have one row per sample (K of them)."""

    Ts: float
    segments: tuple[Segment, ...]
    t: np.ndarray  # (K,)
    xy: np.ndarray  # (K, 2)
    yaw: np.ndarray  # (K,) unwrapped
    speed: np.ndarray  # (K,) speed of the segment the sample is on
    s: np.ndarray  # (K,) arc length from the start
    labels: np.ndarray  # (K,) "straight" / "turn"
    segment_index: np.ndarray  # (K,)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def states(self) -> np.ndarray:
        """(K, NX) state references: path x, y and yaw for theta_r; 0 for gamma, beta, phi."""
        ref = np.zeros((len(self), NX))
        ref[:, 0:2], ref[:, 2] = self.xy, self.yaw
        return ref

    def nearest(self, points: np.ndarray, s_hint: np.ndarray, window: float = 15.0) -> dict:
        """Nearest path point of each xy point among path parts within `window` m of s_hint.

        The window keeps a point lagging in a turn from snapping onto the next row; a point with
        no path part inside it (a vehicle stopped far behind its reference) takes the nearest
        part of the whole path. Returns arc length `s`, signed `cross` track (left > 0) and the
        `label` there.
        """
        points = np.atleast_2d(np.asarray(points, dtype=float))
        windowed = self._nearest(points, np.zeros(len(points)) + s_hint, window)
        lost = ~np.isfinite(windowed["d"])
        if np.any(lost):
            anywhere = self._nearest(points[lost], np.zeros(int(lost.sum())), math.inf)
            for key in windowed:
                windowed[key][lost] = anywhere[key]
        return {
            "s": windowed["s"],
            "cross": windowed["cross"],
            "label": windowed["label"].astype(str),
        }

    def _nearest(self, points: np.ndarray, s_hint: np.ndarray, window: float) -> dict:
        best_d = np.full(len(points), np.inf)
        out_s, out_cross = np.zeros(len(points)), np.zeros(len(points))
        out_label = np.empty(len(points), dtype=object)
        offset = 0.0
        for seg in self.segments:
            s_local, lateral = seg.project(points)
            s_global = offset + s_local
            dist = np.linalg.norm(points - seg.point(s_local), axis=1)
            allowed = np.abs(s_global - s_hint) <= window
            better = allowed & (dist < best_d)
            best_d[better] = dist[better]
            out_s[better] = s_global[better]
            out_cross[better] = lateral[better]
            out_label[better] = seg.label
            offset += seg.length
        return {"d": best_d, "s": out_s, "cross": out_cross, "label": out_label}

    def follow(self, points: np.ndarray, back: float = 1.0, ahead: float = 0.1) -> dict:
        """Nearest path point of each xy point of a *driven track*, following its own progress.

        Point i searches [s_{i-1} - back, s_{i-1} + 1.5 x (distance driven since i-1) + ahead]
        (1.5: a point inside a curve projects faster than it moves), so a point lagging any
        distance behind the clock is measured where it is, a point farther than FOLLOW_NEAR
        off the path does not advance progress (it cannot ratchet along it), a turn is never cut
        to the next row, and nothing raises. The first point searches from the path start, or,
        standing within FOLLOW_NEAR of the path elsewhere (engaged mid-field), from the earliest
        path point that near.
        Returns `s`, signed `cross` track (left > 0) and `label` like `nearest`.
        """
        points = np.atleast_2d(np.asarray(points, dtype=float))
        s_dense, xy_dense = self.points_every(FOLLOW_SPACING)
        offsets = np.concatenate([[0.0], np.cumsum([seg.length for seg in self.segments])])
        seg_of = np.clip(
            np.searchsorted(offsets, s_dense, side="right") - 1, 0, len(self.segments) - 1
        )
        out_s, out_cross = np.zeros(len(points)), np.zeros(len(points))
        out_label = np.empty(len(points), dtype=object)
        p_prev = points[0] if len(points) else np.zeros(2)
        s_prev = _first_near(s_dense, xy_dense, p_prev) if len(points) else 0.0
        for i, p in enumerate(points):
            driven = float(np.linalg.norm(p - p_prev))
            lo, hi = max(0.0, s_prev - back), s_prev + 1.5 * driven + ahead
            a, b = np.searchsorted(s_dense, lo), np.searchsorted(s_dense, hi, side="right")
            a, b = min(a, len(s_dense) - 1), max(b, min(a, len(s_dense) - 1) + 1)
            j = a + int(np.argmin(np.linalg.norm(xy_dense[a:b] - p, axis=1)))
            seg = self.segments[seg_of[j]]
            s_local, lateral = seg.project(p[None, :])
            out_s[i] = float(np.clip(offsets[seg_of[j]] + s_local[0], lo, max(lo, hi)))
            out_cross[i], out_label[i] = lateral[0], seg.label
            if abs(out_cross[i]) <= FOLLOW_NEAR:  # far off the path: progress holds
                s_prev = max(s_prev, float(out_s[i]))
            p_prev = p
        return {"s": out_s, "cross": out_cross, "label": out_label.astype(str)}

    def points_every(self, spacing: float) -> tuple[np.ndarray, np.ndarray]:
        """(s, xy) of points at most `spacing` apart along the whole path (segment ends included)."""
        s_all, xy_all, offset = [], [], 0.0
        for seg in self.segments:
            n = max(1, math.ceil(seg.length / spacing))
            s = np.linspace(0.0, seg.length, n + 1)[:-1]
            s_all.append(offset + s)
            xy_all.append(seg.point(s))
            offset += seg.length
        last = self.segments[-1]
        s_all.append(np.array([offset]))
        xy_all.append(last.point(np.array([last.length])))
        return np.concatenate(s_all), np.vstack(xy_all)


def sample_path(segments: list[Segment], Ts: float) -> ReferencePath:
    """Sample each segment at its speed (rounded to whole samples) and stitch them."""
    _check_positive("Ts", Ts)
    if not segments:
        raise ValueError("a path needs at least one segment")
    xy, yaw, speed, s_all, labels, index = [], [], [], [], [], []
    offset = 0.0
    for i, seg in enumerate(segments):
        _check_positive("segment speed", seg.speed)
        if seg.length <= 0.0:
            raise ValueError(f"segment {i} has zero length")
        n = max(1, round(seg.length / (seg.speed * Ts)))
        s = np.arange(n) * seg.length / n
        xy.append(seg.point(s))
        yaw.append(seg.yaw(s))
        speed.append(np.full(n, seg.length / (n * Ts)))
        s_all.append(offset + s)
        labels += [seg.label] * n
        index.append(np.full(n, i))
        offset += seg.length
    last = segments[-1]
    xy.append(last.point(np.array([last.length])))
    yaw.append(last.yaw(np.array([last.length])))
    speed.append(speed[-1][-1:])
    s_all.append(np.array([offset]))
    labels.append(last.label)
    index.append(np.array([len(segments) - 1]))
    xy_arr = np.vstack(xy)
    _check_continuity(segments)
    return ReferencePath(
        Ts=Ts,
        segments=tuple(segments),
        t=np.arange(len(xy_arr)) * Ts,
        xy=xy_arr,
        yaw=np.unwrap(np.concatenate(yaw)),
        speed=np.concatenate(speed),
        s=np.concatenate(s_all),
        labels=np.array(labels),
        segment_index=np.concatenate(index),
    )


def _check_continuity(segments: list[Segment]) -> None:
    for i in range(1, len(segments)):
        a, b = segments[i - 1], segments[i]
        gap = np.linalg.norm(a.point(np.array([a.length]))[0] - b.point(np.array([0.0]))[0])
        kink = abs(math.remainder(float(a.yaw(a.length)) - float(b.yaw(0.0)), 2 * math.pi))
        if gap > 1e-6 or kink > 1e-6:
            raise ValueError(
                f"segments {i - 1} and {i} do not join (gap {gap:.3g} m, {kink:.3g} rad)"
            )


# -- the paper's field -------------------------------------------------------------------------
def paper_field(Ts: float = 0.1, v_straight: float = 1.92, v_turn: float = 1.3) -> ReferencePath:
    """5 rows of 40 m along ±x at y = 0, 10, ..., 40 joined by R = 5 m semicircles outside."""
    segments: list[Segment] = []
    for row in range(5):
        y = 10.0 * row
        x0, x1 = (0.0, 40.0) if row % 2 == 0 else (40.0, 0.0)
        segments.append(Line(np.array([x0, y]), np.array([x1, y]), v_straight))
        if row < 4:
            centre = np.array([x1, y + 5.0])
            left = row % 2 == 0  # eastbound rows turn left (CCW), westbound rows right
            # Both turns start below their centre: CCW at the east end, CW at the west end.
            segments.append(Arc(centre, 5.0, -math.pi / 2, math.pi if left else -math.pi, v_turn))
    return sample_path(segments, Ts)


def _check_positive(name: str, value: object) -> None:
    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if value <= 0:
        raise ValueError(f"{name} must be > 0, got {value}")


# The controller's own default path (the `nmpc/config` queryable can switch back to it). Fields,
# imported tracks and coverage routes are built by the `scenario` package and handed in.
SCENARIOS = ("paper-field",)


def scenario_reference(name: str, Ts: float) -> ReferencePath:
    if name in SCENARIOS:
        return paper_field(Ts=Ts)
    raise ValueError(f"unknown scenario {name!r}; known: {SCENARIOS}")


def _first_near(s: np.ndarray, xy: np.ndarray, point: np.ndarray) -> float:
    """Progress of the nearest path point in the earliest stretch within FOLLOW_NEAR (0 if none)."""
    distance = np.linalg.norm(xy - point, axis=1)
    near = distance <= FOLLOW_NEAR
    if not near.any():
        return 0.0
    first = int(np.argmax(near))
    end = len(near) if near[first:].all() else first + int(np.argmin(near[first:]))
    return float(s[first + int(np.argmin(distance[first:end]))])
