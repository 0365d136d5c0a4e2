"""The scenario schema: every refusal names the key path, the value and what was expected."""

from __future__ import annotations

from pathlib import Path

import pytest
from scenario_files import write_toml

from scenario import Scenario, ScenarioError

SQUARE = [[0.0, 0.0], [40.0, 0.0], [40.0, 40.0], [0.0, 40.0]]


def _base() -> dict:
    return {
        "name": "t",
        "field": {"polygon": SQUARE, "crs": "local"},
        "path": {"working_width": 10.0},
    }


def _refused(tmp_path: Path, data: dict) -> str:
    with pytest.raises(ScenarioError) as err:
        Scenario.from_file(write_toml(tmp_path, data))
    message = str(err.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (lambda d: d["path"].update(bogus=1), "path.bogus: unknown key"),
        (lambda d: d.update(extra={"a": 1}), "extra: unknown key"),
        (lambda d: d["path"].update(working_width="10"), "path.working_width = '10'"),
        (lambda d: d["path"].update(working_width=-1.0), "path.working_width = -1.0"),
        (lambda d: d["path"].update(working_width=True), "path.working_width = True"),
        (lambda d: d["path"].update(turn="zigzag"), "path.turn = 'zigzag'"),
        (lambda d: d["path"].update(v_straight=float("nan")), "path.v_straight = nan"),
        (lambda d: d["controller"].update(horizon=2.5), "controller.horizon = 2.5"),
        (lambda d: d["plant"].update(parameters={"d2": "x"}), "plant.parameters.d2 = 'x'"),
        (lambda d: d["plant"].update(latency_s=float("inf")), "plant.latency_s = inf"),
        (lambda d: d["obstacles"][0].pop("radius"), "obstacles.0.radius: required key missing"),
        (lambda d: d["start"].update(heading_deg=120.0), "start.heading_deg = 120.0"),
        (lambda d: d["events"].append({"at_s": -1.0, "stop_for_s": 2.0}), "events.0.at_s = -1.0"),
        (lambda d: d["path"].update(v_turn=2.5), "path.v_turn = 2.5 m/s exceeds controller.v_max"),
        (lambda d: d["path"].pop("working_width"), "path.working_width is required"),
        (lambda d: d["path"].update(file="x.csv"), "either [field]"),
        (lambda d: d["field"].update(boundary="f.geojson"), "exactly one of field.boundary"),
        (lambda d: d.pop("name"), "name: required key missing"),
    ],
)
def test_schema_errors_name_the_key(tmp_path: Path, change, expected: str) -> None:
    data = _base() | {"controller": {}, "plant": {}, "start": {}, "events": []}
    data["obstacles"] = [{"x": 1.0, "y": 2.0, "radius": 0.5}]
    change(data)
    assert expected in _refused(tmp_path, data)


def test_a_cross_section_error_does_not_echo_the_whole_file(tmp_path: Path) -> None:
    data = _base()
    data["path"]["v_straight"] = 5.0
    message = _refused(tmp_path, data)
    assert message == "s.toml: path.v_straight = 5.0 m/s exceeds controller.v_max = 2.0 m/s"


def test_an_obstacle_over_the_path_start_is_refused(tmp_path: Path) -> None:
    data = _base() | {"obstacles": [{"x": 30.0, "y": 30.0, "radius": 1.0}]}
    assert Scenario.from_file(write_toml(tmp_path, data)).spec.obstacles  # elsewhere: fine
    start = Scenario.from_file(write_toml(tmp_path, _base())).reference(0.1).xy[0]
    data["obstacles"].append({"x": float(start[0]) + 0.5, "y": float(start[1]), "radius": 0.6})
    assert "obstacles.1 (x = " in _refused(tmp_path, data)
    assert "covers the path's start" in _refused(tmp_path, data)


def test_malformed_toml_and_missing_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[path\n')
    with pytest.raises(ScenarioError, match=r"bad\.toml: malformed TOML .*line 2"):
        Scenario.from_file(bad)
    with pytest.raises(ScenarioError, match="not found"):
        Scenario.from_file(tmp_path / "missing.toml")
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ScenarioError, match=r"bin\.toml"):
        Scenario.from_file(binary)


def test_defaults_are_written_out(tmp_path: Path) -> None:
    scenario = Scenario.from_file(write_toml(tmp_path, _base()))
    resolved = scenario.resolved()
    assert resolved["controller"] == {
        "model": "trailer",
        "solver": "fast",
        "horizon": 60,
        "reference": "path",  # a user scenario gets the path formulation
        "v_max": 2.0,
    }
    assert resolved["plant"] == {"parameters": {}, "variables": {}, "latency_s": 0.0}
    assert resolved["start"] == {"offset_m": 0.0, "heading_deg": 0.0, "beta_deg": 0.0}
    assert resolved["path"]["turn"] == "auto" and resolved["path"]["v_straight"] == 1.92
