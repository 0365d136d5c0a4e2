"""`tractor-sil run` of the path formulation ends when the path is done (sil/path_end.py), as
closed-loop does, instead of standing at the path end for the rest of its step budget."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from field_toml import rectangle_field

from controller.config import NmpcConfig
from controller.model import STATE_NAMES
from controller.reference import Line, sample_path
from scenario import load_scenario
from sil.closed_loop import STANDING_V, default_steps
from sil.path_end import PathEnd
from sil.runner import RunConfig, run_sil

TS = 0.1
ROW = sample_path([Line(np.array([0.0, 0.0]), np.array([10.0, 0.0]), 1.0)], TS)
ONE_ROW = rectangle_field("one-short-row", length=8.0, rows=1, working_width=4.0)


def _drive(end: PathEnd, xs: np.ndarray, y: float = 0.0) -> list[bool]:
    """Steps of the trailer axle along y at the x positions given; v_f = x's step speed."""
    done, last = [], xs[0]
    for x in xs:
        state = np.zeros(len(STATE_NAMES))
        state[0], state[1] = x, y
        done.append(end.update(state, (x - last) / TS))
        last = x
    return done


def test_the_run_is_done_after_standing_one_second_at_the_path_end() -> None:
    end = PathEnd(NmpcConfig(reference="path"), ROW.states())
    xs = np.concatenate([np.arange(0.0, 10.0, 0.1), np.full(11, 10.0)])
    done = _drive(end, xs)
    assert done[-1] and not any(done[:-1])  # exactly one second of standing (10 steps at rest)


@pytest.mark.parametrize(
    "xs, y",
    [
        (np.concatenate([np.arange(0.0, 9.0, 0.1), np.full(30, 9.0)]), 0.0),  # stops short
        (np.concatenate([np.arange(0.0, 10.0, 0.1), np.full(30, 10.0)]), 0.8),  # ends off the path
        (np.full(30, np.nan), 0.0),  # no valid state
    ],
)
def test_standing_short_of_or_off_the_path_end_is_not_done(xs: np.ndarray, y: float) -> None:
    end = PathEnd(NmpcConfig(reference="path"), ROW.states())
    assert not any(_drive(end, xs, y))


@pytest.mark.slow
@pytest.mark.sweep  # a whole run (20 s on the loaded machine): not in CI's time budget
def test_a_path_run_ends_at_the_path_end_not_at_its_step_budget(tmp_path: Path) -> None:
    scenario = tmp_path / "row.toml"
    scenario.write_text(ONE_ROW)
    reference = load_scenario(scenario).reference(TS)
    budget = default_steps(NmpcConfig(reference="path"), reference)
    out = tmp_path / "run"
    result = run_sil(RunConfig(out=out, scenario=scenario, solver="fast", progress=False))
    assert result.exit_reason == "completed"
    a = np.load(out / "trajectory.npz")
    steps = len(a["time"])
    assert steps < budget / 4  # well short of the budget: the run stopped at the path end
    end_xy = reference.xy[-1]
    assert np.linalg.norm(a["state"][-1, :2] - end_xy) < 0.5
    assert np.all(np.abs(a["applied"][-10:, 0]) <= STANDING_V + 1e-9)  # stood there for 1 s
    m = json.loads((out / "metrics.json").read_text())
    assert m["tracking"]["path"]["missed_m"] == 0.0
