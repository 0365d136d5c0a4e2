"""Short closed loops of the path formulation against the plant FMU, metrics anchored on progress,
and the closed-loop command's new options (full-field cases are `slow`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from controller.config import NmpcConfig
from controller.guidance import Guidance
from controller.model import STATE_NAMES
from controller.reference import paper_field
from sil.cli import main
from sil.closed_loop import metrics_for, run_closed_loop, start_state
from sil.fmu_plant import FmuPlant
from sil.metrics import compute_metrics, tracking_metrics
from sil.operator_events import OperatorStop, StartOffset, held_command

REF = paper_field()


def _loop(config: NmpcConfig, steps: int | None, stops=(), start=None) -> tuple:
    initial = dict(zip(STATE_NAMES, map(float, start_state(config, REF, start)), strict=True))
    guidance = Guidance(config, REF)
    with FmuPlant(initial=initial) as plant:
        log = run_closed_loop(config, REF, plant, steps=steps, guidance=guidance, stops=stops)
    return log.arrays(), metrics_for(log, REF), guidance


def test_an_operator_stop_is_held_then_the_path_resumes_where_it_was_left() -> None:
    stop = OperatorStop(at_s=4.0, stop_for_s=3.0)
    a, m, _ = _loop(NmpcConfig(solver="fast", reference="path"), 200, (stop,))
    held = (a["time"] >= 4.0 - 1e-9) & (a["time"] < 7.0 - 1e-9)
    assert np.all(a["applied"][held] == 0.0)
    assert set(a["mode"]) == {"nmpc"}
    progress = a["progress"]
    assert np.all(np.diff(progress) >= -1e-9)  # never backwards, never skipped ahead
    assert np.ptp(progress[held][5:]) < 0.05  # standing: progress stands too
    # no large steering at standstill: the commanded rates stay small while held
    assert np.max(np.abs(a["u"][held][:, 1:])) < np.radians(2.0)
    after = a["time"] >= 7.0
    assert np.max(a["applied"][after, 0]) <= 2.0 and progress[-1] > progress[held][-1] + 10
    # speed on hand-back ramps within the rate limit from the applied zero
    assert np.max(np.abs(np.diff(a["applied"][after, 0]))) <= 0.5 + 1e-9
    assert m["tracking"]["path"]["cross_track_straight_max"] < 0.05


def test_a_slower_speed_bound_slows_the_vehicle_but_not_the_path() -> None:
    a, m, _ = _loop(NmpcConfig(solver="fast", reference="path", v_max=1.5), 150)
    assert np.max(a["applied"][:, 0]) <= 1.5 + 1e-9 and np.min(a["applied"][:, 0]) >= 0.0
    # the time formulation's lag would grow by 0.42 m/s; here the trailer stays on its progress
    lag = a["state"][:, 0] - a["progress"]  # row 1 runs along +x from x = 0
    assert np.max(np.abs(lag[20:])) < 0.05
    assert m["tracking"]["path"]["cross_track_straight_max"] < 0.02


def test_the_baseline_runs_the_path_formulation_too() -> None:
    a, m, _ = _loop(NmpcConfig(solver="baseline", reference="path"), 40)
    assert set(a["mode"]) == {"nmpc"} and a["progress"][-1] > 1.0
    assert m["tracking"]["path"]["cross_track_straight_max"] < 0.02


def test_metrics_follow_any_lag_without_raising_or_clipping() -> None:
    # the trailer stands at the start for 40 s, then drives the first row
    standing = np.tile(REF.xy[0], (400, 1))
    row = np.column_stack([np.linspace(0.0, 40.0, 300), np.zeros(300)])
    xy = np.vstack([standing, row])
    time = np.arange(len(xy)) * REF.Ts
    t = tracking_metrics(REF, time, xy)
    inside = time <= REF.duration + 1e-9
    true_s = np.concatenate([np.zeros(400), row[:, 0]])[inside]  # row 1 runs along +x
    lag = true_s - REF.s[np.rint(time[inside] / REF.Ts).astype(int)]
    assert t["path"]["along_track_max"] == pytest.approx(float(np.abs(lag).max()), abs=0.06)
    assert t["path"]["missed_m"] == pytest.approx(REF.s[-1] - 40.0, abs=0.6)
    assert t["path"]["completed"] == pytest.approx(40.0 / REF.s[-1], abs=0.003)
    assert t["path"]["cross_track_straight_max"] < 1e-9
    doc = compute_metrics(REF, time, xy, np.ones(len(xy)), 0, len(xy))
    assert {"missed_m", "completed"} <= set(doc["tracking"]["path"])


def test_a_far_off_track_never_ratchets_progress_along_the_path() -> None:
    # a loop 12 m beside row 1 must not count as progress along it
    loop = np.column_stack([np.linspace(0.0, 30.0, 300), np.full(300, 12.0)])
    t = tracking_metrics(REF, np.arange(300) * REF.Ts, loop)
    assert t["path"]["completed"] < 0.01


def test_held_command_and_start_offsets_are_validated() -> None:
    stop = OperatorStop(1.0, 2.0)
    np.testing.assert_array_equal(held_command((stop,), 1.5, np.ones(3)), np.zeros(3))
    np.testing.assert_array_equal(held_command((stop,), 3.0, np.ones(3)), np.ones(3))
    for bad in ({"at_s": -1.0, "stop_for_s": 1.0}, {"at_s": 1.0, "stop_for_s": 0.0}):
        with pytest.raises(ValueError):
            OperatorStop(**bad)
    with pytest.raises(ValueError, match="heading_deg"):
        StartOffset(heading_deg=float("nan"))
    with pytest.raises(ValueError, match="beta_deg"):
        StartOffset(beta_deg=95.0)
    x = start_state(NmpcConfig(), REF, StartOffset(2.0, 90.0, 10.0))
    np.testing.assert_allclose(x[:3], [0.0, 2.0, np.pi / 2], atol=1e-12)
    assert x[4] == pytest.approx(np.radians(10.0))


@pytest.mark.parametrize(
    "args",
    [
        ["--v-max", "-1"],
        ["--stop-at", "3"],
        ["--start-heading", "400"],
        ["--reference", "clock"],
        ["--stop-at", "1", "--stop-for", "nan"],
    ],
)
def test_bad_path_options_exit_2_and_write_nothing(tmp_path: Path, args: list[str]) -> None:
    out = tmp_path / "run"
    with pytest.raises(SystemExit) if "clock" in args else _returns(2):
        assert main(["closed-loop", "--steps", "5", "--out", str(out), *args]) == 2
    assert not out.exists()


class _returns:
    def __init__(self, code: int) -> None:
        self.code = code

    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> bool:
        return False


def test_cli_runs_the_time_formulation_on_request(tmp_path: Path) -> None:
    out = tmp_path / "run"
    code = main(
        [
            *("closed-loop", "--solver", "fast", "--reference", "time", "--steps", "12"),
            *("--stop-at", "0.5", "--stop-for", "0.5", "--out", str(out)),
        ]
    )
    assert code == 0
    info = json.loads((out / "run.json").read_text())
    assert info["reference"] == "time" and info["stops"] == [{"at_s": 0.5, "stop_for_s": 0.5}]
    metrics = json.loads((out / "metrics.json").read_text())
    assert 0.0 <= metrics["tracking"]["path"]["completed"] < 0.1


def test_a_lead_in_that_starts_on_the_path_start_is_not_cross_track() -> None:
    # facing away at the path start: 5 m out and back on the lead-in, then row 1 exactly
    out = np.column_stack([np.zeros(50), np.linspace(0.0, 5.0, 50)])
    row = np.column_stack([np.linspace(0.0, 40.0, 300), np.zeros(300)])
    xy = np.vstack([out, out[::-1], row])
    time = np.arange(len(xy)) * REF.Ts
    lead_in = np.arange(len(xy)) < 100
    with_lead_in = tracking_metrics(REF, time, xy, lead_in=lead_in)["path"]
    assert with_lead_in["cross_track_straight_max"] < 1e-9
    assert with_lead_in["joined_s"] == pytest.approx(10.0)
    assert tracking_metrics(REF, time, xy)["path"]["cross_track_straight_max"] > 4.9
