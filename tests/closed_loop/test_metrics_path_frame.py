"""The path-frame metrics by hand on the synthetic path of test_metrics_hand_computed (a 10 m row,
a R = 5 m turn, a row back, 1 m/s every 0.1 s): mid-row cross-track, coverage, joining after an
approach or a lead-in, and the trailer's speeds on straights and in turns."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_metrics_hand_computed import REF, _perturbed

from sil.metrics import COVER_RADIUS, compute_metrics, coverage, joined_index

LENGTH = float(REF.s[-1])


def _path(xy: np.ndarray, time: np.ndarray | None = None, **kw: object) -> dict:
    t = REF.t if time is None else time
    return compute_metrics(REF, t, xy, np.ones(len(t)), 0, len(t), **kw)["tracking"]["path"]


def test_mid_row_cross_track_is_the_mid_row_sample_only() -> None:
    xy, _, _ = _perturbed()
    path = _path(xy)
    assert path["cross_track_straight_mid_max"] == pytest.approx(0.02, abs=1e-9)
    assert path["missed_m"] == 0.0 and path["completed"] == 1.0
    assert path["joined_s"] == 0.0


def test_a_stretch_driven_a_metre_off_is_missed_and_not_completed() -> None:
    xy = REF.xy.copy()
    xy[300:, 1] += 1.0  # the last 5.7 m of the return row, 1 m to its right
    path = _path(xy)
    # path points beyond 0.5 m of the track: the row's last 5.7 m, less the half metre the
    # offset track still reaches on the row at k = 299 (one 5 cm spacing either way)
    expected = LENGTH - float(REF.s[300]) - COVER_RADIUS * np.sqrt(0.75)
    assert path["missed_m"] == pytest.approx(expected, abs=0.11)
    assert path["completed"] == pytest.approx(1 - path["missed_m"] / LENGTH, abs=1e-12)


def test_one_logged_sample_covers_half_a_metre_of_path() -> None:
    missed, completed = coverage(REF, REF.xy[:1])
    assert missed == pytest.approx(LENGTH - COVER_RADIUS, abs=0.051)
    assert 0.0 < completed < 0.02


def test_joining_is_the_first_sample_within_the_radius_after_any_lead_in() -> None:
    cross = np.array([2.0, 1.0, 0.4, 0.2, 0.9, 0.1, 0.0])
    assert joined_index(cross) == 2
    assert joined_index(np.array([0.6, COVER_RADIUS, 0.0])) == 1  # at the radius: joined
    lead_in = np.array([True, True, True, True, False, False, False])
    assert joined_index(cross, lead_in) == 5  # 0.9 m at index 4 is not yet on the path
    assert joined_index(cross, np.zeros(7, dtype=bool)) == 2
    assert joined_index(np.full(4, 3.0)) == 4  # never: the length


def test_an_approach_is_not_cross_track_and_joined_s_is_when_it_ends() -> None:
    """3 m right of the row for the first 2 s, then on it: no cross-track of 3 m anywhere,
    joined 2 s in; the same with a lead-in flag ending 1 s later joins then."""
    xy = REF.xy.copy()
    xy[:20, 1] -= 3.0
    xy[40:60, 1] += 0.3  # on the path, mid-row: the only cross-track
    path = _path(xy)
    assert path["joined_s"] == pytest.approx(2.0)
    assert path["cross_track_straight_mid_max"] == pytest.approx(0.3, abs=1e-9)
    assert path["cross_track_straight_max"] == pytest.approx(0.3, abs=1e-9)
    lead_in = np.arange(len(REF)) < 30
    late = _path(xy, lead_in=lead_in)
    assert late["joined_s"] == pytest.approx(3.0)


def test_speeds_on_straights_and_in_turns_from_the_logged_positions() -> None:
    time = REF.t.copy()
    time[50:] -= 0.04  # the 0.1 m step k = 49 -> 50 on the row in 0.06 s
    time[150:] -= 0.02  # the turn's chord k = 149 -> 150 in 0.08 s
    path = _path(REF.xy, time)
    assert path["speed_straight_max"] == pytest.approx(0.1 / 0.06, rel=1e-6)
    chord = float(np.linalg.norm(REF.xy[150] - REF.xy[149]))
    assert path["speed_turn_max"] == pytest.approx(chord / 0.08, rel=1e-6)


def test_coverage_ends_at_the_last_path_point_within_the_radius() -> None:
    """Driven: the first row only, up to (9.9, 0). Covered: the row and the turn's arc points
    (every 5 pi / 315 m) within 0.5 m of (9.9, 0); missed: every stretch from the last covered
    point on (a stretch with one uncovered end is missed)."""
    spacing = 5 * math.pi / math.ceil(5 * math.pi / 0.05)
    a = np.arange(0, 40) * spacing
    arc = np.column_stack([10 + 5 * np.sin(a / 5), 5 - 5 * np.cos(a / 5)])
    last = a[np.flatnonzero(np.linalg.norm(arc - [9.9, 0.0], axis=1) <= COVER_RADIUS)[-1]]
    missed, completed = coverage(REF, REF.xy[:100])
    assert missed == pytest.approx(LENGTH - (10.0 + last), abs=1e-9)
    assert completed == pytest.approx(1 - missed / LENGTH, abs=1e-12)


def test_a_speed_belongs_to_the_interval_s_first_sample() -> None:
    """The fast step is k = 99 -> 100, from the row's last sample into the turn: a straight's."""
    time = REF.t.copy()
    time[100:] -= 0.04
    path = _path(REF.xy, time)
    step = float(np.linalg.norm(REF.xy[100] - REF.xy[99]))
    assert path["speed_straight_max"] == pytest.approx(step / 0.06, rel=1e-6)
    assert path["speed_turn_max"] < 1.01


def test_the_first_sample_is_scored_and_an_empty_log_misses_the_whole_path() -> None:
    xy = REF.xy.copy()
    xy[0, 0] -= 0.4  # k = 0: inside the reference's time
    world = compute_metrics(REF, REF.t, xy, np.ones(len(REF)), 0, 1)["tracking"]["world"]
    assert world["ex_max"] == pytest.approx(0.4, abs=1e-12)
    empty = _path(np.zeros((0, 2)), np.zeros(0))
    assert empty["missed_m"] == LENGTH and empty["completed"] == 0.0


def test_a_sample_logged_before_t_0_is_not_scored() -> None:
    time = np.r_[-0.1, REF.t]
    xy = np.vstack([[5.0, 5.0], REF.xy])  # 5 m off, a tenth of a second before the start
    world = compute_metrics(REF, time, xy, np.ones(len(time)), 0, 1)["tracking"]["world"]
    assert world["ex_max"] == pytest.approx(0.0, abs=1e-12)


def test_a_repeated_timestamp_is_no_speed_not_an_infinite_one() -> None:
    time = REF.t.copy()
    time[51] = time[50]  # two samples logged at the same time
    path = _path(REF.xy, time)
    assert path["speed_straight_max"] == pytest.approx(1.0, rel=1e-6)  # the other steps' 1 m/s


def test_the_joining_sample_counts_and_turn_errors_stay_in_the_turn() -> None:
    xy = REF.xy.copy()
    xy[:20, 1] -= 3.0  # an approach from 3 m right of the row
    xy[20, 1] -= 0.45  # the first sample within 0.5 m: joined, and its cross-track counts
    radial = (REF.xy[180] - np.array([10.0, 5.0])) / 5.0
    xy[180] += 0.4 * radial  # 0.4 m outwards in the turn
    path = _path(xy)
    assert path["joined_s"] == pytest.approx(2.0)
    assert path["cross_track_straight_max"] == pytest.approx(0.45, abs=1e-9)
    assert path["cross_track_turn_max"] == pytest.approx(0.4, abs=1e-9)


def test_a_detour_misses_the_stretch_between_its_last_and_first_covered_points() -> None:
    """Off the row via (6.5, -2) between (4.9, 0) and (8, 0): row points with 5.54 < x < 7.375
    are farther than 0.5 m from the track (x = 5.55 ... 7.35 on the 5 cm grid), so the 38 grid
    steps from 5.50 to 7.40 are missed: a step with either end uncovered is not covered."""
    xy = np.vstack([REF.xy[:50], [[6.5, -2.0]], REF.xy[80:]])
    missed, completed = coverage(REF, xy)
    assert missed == pytest.approx(38 * 0.05, abs=1e-9)
    assert completed == pytest.approx(1 - missed / LENGTH, abs=1e-12)


def test_settled_starts_at_settle_s_and_ends_stop_s_before_the_end_by_default() -> None:
    from sil.metrics import tracking_metrics

    xy = REF.xy.copy()
    xy[35, 0] += 0.06  # t = 3.5 s: settled (after 3 s)
    xy[320, 0] += 0.08  # t = 32.0 s: settled, 3.7 s before the end (the stop is the last 3 s)
    world = tracking_metrics(REF, REF.t, xy)["world"]
    assert world["ex_max_settled"] == pytest.approx(0.08, abs=1e-12)
    xy[320, 0] -= 0.08
    assert tracking_metrics(REF, REF.t, xy)["world"]["ex_max_settled"] == pytest.approx(0.06)


def test_turn_errors_are_not_straight_errors_in_the_world_frame() -> None:
    xy = REF.xy.copy()
    xy[180, 1] += 0.3  # in the turn
    xy[50, 1] += 0.01  # on the row
    world = compute_metrics(REF, REF.t, xy, np.ones(len(REF)), 0, 1)["tracking"]["world"]
    assert world["ey_straight_max"] == pytest.approx(0.01, abs=1e-12)
    assert world["ey_turn_max"] == pytest.approx(0.3, abs=1e-12)


def test_positions_with_three_columns_are_refused() -> None:
    with pytest.raises(ValueError, match="need time"):
        compute_metrics(REF, REF.t, np.zeros((len(REF), 3)), np.ones(len(REF)), 0, 1)


def test_after_a_lead_in_from_inside_the_path_the_path_is_measured_from_its_start() -> None:
    """The vehicle stands in the turn (s = 12 m), takes a lead-in far round to the path start
    (3 m below the row), then drives the whole path with a 0.25 m bump at s = 5 m: that bump is
    the cross-track (the metric's search restarts where the lead-in ends, not where the vehicle
    first stood near the path, which left the first row unmeasured)."""
    start = int(np.searchsorted(REF.s, 12.0))
    lead = np.vstack(
        [REF.xy[start], *np.linspace([14.0, -3.0], [0.0, -3.0], 40), [-1.0, -1.0], [-0.5, -0.5]]
    )
    xy = np.vstack([lead, REF.xy])
    xy[len(lead) + 50, 1] += 0.25  # s = 5 m, mid-row
    time = np.arange(len(xy)) * REF.Ts
    lead_in = np.arange(len(xy)) < len(lead)
    path = _path(xy, time, lead_in=lead_in)
    assert path["joined_s"] == pytest.approx(len(lead) * REF.Ts)
    assert path["cross_track_straight_mid_max"] == pytest.approx(0.25, abs=1e-9)
    assert path["missed_m"] == 0.0
