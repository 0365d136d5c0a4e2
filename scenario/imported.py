"""An imported path (AB line, curve, a planner's route) resampled every Ts with heading and speed.

The polyline's discrete curvature at each inner vertex (turn angle over the mean length of the
two edges) is checked against the vehicle's feasible radius; a turn it cannot drive is an error
naming the distance along the path and the point. Between vertices the heading is interpolated,
so the sampled yaw is continuous; `segments` are the polyline's edges (for nearest-point metrics).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from controller.reference import STRAIGHT, TURN, Line, ReferencePath
from scenario.errors import ScenarioError

MAX_DURATION_S = 24 * 3600.0  # longer is a unit mistake, not a track
TURN_CURVATURE = 0.02  # 1/m: sharper than a 50 m radius counts as a turn in the metrics


def read_points(path: Path) -> tuple[np.ndarray, str]:
    """(M, 2 or 3) points and the file kind ('geojson' or 'csv')."""
    if not path.is_file():
        raise ScenarioError(f"path.file: file {path} not found")
    if path.suffix.lower() in (".geojson", ".json"):
        return _geojson_line(path), "geojson"
    if path.suffix.lower() == ".csv":
        return _csv_points(path), "csv"
    raise ScenarioError(f"path.file: {path.name} is neither .geojson/.json nor .csv")


def _geojson_line(path: Path) -> np.ndarray:
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ScenarioError(f"path.file: {path.name} is not valid JSON ({exc})") from exc
    if isinstance(data, dict) and data.get("type") == "FeatureCollection":
        features = data.get("features") or []
        data = features[0] if len(features) == 1 else None
    if isinstance(data, dict) and data.get("type") == "Feature":
        data = data.get("geometry")
    if not isinstance(data, dict) or data.get("type") != "LineString":
        raise ScenarioError(f"path.file: {path.name} must hold one GeoJSON LineString")
    try:
        return np.array([c[:2] for c in data["coordinates"]], dtype=float)
    except (KeyError, TypeError, ValueError) as exc:
        raise ScenarioError(f"path.file: {path.name}: bad LineString coordinates") from exc


def _csv_points(path: Path) -> np.ndarray:
    try:
        rows = list(csv.reader(path.read_text().splitlines()))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ScenarioError(f"path.file: {path.name} cannot be read as CSV ({exc})") from exc
    if rows and rows[0] and not _is_number(rows[0][0]):
        header = [h.strip() for h in rows.pop(0)]
        if header[:2] != ["x", "y"] or header[2:] not in ([], ["v"]):
            raise ScenarioError(
                f"path.file: {path.name}: header must be x,y or x,y,v, got {header}"
            )
    rows = [r for r in rows if r]
    widths = {len(r) for r in rows}
    if len(widths) != 1 or widths.pop() not in (2, 3):
        raise ScenarioError(f"path.file: {path.name}: every row needs 2 (x,y) or 3 (x,y,v) columns")
    try:
        return np.array(rows, dtype=float)
    except ValueError as exc:
        raise ScenarioError(f"path.file: {path.name}: {exc}") from exc


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def imported_reference(
    points: np.ndarray, Ts: float, v_default: float, v_max: float, min_radius: float
) -> ReferencePath:
    """Sample the polyline every Ts at its speeds; refuse points, speeds or turns it cannot use."""
    xy, speed = _clean(points, v_default, v_max)
    edges = np.diff(xy, axis=0)
    lengths = np.linalg.norm(edges, axis=1)
    heading = np.unwrap(np.arctan2(edges[:, 1], edges[:, 0]))
    s_vertex = np.concatenate([[0.0], np.cumsum(lengths)])
    _check_curvature(xy, heading, lengths, s_vertex, min_radius)
    # Time at each vertex from the edge speeds (mean of its two ends), then sample every Ts.
    edge_speed = (speed[:-1] + speed[1:]) / 2
    t_vertex = np.concatenate([[0.0], np.cumsum(lengths / edge_speed)])
    if t_vertex[-1] > MAX_DURATION_S:
        raise ScenarioError(
            f"path: the imported path takes {t_vertex[-1] / 3600:.0f} h at its speeds (more "
            "than 24 h): check its units and speeds"
        )
    t = np.arange(0.0, t_vertex[-1] + 1e-9, Ts)
    if t[-1] < t_vertex[-1] - 1e-9:
        t = np.append(t, t[-1] + Ts)
    s = np.interp(t, t_vertex, s_vertex)
    sample_xy = np.column_stack([np.interp(s, s_vertex, xy[:, i]) for i in (0, 1)])
    # Heading at vertices: mean of the adjacent edges (continuous yaw between them).
    vertex_heading = np.concatenate([[heading[0]], (heading[:-1] + heading[1:]) / 2, [heading[-1]]])
    yaw = np.interp(s, s_vertex, vertex_heading)
    curvature = np.gradient(yaw, s) if len(s) > 2 else np.zeros(len(s))
    labels = np.where(np.abs(np.nan_to_num(curvature)) > TURN_CURVATURE, TURN, STRAIGHT)
    index = np.clip(np.searchsorted(s_vertex, s, side="right") - 1, 0, len(lengths) - 1)
    segments = tuple(
        Line(xy[i], xy[i + 1], float(edge_speed[i]), label=STRAIGHT) for i in range(len(lengths))
    )
    return ReferencePath(
        Ts=Ts,
        segments=segments,
        t=np.arange(len(t)) * Ts,
        xy=sample_xy,
        yaw=yaw,
        speed=np.gradient(s, Ts) if len(s) > 1 else np.array([speed[0]]),
        s=s,
        labels=labels,
        segment_index=index,
    )


def _clean(points: np.ndarray, v_default: float, v_max: float) -> tuple[np.ndarray, np.ndarray]:
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] not in (2, 3) or len(points) < 2:
        raise ScenarioError("path: an imported path needs at least 2 points of x,y[,v]")
    if not np.all(np.isfinite(points)):
        i = int(np.argmax(~np.all(np.isfinite(points), axis=1)))
        raise ScenarioError(f"path: point {i} has a non-finite value {points[i].tolist()}")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1) > 1e-6])
    points = points[keep]  # repeated points carry no direction
    if len(points) < 2:
        raise ScenarioError("path: an imported path needs at least 2 distinct points")
    speed = points[:, 2] if points.shape[1] == 3 else np.full(len(points), v_default)
    bad = (speed <= 0) | (speed > v_max)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ScenarioError(
            f"path: speed {speed[i]} m/s at point {i} is outside (0, controller.v_max = {v_max}]"
        )
    return points[:, :2], speed


def _check_curvature(
    xy: np.ndarray, heading: np.ndarray, lengths: np.ndarray, s: np.ndarray, min_radius: float
) -> None:
    if len(lengths) < 2:
        return
    turn = np.abs(np.diff(heading))
    if np.any(turn > math.pi / 2):
        i = int(np.argmax(turn > math.pi / 2))
        raise ScenarioError(f"path: the path reverses at point {i + 1}; split it into passes")
    curvature = turn / ((lengths[:-1] + lengths[1:]) / 2)
    worst = int(np.argmax(curvature))
    if curvature[worst] > 1.0 / min_radius:
        x, y = xy[worst + 1]
        raise ScenarioError(
            f"infeasible turn on the imported path at s = {s[worst + 1]:.1f} m (x = {x:.2f}, "
            f"y = {y:.2f} m): radius {1 / curvature[worst]:.2f} m is below the vehicle's "
            f"feasible {min_radius:.2f} m"
        )
