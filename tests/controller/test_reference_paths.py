"""Reference paths: the paper's field exactly, sampling, windows and nearest points.
(The coverage generator lives in `scenario`; its tests are in tests/scenario.)"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.ocp import reference_window
from controller.reference import STRAIGHT, TURN, paper_field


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
