"""Short closed loops through the plant FMU (first row end and first turn, ~34 s)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from controller.config import NmpcConfig
from controller.reference import paper_field
from sil.cli import main
from sil.closed_loop import metrics_for, run_closed_loop, start_state
from sil.fmu_plant import FmuPlant

STEPS = 340  # row 1 (20.8 s), the first turn (12.1 s) and the start of row 2
NAMES = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")


def _run(model: str, steps: int = STEPS) -> dict:
    config = NmpcConfig(model=model, reference="time")  # the paper's formulation and bands
    ref = paper_field()
    initial = dict(zip(NAMES, map(float, start_state(config, ref)), strict=True))
    with FmuPlant(initial=initial) as plant:
        log = run_closed_loop(config, ref, plant, steps=steps)
    return metrics_for(log, ref)


def test_trailer_aware_first_turn_within_the_papers_bands() -> None:
    m = _run("trailer")
    world = m["tracking"]["world"]
    assert m["steps"] == STEPS and m["timing"]["failures"] == 0
    assert world["ey_straight_mid_max"] < 0.01
    assert world["ey_turn_max"] < 0.12
    assert world["ex_max_settled"] < 0.16
    assert m["tracking"]["path"]["cross_track_turn_max"] < 0.12


@pytest.mark.slow  # ~45 s: CI runs it in its slow step
def test_tractor_only_trailer_cuts_the_turn_by_metres() -> None:
    m = _run("tractor")
    assert m["tracking"]["world"]["ey_turn_max"] > 2.0
    assert m["tracking"]["path"]["cross_track_turn_max"] > 0.3  # trailer off-tracks inside


def test_cli_writes_metrics_and_trajectory(tmp_path: Path) -> None:
    assert (
        main(
            [
                "closed-loop",
                "--scenario",
                "paper-field",
                "--controller",
                "trailer",
                "--solver",
                "baseline",
                "--steps",
                "15",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert set(metrics) == {"tracking", "timing", "steps", "exit"} and metrics["steps"] == 15
    assert metrics["exit"] == {"reason": "completed"}
    data = np.load(tmp_path / "trajectory.npz")
    assert data["state"].shape == (15, 6)
    assert (tmp_path / "trajectory.csv").read_text().count("\n") == 16
    assert json.loads((tmp_path / "run.json").read_text())["controller"] == "trailer"


def test_cli_rejects_bad_arguments(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["closed-loop", "--steps", "0", "--out", str(tmp_path)]) == 2
    assert main(["closed-loop", "--horizon", "0", "--out", str(tmp_path)]) == 2
    assert "N must be" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["closed-loop", "--controller", "bicycle", "--out", str(tmp_path)])


@pytest.mark.slow
def test_full_paper_field_trailer_aware() -> None:
    m = _run("trailer", steps=len(paper_field()) + 30)
    world = m["tracking"]["world"]
    assert world["ey_straight_mid_max"] < 0.01 and world["ey_turn_max"] < 0.12
    assert world["ex_max_settled"] < 0.16 and m["timing"]["failures"] == 0
