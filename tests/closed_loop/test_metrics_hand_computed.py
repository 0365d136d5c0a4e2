"""Every metric against values worked out by hand on a small synthetic path: one 10 m row, a
R = 5 m left turn, one row back, sampled at 1 m/s every 0.1 s. Each perturbed sample is placed so
that exactly one metric sees it (mid-row or not, straight or turn, settled or not)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.reference import Arc, Line, sample_path
from sil.metrics import compute_metrics, mid_row_mask, timing_metrics

REF = sample_path(
    [
        Line(np.array([0.0, 0.0]), np.array([10.0, 0.0]), 1.0),
        Arc(np.array([10.0, 5.0]), 5.0, -math.pi / 2, math.pi, 1.0),
        Line(np.array([10.0, 10.0]), np.array([0.0, 10.0]), 1.0),
    ],
    0.1,
)
ROW1, TURN, ROW2 = range(0, 100), range(100, 257), range(257, 358)  # sample indices
CENTRE = np.array([10.0, 5.0])


def test_the_synthetic_path_is_what_the_hand_figures_assume() -> None:
    assert len(REF) == 358 and REF.duration == pytest.approx(35.7)
    assert set(REF.labels[list(ROW1)]) == {"straight"} and set(REF.labels[list(TURN)]) == {"turn"}
    assert set(REF.labels[list(ROW2)]) == {"straight"}


def test_mid_row_is_three_seconds_from_every_turn_and_end() -> None:
    mid = np.flatnonzero(mid_row_mask(REF, 3.0))
    expected = np.r_[30:71, 286:328]  # 30 samples from k=0, 99|100, 256|257 and 357
    np.testing.assert_array_equal(mid, expected)
    np.testing.assert_array_equal(np.flatnonzero(mid_row_mask(REF, 1.0)), np.r_[10:91, 266:348])


def _perturbed() -> tuple[np.ndarray, float, float]:
    xy = REF.xy.copy()
    xy[50, 1] += 0.02  # mid-row, left of the +x row: e_y, cross-track +0.02
    xy[10, 1] -= 0.05  # straight but not mid-row (1 s from the start), not settled
    xy[80, 0] += 0.07  # straight, settled, along the row: e_x and along-track only
    radial = (REF.xy[180] - CENTRE) / 5.0
    xy[180] += 0.04 * radial  # in the turn, 4 cm outwards (right of a left turn)
    xy[350, 0] += 0.3  # during the final stop (t = 35.0 s > 35.7 - 3): e_x only, not settled
    return xy, abs(0.04 * radial[1]), abs(0.04 * radial[0])


def test_every_metric_against_its_hand_computed_value() -> None:
    xy, turn_ey, turn_ex = _perturbed()
    assert turn_ex < 0.07 and 0.0 < turn_ey < 0.04  # the turn sample stays below the others
    m = compute_metrics(REF, REF.t, xy, np.ones(len(REF)), failures=3, steps=len(REF))
    world, path = m["tracking"]["world"], m["tracking"]["path"]
    assert world["ey_straight_mid_max"] == pytest.approx(0.02, abs=1e-12)
    assert world["ey_straight_max"] == pytest.approx(0.05, abs=1e-12)
    assert world["ey_turn_max"] == pytest.approx(turn_ey, abs=1e-12)
    assert world["ex_max"] == pytest.approx(0.3, abs=1e-12)
    assert world["ex_max_settled"] == pytest.approx(0.07, abs=1e-12)
    assert path["cross_track_straight_max"] == pytest.approx(0.05, abs=1e-9)
    assert path["cross_track_turn_max"] == pytest.approx(0.04, abs=1e-9)
    assert path["along_track_max"] == pytest.approx(0.3, abs=1e-9)
    assert m["timing"]["failures"] == 3 and m["steps"] == len(REF)


def test_settle_and_stop_windows_move_the_settled_maximum() -> None:
    xy, _, turn_ex = _perturbed()
    ones = np.ones(len(REF))
    # With no stop window the final-stop sample counts; with 9 s settling k=80 no longer does.
    no_stop = compute_metrics(REF, REF.t, xy, ones, 0, 1, stop_s=0.0)["tracking"]["world"]
    assert no_stop["ex_max_settled"] == pytest.approx(0.3)
    late = compute_metrics(REF, REF.t, xy, ones, 0, 1, settle_s=9.0)["tracking"]["world"]
    assert late["ex_max_settled"] == pytest.approx(turn_ex, abs=1e-12)


def test_samples_outside_the_reference_time_are_not_scored() -> None:
    xy, _, _ = _perturbed()
    time = np.r_[REF.t, 40.0]
    xy = np.vstack([xy, [500.0, 500.0]])
    m = compute_metrics(REF, time, xy, np.ones(len(time)), 0, len(time))["tracking"]["world"]
    assert m["ex_max"] == pytest.approx(0.3)


def test_timing_percentiles_by_hand() -> None:
    ms = np.r_[np.arange(1.0, 21.0), np.nan]  # a NaN (no solve) is not a time
    t = timing_metrics(ms, failures=4)["solve_ms"]
    assert t["median"] == pytest.approx(10.5)
    assert t["p95"] == pytest.approx(1 + 0.95 * 19)  # linear interpolation between ranks
    assert t["p99"] == pytest.approx(1 + 0.99 * 19)
    assert t["max"] == 20.0
    assert timing_metrics(np.array([np.nan]), 0)["solve_ms"] == dict.fromkeys(
        ("median", "p95", "p99", "max")
    )


def test_a_time_column_is_refused_like_any_other_wrong_shape() -> None:
    xy, _, _ = _perturbed()
    with pytest.raises(ValueError, match="need time"):
        compute_metrics(REF, REF.t[:, None], xy, np.ones(len(REF)), 0, 1)
