"""A pole on the row through the whole chain (`tractor-sil run`: FMU, Zenoh, NMPC, CAN) with the
fast solver, the scenario's default: the short version of the pole-field built-in."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scenario_files import write_toml

from sil.cli import main

POLE = (12.0, 0.6, 0.8)  # x, y, radius: 0.6 m off the row, so the row runs through it


def test_run_goes_round_a_pole_on_the_row_and_back(tmp_path: Path) -> None:
    x, y, radius = POLE
    source = write_toml(
        tmp_path,
        {
            "name": "pole-line",
            "path": {"points": [[0.0, 0.0], [30.0, 0.0]], "v_straight": 1.92},
            "obstacles": [{"x": x, "y": y, "radius": radius}],
            "controller": {"reference": "time"},  # as pole-field
        },
    )
    out = tmp_path / "run"
    argv = ["run", "--scenario", str(source), "--steps", "100", "--no-progress", "--out", str(out)]
    assert main(argv) == 0  # completed: no controlled stop at the pole
    trajectory = np.load(out / "trajectory.npz")
    state = trajectory["state"]
    assert set(trajectory["mode"]) == {"track"}  # every command a tracking solve
    distance = np.hypot(state[:, 0] - x, state[:, 1] - y)
    assert radius - 0.02 < distance.min() < radius + 0.1  # round it, close, never inside
    past = state[np.argmax(state[:, 0] > x + 5.0)]
    assert past[0] > x + 5.0 and abs(past[1]) < 0.1  # back on the row 5 m past it
