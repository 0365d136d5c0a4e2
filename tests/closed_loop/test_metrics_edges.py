"""Metric edges the mutation run of sil/metrics.py found untested, by hand on the synthetic path
of test_metrics_hand_computed (a 10 m row, a R = 5 m turn, a row back, 1 m/s every 0.1 s)."""

from __future__ import annotations

import numpy as np
import pytest
from test_metrics_hand_computed import REF

from sil.metrics import (
    COVER_RADIUS,
    COVER_SPACING,
    compute_metrics,
    coverage,
    joined_index,
    mid_row_mask,
    tracking_metrics,
)

LENGTH = float(REF.s[-1])


def _metrics(xy: np.ndarray, time: np.ndarray | None = None, **kw: float) -> dict:
    t = REF.t if time is None else time
    return compute_metrics(REF, t, xy, np.ones(len(t)), 0, len(t), **kw)["tracking"]


def test_two_logged_samples_are_a_segment_covering_the_path_between_them() -> None:
    """(0, 0) to (10, 0): the whole first row is covered, as by the 101 samples along it."""
    missed, _ = coverage(REF, np.array([[0.0, 0.0], [10.0, 0.0]]))
    along, _ = coverage(REF, REF.xy[:101])
    assert missed == pytest.approx(along, abs=0.051)
    assert missed < coverage(REF, REF.xy[:1])[0] - 9.0  # a point covers 0.5 m, not 10


def test_joining_after_a_lead_in_counts_from_the_lead_in_s_end() -> None:
    """On the path during the 4-sample lead-in, off for 4 more, back at 8: joined at 4 + 4."""
    cross = np.array([0.0] * 4 + [0.9] * 4 + [0.1])
    assert joined_index(cross, np.arange(9) < 4) == 8


def test_the_last_sample_has_no_speed_of_its_own() -> None:
    """At 0.5 m/s all along the path: no 1 m/s, the last sample's interval is 0 long."""
    path = compute_metrics(REF, 2 * REF.t, REF.xy, np.ones(len(REF)), 0, 1)["tracking"]["path"]
    assert path["speed_straight_max"] == pytest.approx(0.5, rel=1e-6)
    assert path["speed_turn_max"] == pytest.approx(0.5, rel=1e-3)  # chords of the arc grid


@pytest.mark.parametrize("k", [30, 327])  # t = 3.0 s, and 35.7 - 3 = 32.7 s: both ends
def test_the_settled_window_includes_both_of_its_ends(k: int) -> None:
    xy = REF.xy.copy()
    xy[k, 0] += 0.3
    assert _metrics(xy)["world"]["ex_max_settled"] == pytest.approx(0.3, abs=1e-12)


@pytest.mark.parametrize("k", [25, 330])  # t = 2.5 s, 33.0 s (35.7 - 3 < 33.0 < 35.7 - 2)
def test_the_settled_window_excludes_3_s_at_either_end_by_default(k: int) -> None:
    xy = REF.xy.copy()
    xy[k, 0] += 0.3
    for world in (_metrics(xy)["world"], tracking_metrics(REF, REF.t, xy)["world"]):
        assert world["ex_max"] == pytest.approx(0.3, abs=1e-12)
        assert world["ex_max_settled"] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("k", [35, 318])  # t = 3.5 s, 31.8 s: settled with 3 s, not with 4 s
def test_the_settled_window_keeps_what_is_3_s_from_either_end_by_default(k: int) -> None:
    xy = REF.xy.copy()
    xy[k, 0] += 0.3
    for world in (_metrics(xy)["world"], tracking_metrics(REF, REF.t, xy)["world"]):
        assert world["ex_max_settled"] == pytest.approx(0.3, abs=1e-12)


def test_with_no_settling_time_mid_row_is_every_straight_sample_and_no_turn_sample() -> None:
    np.testing.assert_array_equal(mid_row_mask(REF, 0.0), REF.labels == "straight")


def test_mid_row_cross_track_on_the_second_row_counts() -> None:
    """The path-frame mid-row mask is read where the trailer is along the path, up to its end."""
    xy = REF.xy.copy()
    xy[300, 1] += 0.2  # the return row, mid-row
    assert _metrics(xy)["path"]["cross_track_straight_mid_max"] == pytest.approx(0.2, abs=1e-9)


def test_a_timestamp_going_backwards_is_no_speed() -> None:
    time = REF.t.copy()
    time[51] = time[50] - 0.05  # a clock step back: 0.1 m in -0.05 s is not 2 m/s
    path = _metrics(REF.xy, time)["path"]
    assert path["speed_straight_max"] == pytest.approx(1.0, rel=1e-6)


def test_a_long_log_that_never_reaches_the_path_has_no_joining_time() -> None:
    xy = REF.xy + np.array([0.0, 3.0])  # 358 samples (more than CPython's cached small integers)
    path = _metrics(xy)["path"]
    assert path["joined_s"] is None and path["cross_track_straight_max"] is None


def test_a_scalar_time_is_refused_with_the_shapes_named() -> None:
    with pytest.raises(ValueError, match="need time"):
        compute_metrics(REF, np.float64(0.0), REF.xy[:1], np.ones(1), 0, 1)


def test_a_path_point_exactly_at_the_cover_radius_is_covered() -> None:
    """The first row driven exactly 0.5 m to its left, a vertex over every checked point."""
    s, points = REF.points_every(COVER_SPACING)
    track = points[s <= 10.0] + [0.0, COVER_RADIUS]
    missed, _ = coverage(REF, track)
    assert missed < LENGTH - 9.9
