"""Field geometry: holes and concave edges split rows, the route joins every piece with feasible,
clear turns; WGS84 fields project to metres and back; bad outlines are named."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scenario_files import field_scenario, load, write_toml
from shapely.geometry import LineString, Point, Polygon

from controller.model import VehicleParams
from controller.reference import STRAIGHT, TURN
from scenario import ScenarioError
from scenario.projection import LocalFrame, frame_for
from scenario.turns import min_turn_radius

R_MIN = min_turn_radius(VehicleParams(), math.radians(60), math.radians(60))
RECT = [[0.0, 0.0], [80.0, 0.0], [80.0, 50.0], [0.0, 50.0]]
POND = [[30.0, 18.0], [46.0, 18.0], [46.0, 32.0], [30.0, 32.0]]


def _route_is_drivable(scenario) -> None:
    ref = scenario.reference(0.1)
    assert np.max(np.linalg.norm(np.diff(ref.xy, axis=0), axis=1)) <= 1.92 * 0.1 + 1e-3
    assert np.max(np.abs(np.diff(ref.yaw))) < 0.1  # continuous heading, no kinks
    radii = [s.radius for s in ref.segments if hasattr(s, "radius")]
    assert min(radii) >= R_MIN - 1e-9


def _covered(scenario) -> None:
    """Every row piece is driven along its whole length, and turns never enter a hole."""
    ref = scenario.reference(0.1)
    rows = LineString(ref.xy[ref.labels == STRAIGHT]).buffer(0.05)
    for piece in scenario.coverage.pieces:
        a, c = (piece.a0 + piece.a1) / 2, piece.offset
        d = np.array([math.cos(scenario.coverage.row_angle), math.sin(scenario.coverage.row_angle)])
        mid = a * d + c * np.array([-d[1], d[0]])
        assert rows.contains(Point(mid)), piece
    for hole in scenario.field.interiors:
        assert not LineString(ref.xy).intersects(Polygon(hole).buffer(-1e-6))


def test_a_hole_splits_rows_and_the_route_joins_the_pieces(tmp_path: Path) -> None:
    data = {
        "name": "pond",
        "field": {"polygon": RECT, "holes": [POND], "crs": "local", "headland_width": 6.0},
        "path": {"working_width": 10.0, "row_angle_deg": 0.0},
    }
    scenario = load(write_toml(tmp_path, data))
    pieces = scenario.coverage.pieces
    rows = {p.row for p in pieces}
    split = [r for r in rows if sum(p.row == r for p in pieces) == 2]
    assert split, "the pond must split at least one row in two"
    # The pond, grown by the headland, is not worked.
    grown = Polygon(POND).buffer(6.0 - 1e-6)
    ref = scenario.reference(0.1)
    assert not np.any([grown.contains(Point(p)) for p in ref.xy[ref.labels == STRAIGHT]])
    _covered(scenario)
    _route_is_drivable(scenario)


def test_a_non_convex_field_splits_rows_at_its_notch(tmp_path: Path) -> None:
    u_shape = [[0, 0], [60, 0], [60, 50], [40, 50], [40, 20], [20, 20], [20, 50], [0, 50]]
    path = write_toml(
        tmp_path,
        {
            "name": "u",
            "field": {"polygon": u_shape, "crs": "local", "headland_width": 6.0},
            "path": {"working_width": 8.0, "row_angle_deg": 0.0},
        },
    )
    scenario = load(path)
    upper = [p for p in scenario.coverage.pieces if p.offset > 20 + 6]
    assert upper and all(p.a1 <= 20 - 6 + 1e-6 or p.a0 >= 40 + 6 - 1e-6 for p in upper)
    assert len({p.a0 > 30 for p in upper}) == 2  # both arms of the U are worked
    _covered(scenario)
    _route_is_drivable(scenario)


def test_auto_row_angle_follows_the_long_edge(tmp_path: Path) -> None:
    a = math.radians(30)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    long_thin = (np.array([[0, 0], [120, 0], [120, 30], [0, 30]], float) @ rot.T).tolist()
    scenario = load(field_scenario(tmp_path, long_thin))
    assert math.isclose(scenario.coverage.row_angle, a, abs_tol=1e-6)
    assert len(scenario.coverage.pieces) == 3


def test_narrow_rows_get_bulb_turns_and_semicircles_are_refused(tmp_path: Path) -> None:
    width = 0.6 * 2 * R_MIN  # rows narrower than two minimum radii
    square = [[0.0, 0.0], [60.0, 0.0], [60.0, 30.0], [0.0, 30.0]]
    data = {
        "name": "narrow",
        "field": {"polygon": square, "crs": "local", "headland_width": 10.0},
        "path": {"working_width": width, "row_angle_deg": 0.0, "turn": "bulb"},
    }
    scenario = load(write_toml(tmp_path, data))
    ref = scenario.reference(0.1)
    turns = [s for s in ref.segments if s.label == TURN]
    assert all(abs(getattr(s, "radius", R_MIN) - R_MIN) < 1e-9 for s in turns)
    # A bulb turns by more than a half circle in total (out, round, back in).
    sweeps = [abs(s.sweep) for s in ref.segments if hasattr(s, "sweep")]
    assert sum(sweeps) > (len(scenario.coverage.pieces) - 1) * math.pi * 1.5
    _covered(scenario)
    _route_is_drivable(scenario)
    data["path"]["turn"] = "semicircle"
    with pytest.raises(ScenarioError, match=r"infeasible turn: path.turn = 'semicircle'"):
        load(write_toml(tmp_path, data))
    data["path"].update(turn="skip")
    skip = load(write_toml(tmp_path, data))
    _covered(skip)
    _route_is_drivable(skip)


def test_turn_radius_below_the_feasible_minimum_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"path\.turn_radius = 1 m is below"):
        load(field_scenario(tmp_path, RECT, turn_radius=1.0))


@pytest.mark.parametrize(
    ("polygon", "holes", "message"),
    [
        ([[0, 0], [10, 10], [10, 0], [0, 10]], [], "not a simple polygon"),
        ([[0, 0], [1, 0]], [], "at least 3 points"),
        (RECT, [[[100, 100], [110, 100], [110, 110]]], "hole 0 is not inside"),
        (RECT, [POND, POND], "holes 0 and 1 overlap"),
        ([[0, 0], [5, 0], [5, 4], [0, 4]], [], "smaller than its headland"),
    ],
)
def test_bad_outlines_are_named(tmp_path: Path, polygon, holes, message: str) -> None:
    data = {
        "name": "bad",
        "field": {"polygon": polygon, "holes": holes, "crs": "local", "headland_width": 3.0},
        "path": {"working_width": 10.0},
    }
    with pytest.raises(ScenarioError, match=message):
        load(write_toml(tmp_path, data))


def test_a_field_smaller_than_one_row(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="smaller than one row"):
        load(field_scenario(tmp_path, [[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]]))


def test_wgs84_projection_round_trip_and_scale() -> None:
    lonlat = np.array([[10.0, 52.0], [10.001, 52.0], [10.001, 52.001], [10.0, 52.001]])
    frame = frame_for(lonlat)
    xy = frame.to_local(lonlat)
    np.testing.assert_allclose(frame.to_wgs84(xy), lonlat, atol=1e-10)
    # 0.001 deg of latitude is about 111.3 m; of longitude at 52 deg N about 68.7 m.
    assert abs(np.linalg.norm(xy[3] - xy[0]) - 111.26) < 0.1
    assert abs(np.linalg.norm(xy[1] - xy[0]) - 68.62) < 0.1
    with pytest.raises(ScenarioError, match="not WGS84 lon/lat"):
        LocalFrame(0, 0).to_local(np.array([[500.0, 20.0]]))


def test_geojson_and_kml_boundaries_give_the_same_field(tmp_path: Path) -> None:
    outer = [[10.0, 52.0], [10.001, 52.0], [10.001, 52.0006], [10.0, 52.0006], [10.0, 52.0]]
    hole = [[10.0004, 52.0002], [10.0006, 52.0002], [10.0006, 52.0004], [10.0004, 52.0004]]
    hole.append(hole[0])
    (tmp_path / "f.geojson").write_text(
        json.dumps({"type": "Polygon", "coordinates": [outer, hole]})
    )
    ring = " ".join(f"{x},{y},0" for x, y in outer)
    inner = " ".join(f"{x},{y}" for x, y in hole)
    (tmp_path / "f.kml").write_text(
        '<kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><Polygon>'
        f"<outerBoundaryIs><LinearRing><coordinates>{ring}</coordinates></LinearRing>"
        f"</outerBoundaryIs><innerBoundaryIs><LinearRing><coordinates>{inner}</coordinates>"
        "</LinearRing></innerBoundaryIs></Polygon></Placemark></kml>"
    )
    fields = []
    for name in ("f.geojson", "f.kml"):
        data = {
            "name": "w",
            "field": {"boundary": name, "headland_width": 6.0},
            "path": {"working_width": 8.0},
        }
        scenario = load(write_toml(tmp_path, data, name=f"{name}.toml"))
        assert scenario.spec.field.crs == "local" and len(scenario.field.interiors) == 1
        fields.append(scenario.field)
    assert fields[0].equals_exact(fields[1], 1e-9)
    assert abs(fields[0].area - (68.62 * 66.76 - 13.72 * 22.25)) < 5.0


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("a.geojson", "{not json", "not valid JSON"),
        ("b.geojson", '{"type": "Point", "coordinates": [10, 52]}', "holds a Point"),
        (
            "c.geojson",
            json.dumps(
                {
                    "type": "MultiPolygon",
                    "coordinates": [
                        [[[10, 52], [10.001, 52], [10.001, 52.001], [10, 52]]],
                        [[[11, 52], [11.001, 52], [11.001, 52.001], [11, 52]]],
                    ],
                }
            ),
            "MultiPolygon of 2 parts",
        ),
        ("d.kml", "<kml><Placemark></Placemark>", "not valid KML"),
        ("e.kml", "<kml><Placemark/></kml>", "0 <Polygon> elements"),
        ("f.shp", "", "neither .geojson"),
    ],
)
def test_malformed_boundaries_are_named(tmp_path: Path, name: str, text: str, message: str) -> None:
    (tmp_path / name).write_text(text)
    data = {"name": "w", "field": {"boundary": name}, "path": {"working_width": 8.0}}
    with pytest.raises(ScenarioError, match=message):
        load(write_toml(tmp_path, data))


def test_imported_path_is_resampled_at_ts_with_heading_and_speed(tmp_path: Path) -> None:
    arc = [(30 * math.sin(t), 30 * (1 - math.cos(t))) for t in np.linspace(0, math.pi / 2, 60)]
    lines = ["x,y,v"] + [f"{x},{y},{1.5}" for x, y in [(-20.0, 0.0), *arc]]
    (tmp_path / "track.csv").write_text("\n".join(lines) + "\n")
    data = {"name": "track", "path": {"file": "track.csv"}}
    scenario = load(write_toml(tmp_path, data))
    ref = scenario.reference(0.1)
    step = np.linalg.norm(np.diff(ref.xy, axis=0), axis=1)
    np.testing.assert_allclose(step[:-1], 0.15, atol=2e-3)  # 1.5 m/s * Ts
    assert abs(ref.yaw[0]) < 1e-9 and abs(ref.yaw[-1] - math.pi / 2) < 0.03
    assert abs(ref.s[-1] - (20 + 30 * math.pi / 2)) < 0.05
    assert set(ref.labels) == {STRAIGHT, TURN}


def test_an_imported_turn_tighter_than_feasible_is_named(tmp_path: Path) -> None:
    corner = "0,0\n10,0\n10.5,0.2\n10.7,1.0\n10.7,10\n"
    (tmp_path / "corner.csv").write_text(corner)
    data = {"name": "corner", "path": {"file": "corner.csv", "crs": "local"}}
    with pytest.raises(ScenarioError, match=r"infeasible turn .* at s = 10\.\d m \(x = 10\.50"):
        load(write_toml(tmp_path, data))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("x,y\n0,0\n", "at least 2"),
        ("x,y\n0,0\n1,nan\n", "non-finite"),
        ("x,y,v\n0,0,1\n1,0,3\n", "outside \\(0, controller.v_max"),
        ("a,b\n0,0\n1,0\n", "header must be x,y"),
        ("0,0\n1,0,1\n", "every row needs 2"),
        ("0,0\n1,0\n0.5,0\n", "reverses"),
    ],
)
def test_bad_imported_paths(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "p.csv").write_text(text)
    with pytest.raises(ScenarioError, match=message):
        load(write_toml(tmp_path, {"name": "p", "path": {"file": "p.csv"}}))


def test_unit_mistakes_are_refused_not_hung_on(tmp_path: Path) -> None:
    ten_metres = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]
    with pytest.raises(ScenarioError, match=r"rows of path\.working_width = 0\.001 m exceed"):
        load(field_scenario(tmp_path, ten_metres, working_width=0.001))
    metres_read_as_degrees = {
        "name": "m",
        "field": {"polygon": [[0.0, 0.0], [80.0, 0.0], [80.0, 50.0]], "crs": "wgs84"},
        "path": {"working_width": 6.0},
    }
    with pytest.raises(ScenarioError, match=r"set field\.crs = 'local'"):
        load(write_toml(tmp_path, metres_read_as_degrees))
    with pytest.raises(ScenarioError, match="more than 24 h"):
        load(field_scenario(tmp_path, RECT, v_straight=1e-5, v_turn=1e-5))
