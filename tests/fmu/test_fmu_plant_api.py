"""The Python API others code against: FmuPlant, fmu_path, and the `tractor-sil fmu` command."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from sil.cli import main
from sil.fmu_locator import fmu_path
from sil.fmu_plant import STATE_NAMES, FmuPlant


def test_state_order_outputs_and_initial_pose() -> None:
    initial = {"x_t": 1.0, "y_t": 2.0, "theta_r": 0.3, "gamma": 0.2, "beta": -0.1, "phi": 0.05}
    with FmuPlant(initial=initial) as plant:
        assert STATE_NAMES == ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")
        np.testing.assert_array_equal(plant.state(), list(initial.values()))
        out = plant.outputs()
        assert set(out) >= {"theta_t", "x_r", "y_r", "x_f", "y_f", "theta_f", "x_h", "y_h"}
        assert out["theta_t"] == pytest.approx(0.4)
        assert out["theta_f"] == pytest.approx(0.5)
        assert out["x_h"] == pytest.approx(1.0 + 1.3 * math.cos(0.4))
        assert plant.time == 0.0


def test_reset_restarts_with_a_new_pose_and_keeps_parameters() -> None:
    with FmuPlant(params={"d2": 2.0}) as plant:
        plant.set_inputs(1.0, 0.1, 0.0)
        for _ in range(10):
            plant.do_step(0.1)
        assert plant.time == pytest.approx(1.0)
        plant.reset(initial={"y_t": 5.0})
        assert plant.time == 0.0
        np.testing.assert_array_equal(plant.state(), [0, 5, 0, 0, 0, 0])
        assert plant.get(["d2", "v_f"]) == [2.0, 0.0]  # inputs back to 0 as well
        plant.do_step(1.0)
        np.testing.assert_array_equal(plant.state(), [0, 5, 0, 0, 0, 0])


def test_two_plants_are_independent() -> None:
    with FmuPlant() as a, FmuPlant(initial={"x_t": 10.0}) as b:
        a.set_inputs(1.0, 0.0, 0.0)
        a.do_step(1.0)
        b.do_step(1.0)
        assert a.state()[0] == pytest.approx(1.0)
        assert b.state()[0] == 10.0


def test_cli_fmu_path(capsys: pytest.CaptureFixture[str]) -> None:
    for version in (2, 3):
        assert main(["fmu", "path", "--fmi", str(version)]) == 0
        printed = Path(capsys.readouterr().out.strip())
        assert printed.is_absolute() and printed == fmu_path(version)


def test_cli_fmu_demo_writes_csv_and_png(tmp_path: Path) -> None:
    assert main(["fmu", "demo", "--out", str(tmp_path), "--duration", "30"]) == 0
    with (tmp_path / "fmu_demo.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 301
    assert float(rows[-1]["time"]) == pytest.approx(30.0)
    heading = float(rows[-1]["theta_r"])
    assert heading == pytest.approx(math.pi, abs=math.radians(10))  # it turned round
    assert (tmp_path / "fmu_demo.png").stat().st_size > 10_000
