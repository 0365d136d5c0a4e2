"""Metrics over logged arrays: definitions on constructed trajectories, and rejections."""

from __future__ import annotations

import numpy as np
import pytest

from controller.reference import paper_field
from sil.metrics import METRIC_KEYS, compute_metrics, mid_row_mask, timing_metrics

REF = paper_field()


def _left(yaw: np.ndarray) -> np.ndarray:
    return np.column_stack([-np.sin(yaw), np.cos(yaw)])


def test_exact_tracking_gives_zero_errors_and_exact_keys() -> None:
    m = compute_metrics(REF, REF.t, REF.xy, np.ones(len(REF)), failures=0, steps=len(REF))
    assert set(m) == {"tracking", "timing", "steps"}
    for frame, keys in METRIC_KEYS["tracking"].items():
        assert set(m["tracking"][frame]) == set(keys)
        not_errors = ("completed", "speed_straight_max", "speed_turn_max")
        errors = {k: v for k, v in m["tracking"][frame].items() if k not in not_errors}
        assert all(v == pytest.approx(0.0, abs=1e-9) for v in errors.values())
    assert m["tracking"]["path"]["completed"] == pytest.approx(1.0)
    # the reference's own speeds: 1.92 m/s on rows, 1.3 m/s in the turns (chords: a bit under)
    assert m["tracking"]["path"]["speed_straight_max"] == pytest.approx(1.923, abs=0.005)
    assert m["tracking"]["path"]["speed_turn_max"] == pytest.approx(1.3, abs=0.005)
    assert set(m["timing"]) == {"solve_ms", "failures"}
    assert set(m["timing"]["solve_ms"]) == {"median", "p95", "p99", "max"}


def test_lateral_offset_and_lag() -> None:
    offset = REF.xy + 0.05 * _left(REF.yaw)
    m = compute_metrics(REF, REF.t, offset, np.ones(len(REF)), 0, len(REF))["tracking"]
    assert m["path"]["cross_track_straight_max"] == pytest.approx(0.05)
    assert m["path"]["cross_track_turn_max"] == pytest.approx(0.05)
    assert m["world"]["ey_straight_mid_max"] == pytest.approx(0.05)
    # Lag of 5 samples: along-track error is the distance travelled in 0.5 s.
    lagged_xy = REF.xy[np.maximum(np.arange(len(REF)) - 5, 0)]
    lag = compute_metrics(REF, REF.t, lagged_xy, np.ones(len(REF)), 0, len(REF))["tracking"]
    assert lag["path"]["along_track_max"] == pytest.approx(5 * 0.1 * 1.923, abs=0.01)
    assert lag["path"]["cross_track_straight_max"] < 1e-9


def test_settled_excludes_the_start_and_the_final_stop() -> None:
    xy = REF.xy.copy()
    xy[5, 0] -= 0.5  # during the first 3 s
    xy[-5, 0] -= 0.4  # during the final stop
    xy[700, 0] += 0.1 * np.cos(REF.yaw[700])  # settled
    m = compute_metrics(REF, REF.t, xy, np.ones(len(REF)), 0, len(REF))["tracking"]["world"]
    assert m["ex_max"] == pytest.approx(0.5)
    assert m["ex_max_settled"] == pytest.approx(abs(0.1 * np.cos(REF.yaw[700])), abs=1e-9)


def test_mid_row_is_three_seconds_from_turns() -> None:
    mid = mid_row_mask(REF, 3.0)
    turn_idx = np.flatnonzero(REF.labels == "turn")
    for i in np.flatnonzero(mid):
        assert np.min(np.abs(turn_idx - i)) >= 30 and 30 <= i <= len(REF) - 31


def test_timing_statistics() -> None:
    t = timing_metrics(np.arange(1, 101, dtype=float), failures=2)
    assert t["failures"] == 2 and t["solve_ms"]["max"] == 100.0
    assert t["solve_ms"]["median"] == pytest.approx(50.5)


def test_bad_logs_are_rejected() -> None:
    with pytest.raises(ValueError, match="need time"):
        compute_metrics(REF, REF.t, REF.xy[:, :1], np.ones(len(REF)), 0, 1)
    bad = REF.xy.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        compute_metrics(REF, REF.t, bad, np.ones(len(REF)), 0, 1)
