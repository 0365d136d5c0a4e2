"""Scenarios through the commands: a short run from a file, its scenario.toml repeating it, and
refused commands that write nothing."""

from __future__ import annotations

import json
import math
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scenario_files import write_toml

from sil.cli import main
from sil.fmu_check import FmuCheckError, check_plant_fmu
from sil.fmu_locator import fmu_path

SQUARE = [[0.0, -5.0], [40.0, -5.0], [40.0, 25.0], [0.0, 25.0]]


def _scenario(tmp_path: Path, **sections: dict) -> Path:
    data = {
        "name": "small",
        "field": {"polygon": SQUARE, "crs": "local"},
        "path": {"working_width": 10.0, "row_angle_deg": 0.0},
        **sections,
    }
    return write_toml(tmp_path, data, "small.toml")


def test_a_short_run_from_a_file_and_its_repeat(tmp_path: Path) -> None:
    source = _scenario(tmp_path, start={"offset_m": 0.2}, plant={"parameters": {"tau_gamma": 0.05}})
    first, again = tmp_path / "first", tmp_path / "again"
    args = ["run", "--steps", "15", "--no-progress"]
    assert main([*args, "--scenario", str(source), "--out", str(first)]) == 0
    written = first / "scenario.toml"
    assert written.is_file()
    assert main([*args, "--scenario", str(written), "--out", str(again)]) == 0
    assert (again / "scenario.toml").read_text() == written.read_text()
    a, b = np.load(first / "trajectory.npz"), np.load(again / "trajectory.npz")
    np.testing.assert_allclose(a["state"], b["state"], atol=1e-9)
    assert abs(a["state"][0, 1] - 0.2) < 1e-12  # the start offset, left of the first row
    run_info = json.loads((first / "run.json").read_text())["run"]
    assert run_info["scenario"] == str(source)


def test_closed_loop_takes_the_scenarios_controller_and_start(tmp_path: Path) -> None:
    source = _scenario(
        tmp_path,
        controller={"solver": "fast", "horizon": 30},
        start={"heading_deg": 5.0, "beta_deg": 2.0},
    )
    out = tmp_path / "cl"
    assert main(["closed-loop", "--scenario", str(source), "--steps", "10", "--out", str(out)]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["N"] == 30 and info["solver"] == "fast"
    state = np.load(out / "trajectory.npz")["state"]
    assert (
        abs(state[0, 2] - math.radians(5.0)) < 1e-9 and abs(state[0, 4] - math.radians(2.0)) < 1e-9
    )
    assert (out / "scenario.toml").is_file()


def _bad_fmu(tmp_path: Path) -> Path:
    path = tmp_path / "bad.fmu"
    xml = (
        '<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="m" guid="{1}">'
        '<CoSimulation modelIdentifier="m"/><ModelVariables>'
        '<ScalarVariable name="v_f" valueReference="1" causality="input" variability="continuous">'
        '<Real start="0"/></ScalarVariable></ModelVariables><ModelStructure/>'
        "</fmiModelDescription>"
    )
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", xml)
    return path


def test_the_plant_fmu_is_checked(tmp_path: Path) -> None:
    assert check_plant_fmu(fmu_path(2), ["tau_gamma", "d2"]) == fmu_path(2)
    with pytest.raises(FmuCheckError, match=r"FMI 3\.0"):
        check_plant_fmu(fmu_path(3))
    with pytest.raises(FmuCheckError, match=r"input omega1 is missing"):
        check_plant_fmu(_bad_fmu(tmp_path))
    with pytest.raises(FmuCheckError, match=r"parameter tau_x \(plant\.parameters\) is missing"):
        check_plant_fmu(fmu_path(2), ["tau_x"])
    (tmp_path / "text.fmu").write_text("hello")
    with pytest.raises(FmuCheckError, match="not a zip"):
        check_plant_fmu(tmp_path / "text.fmu")


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--scenario", "no-such-field"], "unknown scenario 'no-such-field'"),
        (["--scenario", "BAD"], "path.bogus: unknown key"),
        (["--scenario", "HOLE"], "hole 0 is not inside"),
        (["--fmu", "missing.fmu"], "missing.fmu not found"),
        (["--fmu", "FMI3"], "is FMI 3.0"),
        (["--fmu", "WRONG"], "input omega1 is missing"),
        (["--scenario", "PARAM"], "parameter tau_x (plant.parameters) is missing"),
        (["--can-interface", "socketcan", "--can-channel", "vcan-none0"], "socketcan"),
        (["--steps", "0"], "steps must be an integer >= 1, got 0"),
    ],
)
def test_a_refused_run_writes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys, extra: list[str], message: str
) -> None:
    bad = write_toml(tmp_path, {"name": "b", "path": {"file": "x.csv", "bogus": 1}}, "bad.toml")
    hole = write_toml(
        tmp_path,
        {
            "name": "h",
            "field": {"polygon": SQUARE, "holes": [[[90, 0], [95, 0], [95, 5]]], "crs": "local"},
            "path": {"working_width": 10.0},
        },
        "hole.toml",
    )
    param = _scenario(tmp_path, plant={"parameters": {"tau_x": 1.0}})
    names = {
        "BAD": bad,
        "HOLE": hole,
        "PARAM": param,
        "FMI3": fmu_path(3),
        "WRONG": _bad_fmu(tmp_path),
    }
    extra = [str(names.get(a, a)) for a in extra]
    monkeypatch.chdir(tmp_path)
    before = sorted(os.listdir(tmp_path))
    assert main(["run", "--no-progress", *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and "Traceback" not in err
    assert sorted(os.listdir(tmp_path)) == before  # no runs/ folder, no stray run.mcap
