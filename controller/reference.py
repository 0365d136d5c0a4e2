"""Time-indexed reference paths: the paper's field and a general row-coverage generator.

A path is a chain of segments (straight lines and circular arcs), each with a label ("straight"
or "turn") and a speed. Sampling it every Ts gives the time-indexed reference the NMPC tracks:
node i of the horizon at step t gets sample t + i. The path yaw (reference for theta_r) is
unwrapped so that it is continuous over the whole field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.model import NX, VehicleParams

STRAIGHT, TURN = "straight", "turn"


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

        The window keeps a point lagging in a turn from snapping onto the next row.
        Returns arc length `s`, signed `cross` track (left > 0) and the `label` there.
        """
        points = np.atleast_2d(np.asarray(points, dtype=float))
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
        if not np.all(np.isfinite(best_d)):
            raise ValueError("nearest: some points have no path part within the window")
        return {"s": out_s, "cross": out_cross, "label": out_label.astype(str)}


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


# -- turn feasibility ---------------------------------------------------------------------------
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


# -- general coverage generator -----------------------------------------------------------------
def validate_polygon(polygon: np.ndarray) -> np.ndarray:
    """A convex, simple, non-degenerate polygon as (M, 2) counter-clockwise vertices."""
    poly = np.asarray(polygon, dtype=float)
    if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3:
        raise ValueError(f"polygon must be (M >= 3, 2) vertices, got shape {poly.shape}")
    if not np.all(np.isfinite(poly)):
        raise ValueError("polygon vertices must be finite")
    edges = np.roll(poly, -1, axis=0) - poly
    if np.any(np.linalg.norm(edges, axis=1) < 1e-9):
        raise ValueError("polygon has repeated consecutive vertices")
    area = 0.5 * float(
        np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    )
    if abs(area) < 1e-9:
        raise ValueError("polygon has zero area")
    if area < 0:
        poly, edges = poly[::-1].copy(), None
        edges = np.roll(poly, -1, axis=0) - poly
    turns = _cross2(edges, np.roll(edges, -1, axis=0))
    if np.any(turns < -1e-9):
        raise ValueError("polygon must be convex (non-convex fields are not supported)")
    winding = np.sum(np.arctan2(turns, np.sum(edges * np.roll(edges, -1, axis=0), axis=1)))
    if abs(winding - 2 * math.pi) > 1e-6:
        raise ValueError("polygon is self-intersecting")
    return poly


def _row_interval(poly: np.ndarray, d: np.ndarray, n: np.ndarray, c: float) -> tuple[float, float]:
    """Along-row extent [a0, a1] of the line n·p = c inside the convex polygon."""
    hits = []
    for p0, p1 in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        c0, c1 = p0 @ n - c, p1 @ n - c
        if c0 * c1 <= 0 and c0 != c1:
            hits.append((p0 + (p1 - p0) * c0 / (c0 - c1)) @ d)
        elif c0 == 0 and c1 == 0:
            hits += [p0 @ d, p1 @ d]
    return min(hits), max(hits)


def coverage_path(
    polygon: np.ndarray,
    working_width: float,
    *,
    row_angle: float = 0.0,
    turn_radius: float | None = None,
    min_radius: float,
    v_straight: float = 1.92,
    v_turn: float = 1.3,
    v_max: float = 2.0,
    Ts: float = 0.1,
) -> ReferencePath:
    """Parallel rows `working_width` apart covering a convex field, joined by headland turns.

    Rows run along `row_angle` (rad), alternate direction, start at the field's lowest row.
    A turn between rows w apart is a semicircle of radius w/2 (turn_radius = w/2) or, for a
    smaller radius, quarter circle + straight + quarter circle; it lies outside the field, after
    the longer of the two rows is extended so both ends line up. min_radius is the vehicle's
    feasible minimum (see min_turn_radius).
    """
    poly = validate_polygon(polygon)
    _check_positive("working_width", working_width)
    _check_positive("min_radius", min_radius)
    for name, v in (("v_straight", v_straight), ("v_turn", v_turn)):
        _check_positive(name, v)
        if v > v_max:
            raise ValueError(f"{name} = {v} m/s exceeds the vehicle's v_max = {v_max} m/s")
    radius = working_width / 2 if turn_radius is None else turn_radius
    _check_positive("turn_radius", radius)
    if radius < min_radius:
        raise ValueError(
            f"headland turn radius {radius:.3g} m is below the vehicle's feasible minimum "
            f"{min_radius:.3g} m; use a larger working width or turn radius"
        )
    if 2 * radius > working_width + 1e-9:
        raise ValueError(
            f"turn radius {radius:.3g} m needs rows at least {2 * radius:.3g} m apart, "
            f"got a working width of {working_width:.3g} m"
        )
    d, n = _e(row_angle), _e(row_angle + math.pi / 2)
    across = poly @ n
    lo, hi = float(across.min()), float(across.max())
    count = max(1, math.ceil((hi - lo) / working_width - 1e-9))  # rows to cover the width
    first = lo + (hi - lo - (count - 1) * working_width) / 2
    offsets = [first + i * working_width for i in range(count)]
    intervals = [_row_interval(poly, d, n, c) for c in offsets]
    return sample_path(_rows_and_turns(d, n, offsets, intervals, radius, v_straight, v_turn), Ts)


def rectangular_field(
    width: float, height: float, working_width: float, *, min_radius: float, **kwargs: float
) -> ReferencePath:
    """Rows along x covering [0, width] x [0, height]."""
    _check_positive("width", width)
    _check_positive("height", height)
    corners = np.array([[0.0, 0.0], [width, 0.0], [width, height], [0.0, height]])
    return coverage_path(corners, working_width, min_radius=min_radius, **kwargs)


def _rows_and_turns(
    d: np.ndarray,
    n: np.ndarray,
    offsets: list[float],
    intervals: list[tuple[float, float]],
    radius: float,
    v_straight: float,
    v_turn: float,
) -> list[Segment]:
    def at(a: float, c: float) -> np.ndarray:
        return a * d + c * n

    heading0 = math.atan2(d[1], d[0])
    segments: list[Segment] = []
    for i, (c, (a0, a1)) in enumerate(zip(offsets, intervals, strict=True)):
        forward = i % 2 == 0
        start, end = (a0, a1) if forward else (a1, a0)
        if i > 0:  # line this row's start up with the turn we came from
            start = segments[-1].point(np.array([segments[-1].length]))[0] @ d
        if i + 1 < len(offsets):
            nxt = intervals[i + 1]
            end = max(end, nxt[1]) if forward else min(end, nxt[0])
        if abs(end - start) > 1e-9:
            segments.append(Line(at(start, c), at(end, c), v_straight))
        if i + 1 < len(offsets):
            segments += _headland_turn(
                at(end, c),
                heading0 + (0 if forward else math.pi),
                offsets[i + 1] - c,
                radius,
                forward,
                v_turn,
                v_straight,
            )
    return segments


def _headland_turn(
    p: np.ndarray,
    heading: float,
    spacing: float,
    radius: float,
    left: bool,
    v_turn: float,
    v_straight: float,
) -> list[Segment]:
    """U-turn to the row `spacing` m to the side: semicircle, or quarter + straight + quarter."""
    side = 1.0 if left else -1.0
    normal = _e(heading + side * math.pi / 2)
    gap = spacing - 2 * radius
    first_centre = p + radius * normal
    start_angle = heading - side * math.pi / 2
    if gap <= 1e-9:
        return [Arc(first_centre, radius, start_angle, side * math.pi, v_turn)]
    q1 = Arc(first_centre, radius, start_angle, side * math.pi / 2, v_turn)
    mid0 = q1.point(np.array([q1.length]))[0]
    mid1 = mid0 + gap * normal
    across = Line(mid0, mid1, v_turn, label=TURN)
    q2 = Arc(first_centre + gap * normal, radius, heading, side * math.pi / 2, v_turn)
    del v_straight
    return [q1, across, q2]


def _check_positive(name: str, value: object) -> None:
    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if value <= 0:
        raise ValueError(f"{name} must be > 0, got {value}")


# named paths, for the command line and the config queryable; the "-realistic" ones drive the
# paper's field with a real tractor's sensors and actuators (sil.realism)
SCENARIOS = ("paper-field", "paper-field-realistic", "paper-field-realistic-no-hitch")


def scenario_reference(name: str, Ts: float) -> ReferencePath:
    if name in SCENARIOS:
        return paper_field(Ts=Ts)
    raise ValueError(f"unknown scenario {name!r}; known: {SCENARIOS}")
