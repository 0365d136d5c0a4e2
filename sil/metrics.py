"""Tracking and timing metrics over logged arrays (shared by the in-process and Zenoh/CAN loops).

World frame (the paper's): e_x, e_y = trailer position - time-indexed reference sample.
Path frame: cross-track (signed, left > 0) and along-track (arc length) error against the nearest
path point, found by following the trailer's own progress (ReferencePath.follow), so any lag is
measured, never clipped; `missed_m` is the path length the trailer never came within
`COVER_RADIUS` of, `completed` the covered fraction (over every logged sample, also after the
reference's time span). Cross-track counts from `joined_s`, the first time the trailer is within
COVER_RADIUS of the path (before it: an approach from an off-path start), as do the trailer's
speeds on straights and in turns (`speed_*_max`, by the nearest path part, from the logged
positions). Samples are split by the reference label (straight / turn); "mid-row" straight samples
are at least `settle_s` from any turn and from the path ends; "settled" excludes the first
`settle_s` and the final stop (the last `stop_s` of the reference and any time after it).
"""

from __future__ import annotations

import numpy as np
import shapely

from controller.reference import STRAIGHT, TURN, ReferencePath

COVER_RADIUS = 0.5  # m; a path point counts as covered once the trailer came this close
COVER_SPACING = 0.05  # m; path points checked for coverage

METRIC_KEYS = {
    "tracking": {
        "world": (
            "ey_straight_mid_max",
            "ey_straight_max",
            "ey_turn_max",
            "ex_max",
            "ex_max_settled",
        ),
        "path": (
            "cross_track_straight_mid_max",
            "cross_track_straight_max",
            "cross_track_turn_max",
            "along_track_max",
            "missed_m",
            "completed",
            "joined_s",
            "speed_straight_max",
            "speed_turn_max",
        ),
    },
    "timing": ("solve_ms", "failures"),
}


def _max_abs(values: np.ndarray) -> float | None:
    return float(np.max(np.abs(values))) if values.size else None


def errors(
    reference: ReferencePath,
    time: np.ndarray,
    trailer_xy: np.ndarray,
    lead_in: np.ndarray | None = None,
) -> dict:
    """Per-sample errors for every logged sample inside the reference's time span. After a
    lead-in (`lead_in`, see joined_index) the path-following search starts afresh where the
    lead-in ends (the path start), not where the vehicle first stood near the path."""
    time = np.asarray(time, dtype=float)
    xy = np.asarray(trailer_xy, dtype=float)
    if time.ndim != 1 or xy.shape != (len(time), 2):
        raise ValueError(f"need time (M,) and trailer_xy (M, 2), got {time.shape}, {xy.shape}")
    if not np.all(np.isfinite(time)) or not np.all(np.isfinite(xy)):
        raise ValueError("logged time / positions contain non-finite values")
    k = np.rint(time / reference.Ts).astype(int)
    inside = (k >= 0) & (k < len(reference))
    near_all = _follow(reference, xy, _lead_in_end(lead_in))
    near = {key: np.asarray(v)[inside] for key, v in near_all.items()}
    # the reference sample at the same path position (not time): mid-row by where, not when
    at = np.clip(np.searchsorted(reference.s, np.asarray(near_all["s"])), 0, len(reference) - 1)
    k, time, xy = k[inside], time[inside], xy[inside]
    world = xy - reference.xy[k]
    return {
        "cross_all": np.asarray(near_all["cross"]),
        "near_label_all": np.asarray(near_all["label"], dtype=str),
        "sample_at_all": at,
        "k": k,
        "time": time,
        "ex": world[:, 0],
        "ey": world[:, 1],
        "cross": near["cross"],
        "along": near["s"] - reference.s[k],
        "label": reference.labels[k],
        "near_label": near["label"],
    }


def _lead_in_end(lead_in: np.ndarray | None) -> int:
    """The first sample past the lead-in (0: none)."""
    if lead_in is None or not np.any(lead_in):
        return 0
    return int(np.flatnonzero(lead_in)[-1]) + 1


def _follow(reference: ReferencePath, xy: np.ndarray, after: int) -> dict:
    """ReferencePath.follow, restarted at sample `after` (the lead-in and the path apart)."""
    parts = [reference.follow(part) for part in (xy[:after], xy[after:]) if len(part)]
    if not parts:
        return {"s": xy[:, 0], "cross": xy[:, 0], "label": np.array([], dtype=str)}
    return {key: np.concatenate([part[key] for part in parts]) for key in ("s", "cross", "label")}


def joined_index(cross: np.ndarray, lead_in: np.ndarray | None = None) -> int:
    """First sample within COVER_RADIUS of its own progress point (len if never) and past the
    lead-in (`lead_in`: True while the controller drives its approach): before it, an approach
    from an off-path start - which may begin on the path start, facing away."""
    after = _lead_in_end(lead_in)
    hits = np.flatnonzero(np.abs(cross[after:]) <= COVER_RADIUS)
    return after + int(hits[0]) if hits.size else len(cross)


def coverage(reference: ReferencePath, trailer_xy: np.ndarray) -> tuple[float, float]:
    """(missed_m, completed): path length never within COVER_RADIUS of the driven track."""
    s, points = reference.points_every(COVER_SPACING)
    xy = np.asarray(trailer_xy, dtype=float)
    track = shapely.LineString(xy) if len(xy) > 1 else shapely.Point(xy[0])
    covered = shapely.distance(shapely.points(points), track) <= COVER_RADIUS
    ds = np.diff(s)
    missed = float(np.sum(ds * ~(covered[:-1] & covered[1:])))
    total = float(s[-1])
    return missed, 1.0 - missed / total


def mid_row_mask(reference: ReferencePath, settle_s: float) -> np.ndarray:
    """Straight reference samples at least settle_s from any turn sample and from the ends."""
    n = len(reference)
    idx = np.arange(n)
    boundaries = np.concatenate([np.flatnonzero(reference.labels == TURN), [0, n - 1]])
    distance = np.min(np.abs(idx[:, None] - boundaries[None, :]), axis=1) * reference.Ts
    return (reference.labels == STRAIGHT) & (distance >= settle_s - 1e-9)


def _speeds(time: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """The trailer's speed over each logged interval (m/s), credited to the interval's start."""
    dt = np.diff(np.asarray(time, dtype=float))
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    speed = np.divide(step, dt, out=np.zeros_like(step), where=dt > 0)
    return np.append(speed, 0.0) if len(xy) else np.zeros(0)


def tracking_metrics(
    reference: ReferencePath,
    time: np.ndarray,
    trailer_xy: np.ndarray,
    settle_s: float = 3.0,
    stop_s: float = 3.0,
    lead_in: np.ndarray | None = None,
) -> dict:
    e = errors(reference, time, trailer_xy, lead_in)
    xy = np.asarray(trailer_xy, dtype=float)
    missed, completed = coverage(reference, xy) if len(xy) else (float(reference.s[-1]), 0.0)
    straight, turn = e["label"] == STRAIGHT, e["label"] == TURN
    mid = mid_row_mask(reference, settle_s)[e["k"]]
    settled = (e["time"] >= settle_s - 1e-9) & (e["time"] <= reference.duration - stop_s + 1e-9)
    joined = joined_index(e["cross_all"], lead_in)
    on_path = np.arange(len(e["cross_all"])) >= joined  # cross-track once the path is reached
    mid_by_position = mid_row_mask(reference, settle_s)[e["sample_at_all"]] & on_path
    straight_near = (e["near_label_all"] == STRAIGHT) & on_path
    turn_near = (e["near_label_all"] == TURN) & on_path
    speed = _speeds(time, xy)
    return {
        "world": {
            "ey_straight_mid_max": _max_abs(e["ey"][mid]),
            "ey_straight_max": _max_abs(e["ey"][straight]),
            "ey_turn_max": _max_abs(e["ey"][turn]),
            "ex_max": _max_abs(e["ex"]),
            "ex_max_settled": _max_abs(e["ex"][settled]),
        },
        "path": {
            "cross_track_straight_mid_max": _max_abs(e["cross_all"][mid_by_position]),
            "cross_track_straight_max": _max_abs(e["cross_all"][straight_near]),
            "cross_track_turn_max": _max_abs(e["cross_all"][turn_near]),
            "along_track_max": _max_abs(e["along"]),
            "missed_m": missed,
            "completed": completed,
            "joined_s": float(np.asarray(time, dtype=float)[joined]) if joined < len(xy) else None,
            "speed_straight_max": _max_abs(speed[straight_near]),
            "speed_turn_max": _max_abs(speed[turn_near]),
        },
    }


def timing_metrics(solve_ms: np.ndarray, failures: int) -> dict:
    ms = np.asarray(solve_ms, dtype=float)
    ms = ms[np.isfinite(ms)]
    stats = (
        {q: float(np.percentile(ms, p)) for q, p in (("median", 50), ("p95", 95), ("p99", 99))}
        if ms.size
        else dict.fromkeys(("median", "p95", "p99"))
    )
    stats["max"] = float(ms.max()) if ms.size else None
    return {"solve_ms": stats, "failures": int(failures)}


def compute_metrics(
    reference: ReferencePath,
    time: np.ndarray,
    trailer_xy: np.ndarray,
    solve_ms: np.ndarray,
    failures: int,
    steps: int,
    settle_s: float = 3.0,
    stop_s: float = 3.0,
    lead_in: np.ndarray | None = None,
) -> dict:
    """The metrics.json document: tracking (m), timing (ms), failures and steps. `lead_in`
    (per sample, optional): the controller is driving its approach to the path start."""
    return {
        "tracking": tracking_metrics(reference, time, trailer_xy, settle_s, stop_s, lead_in),
        "timing": timing_metrics(solve_ms, failures),
        "steps": int(steps),
    }
