"""Field outlines from GeoJSON (Polygon/MultiPolygon) or KML (outer and inner boundaries), checked
with shapely: valid, simple, holes inside the outline."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from shapely.geometry import MultiPolygon, Polygon, shape
from shapely.validation import explain_validity

from scenario.errors import ScenarioError

Rings = list[np.ndarray]  # outline first, then holes


def read_rings(path: Path) -> tuple[Rings, str]:
    """The rings of the one polygon in the file, and the file's own CRS ('wgs84' for KML)."""
    if not path.is_file():
        raise ScenarioError(f"field.boundary: file {path} not found")
    suffix = path.suffix.lower()
    if suffix in (".geojson", ".json"):
        return _geojson_rings(path), "geojson"
    if suffix == ".kml":
        return _kml_rings(path), "wgs84"
    raise ScenarioError(f"field.boundary: {path.name} is neither .geojson/.json nor .kml")


def field_polygon(rings: Rings, where: str) -> Polygon:
    """A valid polygon with holes, or a one-line error naming the fault."""
    if len(rings[0]) < 3:
        raise ScenarioError(f"{where}: the outline needs at least 3 points")
    for i, ring in enumerate(rings):
        if not np.all(np.isfinite(ring)):
            raise ScenarioError(f"{where}: ring {i} has a non-finite coordinate")
    outline = Polygon(rings[0])
    if not outline.is_valid:
        raise ScenarioError(
            f"{where}: the outline is not a simple polygon ({explain_validity(outline)})"
        )
    if outline.area <= 0:
        raise ScenarioError(f"{where}: the outline has zero area")
    holes = []
    for i, ring in enumerate(rings[1:]):
        hole = Polygon(ring)
        if len(ring) < 3 or not hole.is_valid or hole.area <= 0:
            raise ScenarioError(f"{where}: hole {i} is not a simple polygon with area")
        if not outline.contains(hole):
            raise ScenarioError(f"{where}: hole {i} is not inside the field outline")
        holes.append(hole)
    for i, a in enumerate(holes):
        for j in range(i):
            if a.intersects(holes[j]):
                raise ScenarioError(f"{where}: holes {j} and {i} overlap")
    field = Polygon(rings[0], [np.asarray(h.exterior.coords) for h in holes])
    if not field.is_valid:  # e.g. a hole touching the outline along an edge
        raise ScenarioError(f"{where}: {explain_validity(field)}")
    return field


def _geojson_rings(path: Path) -> Rings:
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ScenarioError(f"field.boundary: {path.name} is not valid JSON ({exc})") from exc
    geometry = _first_geometry(data, path.name)
    try:
        geom = shape(geometry)
    except Exception as exc:  # shapely raises several types for a bad geometry object
        raise ScenarioError(f"field.boundary: {path.name}: bad geometry ({exc})") from exc
    if isinstance(geom, MultiPolygon):
        if len(geom.geoms) != 1:
            raise ScenarioError(
                f"field.boundary: {path.name} holds a MultiPolygon of {len(geom.geoms)} parts; "
                "give one field per scenario"
            )
        geom = geom.geoms[0]
    if not isinstance(geom, Polygon):
        raise ScenarioError(
            f"field.boundary: {path.name} holds a {geom.geom_type}, expected a Polygon or MultiPolygon"
        )
    return [np.asarray(geom.exterior.coords)[:, :2]] + [
        np.asarray(r.coords)[:, :2] for r in geom.interiors
    ]


def _first_geometry(data: object, name: str) -> dict:
    if not isinstance(data, dict) or "type" not in data:
        raise ScenarioError(f"field.boundary: {name} is not a GeoJSON object")
    if data["type"] == "FeatureCollection":
        features = data.get("features") or []
        if len(features) != 1:
            raise ScenarioError(
                f"field.boundary: {name} has {len(features)} features; expected exactly one"
            )
        data = features[0]
    if data.get("type") == "Feature":
        data = data.get("geometry") or {}
    if not isinstance(data, dict) or "coordinates" not in data:
        raise ScenarioError(f"field.boundary: {name} has no geometry coordinates")
    return data


def _kml_rings(path: Path) -> Rings:
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ScenarioError(f"field.boundary: {path.name} is not valid KML/XML ({exc})") from exc
    polygons = [e for e in root.iter() if _tag(e) == "Polygon"]
    if len(polygons) != 1:
        raise ScenarioError(
            f"field.boundary: {path.name} has {len(polygons)} <Polygon> elements; expected one"
        )
    rings: Rings = []
    for kind in ("outerBoundaryIs", "innerBoundaryIs"):
        for boundary in (e for e in polygons[0] if _tag(e) == kind):
            text = next((e.text for e in boundary.iter() if _tag(e) == "coordinates"), None)
            rings.append(_kml_coordinates(text, path.name))
    if not rings or len([e for e in polygons[0] if _tag(e) == "outerBoundaryIs"]) != 1:
        raise ScenarioError(f"field.boundary: {path.name}: the Polygon needs one outerBoundaryIs")
    return rings


def _kml_coordinates(text: str | None, name: str) -> np.ndarray:
    try:
        points = [tuple(map(float, t.split(",")[:2])) for t in (text or "").split()]
    except ValueError as exc:
        raise ScenarioError(f"field.boundary: {name}: bad KML coordinates ({exc})") from exc
    if len(points) < 3 or any(len(p) != 2 for p in points):
        raise ScenarioError(f"field.boundary: {name}: a KML ring needs at least 3 lon,lat points")
    return np.array(points)


def _tag(element: ET.Element) -> str:
    return element.tag.rsplit("}", 1)[-1]
