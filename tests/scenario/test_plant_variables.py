"""A user's plant FMU that names its variables its own way: `[plant] variables` maps the
project's names to the FMU's, checked against its modelDescription.xml before anything runs."""

from __future__ import annotations

import json
import os
import tomllib
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scenario_files import write_toml

from sil.cli import main
from sil.fmu_check import FmuCheckError, check_plant_fmu
from sil.fmu_locator import fmu_path
from sil.fmu_plant import FmuPlant
from sil.fmu_variables import VariableNames

# another tool's names for an input, two states, a length and a start-pose parameter
RENAMED = {
    "v_f": "speed_cmd",
    "gamma": "artic_angle",
    "x_t": "trailer.x",
    "d2": "hitch_to_axle",
    "x_t0": "trailer.x_start",
}
SQUARE = [[0.0, -5.0], [40.0, -5.0], [40.0, 25.0], [0.0, 25.0]]


def renamed_fmu(folder: Path, renames: dict[str, str] = RENAMED) -> Path:
    """The project's FMU (same binary) with a modelDescription.xml that names the variables
    like another exporter: a real FMU whose names differ, value references unchanged."""
    source, target = fmu_path(2), folder / "other_tool.fmu"
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                for var in root.iter("ScalarVariable"):
                    var.set("name", renames.get(var.get("name"), var.get("name")))
                data = ET.tostring(root, xml_declaration=True, encoding="UTF-8")
            zout.writestr(item, data)
    return target


def _scenario(folder: Path, plant: dict) -> Path:
    data = {
        "name": "other-plant",
        "field": {"polygon": SQUARE, "crs": "local"},
        "path": {"working_width": 10.0, "row_angle_deg": 0.0},
        "controller": {"solver": "fast", "horizon": 30},
        "plant": plant,
    }
    return write_toml(folder, data, "other.toml")


def _steps(plant: FmuPlant, n: int) -> np.ndarray:
    states = []
    for k in range(n):
        plant.set_inputs(1.5, 0.05 * np.sin(0.3 * k), -0.04)
        plant.do_step(0.1)
        states.append(plant.state())
    return np.array(states)


def test_a_renamed_fmu_steps_exactly_like_the_original_through_the_mapping(
    tmp_path: Path,
) -> None:
    other = renamed_fmu(tmp_path)
    params, initial = {"d2": 1.6, "tau_gamma": 0.1}, {"x_t": 3.0, "y_t": -1.0, "gamma": 0.1}
    with FmuPlant(None, params=params, initial=initial) as ours:
        expected = _steps(ours, 25)
    names = VariableNames(RENAMED)
    with FmuPlant(other, params=params, initial=initial, names=names) as theirs:
        got = _steps(theirs, 25)
        assert theirs.get(["d2"]) == [1.6]  # set under the FMU's name hitch_to_axle
        assert "gamma" in theirs.outputs() and "artic_angle" not in theirs.outputs()
    np.testing.assert_array_equal(got, expected)
    assert abs(got[0, 0] - 3.0) < 0.5  # the start pose went through trailer.x_start


def test_each_missing_or_wrong_name_is_one_line_naming_it(tmp_path: Path) -> None:
    other = renamed_fmu(tmp_path)
    assert check_plant_fmu(other, ["d2"], VariableNames(RENAMED)) == other.resolve()
    with pytest.raises(FmuCheckError, match=r"input v_f is missing; map it: \[plant\] variables"):
        check_plant_fmu(other)
    partial = {k: v for k, v in RENAMED.items() if k != "gamma"}
    with pytest.raises(FmuCheckError, match=r"output gamma is missing"):
        check_plant_fmu(other, (), VariableNames(partial))
    wrong = {**RENAMED, "gamma": "articulation"}
    with pytest.raises(FmuCheckError, match=r"plant\.variables\.gamma = 'articulation' is not"):
        check_plant_fmu(other, (), VariableNames(wrong))
    crossed = {**RENAMED, "gamma": "speed_cmd", "v_f": "artic_angle"}
    with pytest.raises(FmuCheckError, match=r"input v_f \(mapped to 'artic_angle'\) has causality"):
        check_plant_fmu(other, (), VariableNames(crossed))
    partial = {k: v for k, v in RENAMED.items() if k != "d2"}
    with pytest.raises(FmuCheckError, match=r"parameter d2 \(plant\.parameters\) is missing"):
        check_plant_fmu(other, ["d2"], VariableNames(partial))
    with pytest.raises(ValueError, match=r"'gama' is not a plant variable"):
        VariableNames({"gama": "artic_angle"})
    with pytest.raises(ValueError, match=r"'artic_angle' is the target of two variables"):
        VariableNames({"gamma": "artic_angle", "beta": "artic_angle"})


def test_closed_loop_and_run_through_the_users_fmu(tmp_path: Path) -> None:
    renamed_fmu(tmp_path)
    plant = {"fmu": "other_tool.fmu", "variables": RENAMED, "parameters": {"d2": 1.4}}
    theirs = _scenario(tmp_path, plant)
    ours = write_toml(
        tmp_path,
        {**_toml_dict(theirs), "plant": {"parameters": {"d2": 1.4}}},
        "ours.toml",
    )
    args = ["closed-loop", "--steps", "15", "--out"]
    assert main([*args, str(tmp_path / "a"), "--scenario", str(theirs)]) == 0
    assert main([*args, str(tmp_path / "b"), "--scenario", str(ours)]) == 0
    a, b = np.load(tmp_path / "a" / "trajectory.npz"), np.load(tmp_path / "b" / "trajectory.npz")
    np.testing.assert_array_equal(a["state"], b["state"])
    out = tmp_path / "run"
    run = ["run", "--steps", "10", "--no-progress", "--scenario", str(theirs), "--out", str(out)]
    assert main(run) == 0  # 0: the run completed
    assert json.loads((out / "run.json").read_text())["run"]["scenario"] == str(theirs)
    assert "artic_angle" in (out / "scenario.toml").read_text()  # the repeat keeps the mapping


def _toml_dict(path: Path) -> dict:
    return tomllib.loads(path.read_text())


@pytest.mark.parametrize("command", ["run", "closed-loop", "scenario-check"])
def test_a_wrong_mapping_is_refused_in_one_line_and_writes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys, command: str
) -> None:
    renamed_fmu(tmp_path)
    wrong = {**RENAMED, "gamma": "articulation"}
    source = _scenario(tmp_path, {"fmu": "other_tool.fmu", "variables": wrong})
    monkeypatch.chdir(tmp_path)
    before = sorted(os.listdir(tmp_path))
    if command == "scenario-check":
        argv = ["scenario", "check", str(source)]
    else:
        argv = [command, "--steps", "5", "--scenario", str(source), "--out", "out"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "plant.variables.gamma = 'articulation'" in err
    assert sorted(os.listdir(tmp_path)) == before


def test_the_mapping_keys_are_validated_by_the_scenario_schema(tmp_path: Path) -> None:
    from scenario import ScenarioError, load_scenario

    source = _scenario(tmp_path, {"variables": {"gamma": ""}})
    with pytest.raises(ScenarioError, match=r"plant\.variables\.gamma = ''"):
        load_scenario(source)
