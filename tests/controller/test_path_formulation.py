"""The path-parametrised (contouring) formulation: path table, solvers, guidance safety, approach."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.approach import dubins
from controller.baseline import BaselineSolver
from controller.config import NmpcConfig
from controller.fast import FastOptions, FastSolver
from controller.guidance import MODE_NMPC, MODE_STOP, Guidance
from controller.model import NU, NX
from controller.path_table import BRAKE_DECEL, PathTable
from controller.reference import paper_field, sample_path

REF = paper_field()
TABLE = PathTable.from_states(REF.states(), REF.Ts)
PATH_CFG = NmpcConfig(solver="fast", reference="path")


@pytest.fixture(scope="module")
def path_solver() -> FastSolver:
    return FastSolver(PATH_CFG)  # compiled once (seconds); each Guidance resets it


def test_the_default_is_the_path_formulation_and_bad_options_are_refused() -> None:
    assert NmpcConfig().reference == "path" and not NmpcConfig().allow_reverse  # time: opt-in
    for bad, message in (
        ({"reference": "clock"}, "reference must be one of"),
        ({"allow_reverse": 1}, "allow_reverse must be a bool"),
        ({"beta_max": math.pi / 2}, "beta_max must be < pi/2"),
        ({"contour_weight": -1.0}, "contour_weight"),
        ({"progress_dv_max": 0.0}, "progress_dv_max must be > 0"),
    ):
        with pytest.raises(ValueError, match=message):
            NmpcConfig().updated(**bad)


def test_path_table_carries_the_speed_profile_by_position() -> None:
    arc_length = sum(seg.length for seg in REF.segments)
    assert arc_length - 0.005 < TABLE.length < arc_length  # chords of the ~0.13 m arc samples
    assert np.all(TABLE.cap <= TABLE.speed + 1e-12) and TABLE.cap[-1] == 0.0
    # the cap brakes no harder than BRAKE_DECEL ahead of the turns and the end
    decel = -np.diff(TABLE.cap**2) / (2 * np.diff(TABLE.s))
    assert decel.max() <= BRAKE_DECEL + 1e-9
    in_turn = TABLE.speed_cap(np.array([40.0 + 7.85]))  # middle of the first turn
    assert in_turn[0] == pytest.approx(1.3, abs=0.01)
    mid_row = TABLE.speed_cap(np.array([20.0]))
    assert mid_row[0] == pytest.approx(1.92, abs=0.01)


def test_projection_stays_in_its_window_so_a_turn_is_never_cut_to_the_next_row() -> None:
    # a point at the end of row 1 lies 10 m from row 2; only its own window may match
    s, d = TABLE.project(np.array([39.0, 4.0]), 35.0, 42.0)
    assert 35.0 <= s <= 42.0 and d > 0.0
    s_row2, _ = TABLE.project(np.array([39.0, 10.0]), 50.0, 70.0)
    assert s_row2 == pytest.approx(40 + 5 * math.pi + 1.0, abs=0.05)


def _solve_from_start(solver: object) -> object:
    z = np.zeros(NX)
    s_bar = np.arange(PATH_CFG.N + 1) * 0.1 * 1.0
    return solver.solve(np.append(z, 0.0), TABLE.parameters(s_bar), np.zeros(NU + 1))


@pytest.mark.parametrize("name", ["fast", "baseline"])
def test_both_solvers_plan_forward_progress_within_the_cap(
    name: str, path_solver: FastSolver
) -> None:
    config = PATH_CFG.updated(solver=name)
    solver = path_solver if name == "fast" else BaselineSolver(config)
    solver.reset()
    r = _solve_from_start(solver)
    assert r.ok, r.status
    s_plan, v_s = r.x_plan[:, NX], r.u_plan[:, NU]
    assert np.all(np.diff(s_plan) >= -1e-6) and s_plan[-1] > 0.5  # it moves along the path
    assert np.all(r.u_plan[:, 0] >= -1e-6)  # no reversing by default
    assert np.all(v_s <= TABLE.speed_cap(s_plan[:-1]) + 0.06)  # cap per node (at s_bar)
    assert np.all(np.abs(np.diff(np.concatenate([[0.0], v_s]))) <= config.progress_dv_max + 1e-6)


def test_reversing_is_allowed_only_when_asked(path_solver: FastSolver) -> None:
    assert path_solver._qp._arrays.u_lb[0] == 0.0
    reversing = FastSolver(PATH_CFG.updated(allow_reverse=True), FastOptions(jit=False))
    assert reversing._qp._arrays.u_lb[0] < 0.0


@pytest.mark.parametrize(("reference", "beta"), [("path", math.radians(70)), ("time", 1.8)])
def test_a_jackknifed_plant_is_a_controlled_stop_with_a_reason(reference: str, beta: float) -> None:
    g = Guidance(PATH_CFG.updated(reference=reference), REF)
    x = np.zeros(NX)
    x[4] = beta
    cmd = g.step(x, 0, u_applied=np.array([1.0, 0.0, 0.0]))  # no exception
    assert cmd.mode == MODE_STOP and "beta" in cmd.status and "jackknife" in cmd.status
    assert cmd.u[0] == pytest.approx(0.5)  # ramped down within the rate limit
    assert g.stopping and "beta" in g.stop_reason
    assert g.step(np.zeros(NX), 1).mode == MODE_STOP  # latched


def test_a_start_far_away_is_refused_naming_distance_and_heading(path_solver: FastSolver) -> None:
    g = Guidance(PATH_CFG, REF, solver=path_solver)
    x = np.array([-80.0, -30.0, math.pi, 0.0, 0.0, 0.0])
    cmd = g.step(x, 0)
    assert cmd.mode == MODE_STOP
    assert "85.4 m from the path start" in cmd.status and "heading 180 deg" in cmd.status


def test_an_off_path_start_gets_a_lead_in_ending_on_the_path_start(path_solver: FastSolver) -> None:
    g = Guidance(PATH_CFG, REF, solver=path_solver)
    cmd = g.step(np.array([0.0, 2.0, 0.0, 0.0, 0.0, 0.0]), 0)
    assert cmd.mode == MODE_NMPC and g.approach_m > 10.0
    assert cmd.progress == pytest.approx(-g.approach_m, abs=0.05)
    s0 = g.approach_m
    np.testing.assert_allclose(g.path.point(np.array([s0]))[0], REF.xy[0], atol=1e-6)


@pytest.mark.parametrize(
    ("start", "yaw"), [((0.0, 2.0), 0.0), ((0.0, 5.0), 0.5), ((0.0, 0.0), 1.6), ((-9, 3), -3.0)]
)
def test_dubins_ends_on_the_goal_pose_with_bounded_curvature(start: tuple, yaw: float) -> None:
    segments = dubins(np.array(start), yaw, np.zeros(2), 0.0, 5.0, 1.0)
    sampled = sample_path(segments, 0.1)
    np.testing.assert_allclose(sampled.xy[-1], [0.0, 0.0], atol=1e-6)
    assert abs(math.remainder(sampled.yaw[-1], 2 * math.pi)) < 1e-6
    assert all(getattr(seg, "radius", 5.0) == 5.0 for seg in segments)
    assert sum(seg.length for seg in segments) >= math.hypot(*start) - 1e-9


def test_an_engagement_standing_on_the_path_joins_it_there_not_at_its_start(
    path_solver: FastSolver,
) -> None:
    # on row 2 (runs along -x at y = 10), facing along it: a re-engagement mid-field
    g = Guidance(PATH_CFG, REF, solver=path_solver)
    cmd = g.step(np.array([20.0, 10.1, math.pi, 0.0, 0.0, 0.0]), 0)
    row2_mid = float(TABLE.project(np.array([20.0, 10.0]), 0.0, TABLE.length)[0])
    assert cmd.mode == MODE_NMPC and g.approach_m == 0.0
    assert cmd.progress == pytest.approx(row2_mid, abs=0.05)
    # facing against the row there: not an entry, a lead-in from the path start's side
    g = Guidance(PATH_CFG, REF, solver=path_solver)
    cmd = g.step(np.array([20.0, 10.1, 0.0, 0.0, 0.0, 0.0]), 0)
    assert cmd.mode == MODE_NMPC and g.approach_m > 10.0 and cmd.progress < 0.0


def test_first_entry_is_the_earliest_matching_path_point() -> None:
    assert TABLE.first_entry(REF.xy[0], 0.0, 0.3, 0.1) == pytest.approx(0.0)
    assert TABLE.first_entry(np.array([20.0, 5.0]), 0.0, 0.3, 0.1) is None  # between rows
    # row 3 (y = 20, along +x) at x = 20: after row 1, two turns and row 2
    s = TABLE.first_entry(np.array([20.0, 20.2]), 0.0, 0.3, 0.1)
    assert s == pytest.approx(40 + math.pi * 5 + 40 + math.pi * 5 + 20, abs=0.3)
