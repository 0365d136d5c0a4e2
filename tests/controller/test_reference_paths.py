"""Reference paths: the paper's field exactly, the coverage generator, and its rejections."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.model import VehicleParams
from controller.ocp import reference_window
from controller.reference import (
    STRAIGHT,
    TURN,
    coverage_path,
    min_turn_radius,
    paper_field,
    rectangular_field,
)

R_MIN = min_turn_radius(VehicleParams(), math.radians(60), math.radians(60))


def test_paper_field_geometry() -> None:
    ref = paper_field()
    assert ref.Ts == 0.1
    np.testing.assert_allclose(ref.xy[0], [0, 0])
    np.testing.assert_allclose(ref.xy[-1], [40, 40], atol=1e-12)
    straight = ref.labels == STRAIGHT
    # Straights lie on the 5 rows, inside the field.
    assert set(np.round(ref.xy[straight, 1], 9)) == {0.0, 10.0, 20.0, 30.0, 40.0}
    assert np.all((ref.xy[straight, 0] >= -1e-9) & (ref.xy[straight, 0] <= 40 + 1e-9))
    # Turns are R = 5 semicircles around the four centres, outside the field.
    centres = np.array([[40, 5], [0, 15], [40, 25], [0, 35]])
    turn = ref.xy[ref.labels == TURN]
    dist = np.min(np.linalg.norm(turn[:, None, :] - centres[None], axis=2), axis=1)
    np.testing.assert_allclose(dist, 5.0, atol=1e-9)
    assert np.all((turn[:, 0] >= 40 - 1e-9) | (turn[:, 0] <= 1e-9))
    assert len(ref.segments) == 9


def test_paper_field_timing_and_yaw() -> None:
    ref = paper_field()
    np.testing.assert_allclose(np.diff(ref.t), 0.1)
    step = np.linalg.norm(np.diff(ref.xy, axis=0), axis=1)
    on_straight = ref.labels[:-1] == STRAIGHT
    np.testing.assert_allclose(step[on_straight] / 0.1, 1.92, atol=0.01)
    assert np.all(np.abs(step[~on_straight] / 0.1 - 1.3) < 0.01)
    assert np.max(np.abs(np.diff(ref.yaw))) < 0.03  # continuous, unwrapped
    # Yaw: 0 on eastbound rows, pi on westbound ones (same branch throughout).
    rows = ref.xy[:, 1]
    for y, yaw in ((0, 0.0), (10, math.pi), (20, 0.0), (30, math.pi), (40, 0.0)):
        on_row = straight_on_row = (ref.labels == STRAIGHT) & (np.abs(rows - y) < 1e-9)
        np.testing.assert_allclose(ref.yaw[on_row], yaw, atol=1e-9)
        del straight_on_row
    states = ref.states()
    assert states.shape == (len(ref), 6) and np.all(states[:, 3:] == 0)


def test_reference_window_pads_with_the_last_sample() -> None:
    ref = paper_field().states()
    w = reference_window(ref, len(ref) - 10, 60)
    assert w.shape == (61, 6)
    np.testing.assert_array_equal(w[0], ref[-10])
    np.testing.assert_array_equal(w[9:], np.repeat(ref[-1:], 52, axis=0))
    np.testing.assert_array_equal(reference_window(ref, 5, 60)[3], ref[8])
    for bad in (-1, 1.5):
        with pytest.raises(ValueError, match="step index"):
            reference_window(ref, bad, 60)
    with pytest.raises(ValueError, match="shape"):
        reference_window(ref[:, :3], 0, 60)


def test_nearest_point_projection() -> None:
    ref = paper_field()
    left = np.array([[-np.sin(a), np.cos(a)] for a in ref.yaw])
    near = ref.nearest(ref.xy + 0.07 * left, ref.s)
    np.testing.assert_allclose(near["cross"], 0.07, atol=1e-9)
    np.testing.assert_allclose(near["s"], ref.s, atol=1e-9)


def test_rectangular_field_rows_and_turns() -> None:
    ref = rectangular_field(60, 35, 10, min_radius=R_MIN)
    rows = {round(y, 6) for y in ref.xy[ref.labels == STRAIGHT, 1]}
    assert rows == {2.5, 12.5, 22.5, 32.5}
    straight = ref.xy[ref.labels == STRAIGHT]
    assert straight[:, 0].min() >= -1e-9 and straight[:, 0].max() <= 60 + 1e-9
    assert np.max(np.linalg.norm(np.diff(ref.xy, axis=0), axis=1)) <= 1.92 * 0.1 + 1e-3
    assert np.max(np.abs(np.diff(ref.yaw))) < 0.03


def test_convex_polygon_with_flat_top_turns() -> None:
    field = np.array([[0, 0], [50, 0], [60, 30], [5, 40]])
    ref = coverage_path(field, 8, row_angle=0.2, turn_radius=3, min_radius=R_MIN)
    kinds = [type(s).__name__ for s in ref.segments]
    assert "Arc" in kinds and kinds.count("Line") > 5
    assert np.max(np.linalg.norm(np.diff(ref.xy, axis=0), axis=1)) <= 1.92 * 0.1 + 1e-3
    assert np.max(np.abs(np.diff(ref.yaw))) < 0.05
    # Turn arcs have the requested radius.
    assert all(s.radius == 3 for s in ref.segments if type(s).__name__ == "Arc")


@pytest.mark.parametrize(
    ("polygon", "message"),
    [
        ([[0, 0], [1, 0]], "M >= 3"),
        ([[0, 0], [1, 0], [np.nan, 1]], "finite"),
        ([[0, 0], [1, 0], [2, 0]], "zero area"),
        ([[0, 0], [10, 0], [10, 10], [5, 2], [0, 10]], "convex"),
        ([[np.cos(a), np.sin(a)] for a in np.radians(np.arange(5) * 144.0)], "self-intersecting"),
        ([[0, 0], [10, 10], [10, 0], [0, 10]], "zero area"),
        ([[0, 0], [0, 0], [1, 0], [0, 1]], "repeated"),
    ],
)
def test_bad_polygons_are_rejected(polygon: list, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        coverage_path(np.array(polygon, dtype=float), 10, min_radius=R_MIN)


def test_infeasible_turns_and_bad_options_are_rejected() -> None:
    square = np.array([[0, 0], [40, 0], [40, 40], [0, 40]], dtype=float)
    with pytest.raises(ValueError, match="below the vehicle's feasible minimum"):
        coverage_path(square, 2 * R_MIN * 0.9, min_radius=R_MIN)
    with pytest.raises(ValueError, match="needs rows at least"):
        coverage_path(square, 10, turn_radius=6, min_radius=R_MIN)
    with pytest.raises(ValueError, match="exceeds the vehicle's v_max"):
        coverage_path(square, 10, v_straight=2.5, min_radius=R_MIN)
    for bad in (0, -1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="working_width"):
            coverage_path(square, bad, min_radius=R_MIN)
    with pytest.raises(ValueError, match="Ts"):
        coverage_path(square, 10, Ts=0, min_radius=R_MIN)
    with pytest.raises(ValueError, match="usable"):
        min_turn_radius(VehicleParams(), 1.0, 1.0, usable=0)


def test_min_turn_radius_allows_the_paper_turns() -> None:
    assert 0.3 < R_MIN < 5.0
    tighter = min_turn_radius(VehicleParams(), math.radians(20), math.radians(20))
    assert tighter > R_MIN
