"""The path-following half of the guidance (progress, the s_bar grid, lead-ins, the jackknife
limit, stalls, drift) on a real solver with a short horizon: ~0.1 s a step, so these run per
mutant of controller/guidance.py (tools/mutation). The solver wrappers only record what the
guidance asks and, for the stall, replay one real plan that stands still."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.baseline import BaselineSolver
from controller.config import NmpcConfig
from controller.guidance import (
    ANGLE_LIMIT,
    APPROACH_ALIGN_M,
    APPROACH_MAX_M,
    BETA_MARGIN,
    MODE_NMPC,
    MODE_STOP,
    POSITION_LIMIT,
    STALL_S,
    YAW_LIMIT,
    Guidance,
    steady_hitch_angle,
    validate_plant_state,
)
from controller.model import NU, NX
from controller.ocp import reference_window
from controller.reference import Line, paper_field, sample_path
from controller.solver_api import SolveResult

CFG = NmpcConfig(N=10, max_failures=3)  # path formulation, trailer model (the defaults)
TIME_CFG = CFG.updated(reference="time")
FIELD = paper_field()
STALL_STEPS = round(STALL_S / CFG.Ts)


class Recording:
    """The real solver; keeps every (x0, window, u_prev) it was asked and what it answered."""

    def __init__(self, inner: BaselineSolver) -> None:
        self.inner = inner
        self.calls: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.results: list[SolveResult] = []

    def solve(self, x0: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        self.calls.append((x0.copy(), x_ref.copy(), u_prev.copy()))
        result = self.inner.solve(x0, x_ref, u_prev)
        self.results.append(result)
        return result

    def reset(self) -> None:
        self.inner.reset()


class StandingPlans:
    """One real plan with v_f and the progress rate held at `speed`, replayed every sample: a
    solver that keeps planning to stand (almost) still, as in a turn too tight to drive."""

    def __init__(self, inner: BaselineSolver, speed: float = 0.0) -> None:
        self.inner, self.speed = inner, speed
        self.plan: SolveResult | None = None

    def solve(self, x0: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        if self.plan is None:
            r = self.inner.solve(x0, x_ref, u_prev)
            u, u_plan, x_plan = r.u.copy(), r.u_plan.copy(), r.x_plan.copy()
            u[0] = u_plan[:, 0] = self.speed
            u[NU] = u_plan[:, NU] = self.speed
            x_plan[:, NX] = x0[NX]
            self.plan = SolveResult(True, u, x_plan, u_plan, r.status, r.solve_ms, r.iterations)
        return self.plan

    def reset(self) -> None:
        self.plan = None


@pytest.fixture(scope="module")
def solver() -> BaselineSolver:
    return BaselineSolver(CFG)


@pytest.fixture(scope="module")
def time_solver() -> BaselineSolver:
    return BaselineSolver(TIME_CFG)


def _plant(x: float = 0.0, y: float = 0.0, theta: float = 0.0, **angles: float) -> np.ndarray:
    state = np.array([x, y, theta, 0.0, 0.0, 0.0])
    for name, value in angles.items():
        state[{"gamma": 3, "beta": 4, "phi": 5}[name]] = value
    return state


def test_the_first_grid_is_the_cap_times_ts_from_the_measured_progress(
    solver: BaselineSolver,
) -> None:
    rec = Recording(solver)
    g = Guidance(CFG, FIELD, rec)
    cmd = g.step(_plant(), 0)
    x0, window, u_prev = rec.calls[0]
    assert cmd.mode == MODE_NMPC and g.approach_m == 0.0
    assert x0.shape == (NX + 1,) and x0[NX] == g.progress == pytest.approx(0.0, abs=1e-9)
    cap = float(g.path.speed_cap(g.progress))
    assert cap > 0.5
    np.testing.assert_allclose(window[:, 4], g.progress + np.arange(CFG.N + 1) * CFG.Ts * cap)
    np.testing.assert_array_equal(u_prev, np.zeros(NU + 1))  # at rest, progress rate 0
    # the command is the solver's first input without the virtual progress rate
    result = rec.results[0]
    np.testing.assert_array_equal(cmd.u, result.u[:NU])
    np.testing.assert_array_equal(cmd.x_plan, result.x_plan[:, :NX])
    np.testing.assert_array_equal(cmd.u_plan, result.u_plan[:, :NU])
    assert cmd.progress == g.progress


def test_the_next_grid_is_the_last_plan_shifted_and_extrapolated(solver: BaselineSolver) -> None:
    rec = Recording(solver)
    g = Guidance(CFG, FIELD, rec)
    first = g.step(_plant(), 0)
    moved = first.u[0] * CFG.Ts
    g.step(_plant(x=moved), 1)
    plan_s = rec.results[0].x_plan[:, NX]
    _, window, u_prev = rec.calls[1]
    s0 = g.progress
    assert s0 == pytest.approx(moved, abs=1e-9)
    ahead = plan_s[1:]
    expected = np.concatenate([ahead, ahead[-1:] + (ahead[-1] - ahead[-2])])
    expected = np.maximum.accumulate(np.maximum(expected, s0))
    expected[0] = s0
    np.testing.assert_allclose(window[:, 4], expected, atol=1e-12)
    # the last progress rate, never above what the cap allows one step later
    vs = float(rec.results[0].u[NU])
    assert u_prev[NU] == pytest.approx(min(vs, window[0, 5] + CFG.progress_dv_max), abs=1e-12)
    np.testing.assert_array_equal(u_prev[:NU], first.u)


def test_the_progress_rate_handed_on_is_capped_by_the_cap_plus_its_rate_limit(
    solver: BaselineSolver,
) -> None:
    rec = Recording(solver)
    g = Guidance(CFG, FIELD, rec)
    g.step(_plant(), 0)
    g._vs_last = 5.0  # far above the cap (2 m/s at most on this field)
    g.step(_plant(x=0.05), 1)
    _, window, u_prev = rec.calls[1]
    assert u_prev[NU] == pytest.approx(window[0, 5] + CFG.progress_dv_max, abs=1e-12)


def test_progress_follows_the_point_and_never_goes_back(solver: BaselineSolver) -> None:
    g = Guidance(CFG, FIELD, solver)
    g.step(_plant(), 0)
    g.step(_plant(x=1.0), 1)
    assert g.progress == pytest.approx(1.0, abs=1e-9)
    g.step(_plant(x=0.7), 2)  # a measurement 0.3 m back (noise): progress stays
    assert g.progress == pytest.approx(1.0, abs=1e-9)
    g.step(_plant(x=2.2), 3)  # 1.5 m ahead in one step: followed (within 1.5 x moved + 0.1)
    assert g.progress == pytest.approx(2.2, abs=1e-9)


def test_progress_cannot_run_ahead_of_what_the_point_could_cover(solver: BaselineSolver) -> None:
    """A first engagement joins within 0.1 m; later, progress advances at most 1.5 x the distance
    the point moved + 0.1 m, even where the nearest path point is farther along."""
    g = Guidance(CFG, FIELD, solver)
    g.step(_plant(x=0.25), 0)  # on the path 0.25 m in: joins there (first_entry), not at 0
    assert g.progress == pytest.approx(0.25, abs=1e-9)
    # 0.2 m sideways and 0.6 m ahead: moved 0.632 m, so at most 0.25 + 1.5*0.632 + 0.1 = 1.30
    g.step(_plant(x=0.85, y=0.2), 1)
    assert g.progress == pytest.approx(0.85, abs=1e-9)
    start = g.progress
    # the point stands still but its projection would be 0.3 m ahead: only 0.1 m more
    g._last_point = np.array([1.15, 0.0])
    g.step(_plant(x=1.15), 2)
    assert g.progress == pytest.approx(start + 0.1, abs=1e-9)


def test_an_off_path_start_plans_a_lead_in_from_the_point_to_the_path_start(
    solver: BaselineSolver,
) -> None:
    g = Guidance(CFG, FIELD, solver)
    cmd = g.step(_plant(x=-12.0, y=-6.0), 0)
    assert cmd.mode == MODE_NMPC
    path = g.path
    assert g.approach_m > 12.0
    assert g.approach_m == pytest.approx(path.length - g._field_path.length, abs=1e-9)
    np.testing.assert_allclose(path.xy[0], [-12.0, -6.0], atol=1e-9)
    np.testing.assert_allclose(path.point(g.approach_m), [0.0, 0.0], atol=0.02)
    # straight first along the point's heading (+x here), then the arcs, then 4 m into the start
    np.testing.assert_allclose(path.point(APPROACH_ALIGN_M), [-12.0 + APPROACH_ALIGN_M, -6.0])
    np.testing.assert_allclose(
        path.point(g.approach_m - APPROACH_ALIGN_M / 2), [-APPROACH_ALIGN_M / 2, 0.0], atol=0.02
    )
    lead = path.s < g.approach_m - 0.1
    np.testing.assert_allclose(path.speed[lead], 1.0, rtol=0.005)  # 1 m/s (whole samples)
    assert cmd.progress == pytest.approx(-g.approach_m, abs=1e-9)  # negative before the field


def test_a_lead_in_is_never_faster_than_the_path_start(solver: BaselineSolver) -> None:
    slow = sample_path([Line(np.zeros(2), np.array([30.0, 0.0]), 0.6)], CFG.Ts).states()
    g = Guidance(CFG, slow, solver)
    g.step(_plant(x=-10.0, y=-5.0), 0)
    lead = g.path.s < g.approach_m - 0.1
    np.testing.assert_allclose(g.path.speed[lead], 0.6, rtol=0.006)


@pytest.mark.parametrize(
    ("distance", "refused"), [(APPROACH_MAX_M - 0.5, False), (APPROACH_MAX_M + 0.5, True)]
)
def test_a_start_beyond_the_approach_range_is_refused_and_latched(
    solver: BaselineSolver, distance: float, refused: bool
) -> None:
    g = Guidance(CFG, FIELD, solver)
    cmd = g.step(_plant(x=-distance), 0)
    assert (cmd.mode == MODE_STOP) is refused, cmd.status
    if refused:
        assert cmd.status.startswith("refused:")
        assert f"{distance:.1f} m from the path start" in cmd.status and "0 deg off" in cmd.status
        assert f"({APPROACH_MAX_M:g} m)" in cmd.status
        assert g.stopping and cmd.consecutive_failures == 1
        assert (cmd.solve_ms, cmd.iterations) == (0.0, 0)  # no solve was attempted
        np.testing.assert_array_equal(cmd.u, np.zeros(NU))
        later = g.step(_plant(x=-distance), 1)
        assert later.mode == MODE_STOP and later.status.startswith("stopping (latched): refused:")


def test_a_re_engagement_on_the_path_joins_at_the_nearest_point_with_its_heading(
    solver: BaselineSolver,
) -> None:
    # the second row runs along -x at y = 10: standing on it heading -x joins it there
    g = Guidance(CFG, FIELD, solver)
    g.step(_plant(x=20.0, y=10.0, theta=math.pi), 0)
    assert g.approach_m == 0.0
    row_2_at_20 = 40.0 + 5.0 * math.pi + 20.0
    assert g.progress == pytest.approx(row_2_at_20, abs=0.05)
    assert g.step(_plant(x=19.9, y=10.0, theta=math.pi), 1).progress > row_2_at_20 - 0.05


def test_the_trailer_heading_is_theta_minus_beta(solver: BaselineSolver) -> None:
    """Tractor at 0.4 rad, trailer at 0 (beta 0.4): the trailer stands on the row's heading, so it
    joins the path; with the trailer at 0.8 rad it does not and a lead-in is planned."""
    on = Guidance(CFG, FIELD, solver)
    on.step(_plant(theta=0.4, beta=0.4), 0)
    assert on.approach_m == 0.0
    off = Guidance(CFG, FIELD, solver)
    off.step(_plant(theta=0.4, beta=-0.4), 0)
    assert off.approach_m > 0.0


def test_the_front_axle_heading_adds_gamma_and_phi() -> None:
    cfg = CFG.updated(model="tractor")
    front = BaselineSolver(cfg)
    # theta_r + gamma + phi = 0: the front wheels point along the row; the front axle is placed
    # on the path start through the model's own mapping
    from controller.model import controller_to_plant

    z = np.array([0.0, 0.0, 0.3, -0.2, 0.0, -0.1])
    on = Guidance(cfg, FIELD, front)
    on.step(controller_to_plant(cfg.vehicle, "tractor", z), 0)
    assert on.approach_m == 0.0
    z_off = np.array([0.0, 0.0, 0.3, 0.2, 0.0, 0.1])  # 0.6 rad off the row
    off = Guidance(cfg, FIELD, front)
    off.step(controller_to_plant(cfg.vehicle, "tractor", z_off), 0)
    assert off.approach_m > 0.0


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_the_jackknife_limit_is_beta_max_plus_the_margin_in_path_and_pi_half_in_time(
    solver: BaselineSolver, time_solver: BaselineSolver, side: float
) -> None:
    assert CFG.beta_max == pytest.approx(math.radians(60.0))
    limit = math.radians(65.0)  # beta_max + 5 deg (BETA_MARGIN)
    for beta, stops in ((limit - 1e-3, False), (limit, True), (limit + 1e-3, True)):
        cmd = Guidance(CFG, FIELD, solver).step(_plant(theta=side * beta, beta=side * beta), 0)
        assert ("jackknife" in cmd.status) is stops, (beta, cmd.status)
        assert cmd.mode == MODE_STOP or not stops  # inside: the OCP (|beta| <= 60 deg) decides
    # the time formulation stops only where the model ends (pi/2)
    inside = Guidance(TIME_CFG, FIELD, time_solver).step(_plant(beta=side * (limit + 1e-3)), 0)
    assert "jackknife" not in inside.status
    at = Guidance(TIME_CFG, FIELD, time_solver).step(_plant(beta=side * ANGLE_LIMIT), 0)
    assert at.mode == MODE_STOP and "jackknife" in at.status
    assert f"±{math.degrees(ANGLE_LIMIT):.1f} deg" in at.status


def test_a_non_finite_beta_is_a_bad_state_not_a_jackknife(solver: BaselineSolver) -> None:
    with pytest.raises(ValueError, match="beta is not finite"):
        Guidance(CFG, FIELD, solver).step(_plant(beta=math.nan), 0)


def _standing(solver: BaselineSolver, speed: float, reference: np.ndarray) -> Guidance:
    return Guidance(CFG, reference, StandingPlans(solver, speed))


def test_a_plan_that_stands_still_for_stall_s_is_a_controlled_stop(solver: BaselineSolver) -> None:
    g = _standing(solver, 0.0, FIELD.states())
    modes = [g.step(_plant(x=1.0), k).mode for k in range(STALL_STEPS)]
    assert modes == [MODE_NMPC] * STALL_STEPS  # engaged on the path 1 m in, standing
    cmd = g.step(_plant(x=1.0), STALL_STEPS)  # 10 s (100 steps) of standing: the stall's limit
    assert cmd.mode == MODE_STOP and "stalled at s = 1.0 m" in cmd.status, cmd.status
    assert g.stopping


def test_creeping_on_is_not_a_stall_and_a_real_speed_resets_the_count(
    solver: BaselineSolver,
) -> None:
    g = _standing(solver, 0.0, FIELD.states())
    x = 0.0
    for k in range(3 * STALL_STEPS):  # 0.6 m per 10 s: slow, but moving on
        assert g.step(_plant(x=x), k).mode == MODE_NMPC, k
        x += 0.006
    moving = _standing(solver, 0.05, FIELD.states())  # at STALL_V exactly: not a stall
    for k in range(STALL_STEPS + 5):
        assert moving.step(_plant(x=1.0), k).mode == MODE_NMPC, k


def test_standing_within_half_a_metre_of_the_path_end_is_arriving(solver: BaselineSolver) -> None:
    short = sample_path([Line(np.zeros(2), np.array([10.0, 0.0]), 1.0)], CFG.Ts).states()
    arriving = _standing(solver, 0.0, short)
    for k in range(STALL_STEPS + 5):
        assert arriving.step(_plant(x=9.6), k).mode == MODE_NMPC, k
    short_of_it = _standing(solver, 0.0, short)
    modes = [short_of_it.step(_plant(x=9.4), k).mode for k in range(STALL_STEPS + 1)]
    assert modes[-1] == MODE_STOP and modes[-2] == MODE_NMPC


def test_drift_shifts_the_time_window_and_the_path_window_alike(
    solver: BaselineSolver, time_solver: BaselineSolver
) -> None:
    """Both formulations track their window moved by -drift·t (node i is i·Ts ahead); the path
    formulation's progress is still measured on the path itself, so s̄, yaw, kappa and the
    speed cap stay as without drift."""
    drift = np.array([0.3, -0.4])
    rec = Recording(time_solver)
    Guidance(TIME_CFG, FIELD, rec).step(_plant(), 7, drift=drift)
    plain = reference_window(FIELD.states(), 7, TIME_CFG.N)
    shift = np.outer(np.arange(TIME_CFG.N + 1) * TIME_CFG.Ts, drift)
    np.testing.assert_allclose(rec.calls[0][1][:, :2], plain[:, :2] - shift, atol=1e-12)
    np.testing.assert_array_equal(rec.calls[0][1][:, 2:], plain[:, 2:])
    drifted, undrifted = Recording(solver), Recording(solver)
    g, h = Guidance(CFG, FIELD, drifted), Guidance(CFG, FIELD, undrifted)
    for k, x in enumerate((0.0, 0.05, 0.1)):
        g.step(_plant(x=x), k, drift=drift)
        h.step(_plant(x=x), k)
    shift = np.outer(np.arange(CFG.N + 1) * CFG.Ts, drift)
    for k in (0, 2):  # the first engagement and a later step, whose s̄ comes from the plan
        with_drift, without = drifted.calls[k][1], undrifted.calls[k][1]
        assert with_drift.shape == without.shape == (CFG.N + 1, 6)
        np.testing.assert_allclose(with_drift[:, :2], without[:, :2] - shift, atol=1e-12)
        np.testing.assert_allclose(with_drift[:, 2:], without[:, 2:], atol=1e-9)
        np.testing.assert_array_equal(drifted.calls[k][0], undrifted.calls[k][0])  # x0 as measured
    zero = Recording(solver)
    Guidance(CFG, FIELD, zero).step(_plant(), 0, drift=np.zeros(2))
    np.testing.assert_array_equal(zero.calls[0][1], undrifted.calls[0][1])


@pytest.mark.parametrize(
    "drift", [[1.0, 0.1], [np.nan, 0.0], [0.1], [0.1, 0.2, 0.3], ["a", 0.0], None]
)
def test_a_bad_drift_is_refused(time_solver: BaselineSolver, drift: object) -> None:
    g = Guidance(TIME_CFG, FIELD, time_solver)
    if drift is None:  # None means no drift
        assert g.step(_plant(), 0, drift=None).mode == MODE_NMPC
        return
    with pytest.raises(ValueError, match=r"drift must be 2 finite numbers \(m/s, \|drift\| <= 1\)"):
        g.step(_plant(), 0, drift=drift)


def test_a_drift_of_exactly_1_m_s_is_accepted(time_solver: BaselineSolver) -> None:
    g = Guidance(TIME_CFG, FIELD, time_solver)
    assert g.step(_plant(), 0, drift=[0.6, 0.8]).mode == MODE_NMPC


def test_reset_forgets_progress_the_lead_in_and_the_stall(solver: BaselineSolver) -> None:
    g = Guidance(CFG, FIELD, solver)
    g.step(_plant(x=-12.0, y=-6.0), 0)
    assert g.approach_m > 0.0
    g.reset()
    assert g.progress is None and g.approach_m == 0.0 and g.path is g._field_path
    g.step(_plant(x=0.0), 0)
    assert g.approach_m == 0.0 and g.progress == pytest.approx(0.0, abs=1e-9)


def test_positions_and_yaw_up_to_their_limits_are_accepted_beyond_them_refused() -> None:
    for x, y, theta in ((POSITION_LIMIT, -POSITION_LIMIT, YAW_LIMIT), (0.0, 0.0, -YAW_LIMIT)):
        validate_plant_state(_plant(x=x, y=y, theta=theta))
    beyond = POSITION_LIMIT * (1 + 1e-12)
    for x, y in ((beyond, 0.0), (0.0, -beyond)):
        with pytest.raises(ValueError, match=r"plant position .* beyond ±100000 m"):
            validate_plant_state(_plant(x=x, y=y))
    with pytest.raises(ValueError, match=r"plant theta_r = 1000.5 rad beyond ±1000 rad"):
        validate_plant_state(_plant(theta=1000.5, gamma=0.25))


def test_a_plant_state_given_as_a_list_is_checked_for_a_jackknife_too(
    solver: BaselineSolver,
) -> None:
    beta = CFG.beta_max + BETA_MARGIN + 1e-3  # inside pi/2: only the path limit stops it
    cmd = Guidance(CFG, FIELD, solver).step([0.0, 0.0, beta, 0.0, beta, 0.0], 0)
    assert cmd.mode == MODE_STOP and "jackknife" in cmd.status


def test_a_standstill_is_a_stop_record_that_does_not_latch(solver: BaselineSolver) -> None:
    g = Guidance(CFG, FIELD, solver)
    cmd = g.standstill(4, "waiting for a state")
    assert (cmd.mode, cmd.status, cmd.solve_ms, cmd.iterations) == (
        MODE_STOP,
        "waiting for a state",
        0.0,
        0,
    )
    assert cmd.step == 4 and not g.stopping
    assert g.step(_plant(), 5).mode == MODE_NMPC


@pytest.mark.parametrize("u", [[0.0, 0.0], [0.0] * 4, [[0.0, 0.0, 0.0]], 0.0])
def test_an_applied_input_of_another_shape_is_refused(solver: BaselineSolver, u: object) -> None:
    with pytest.raises(ValueError, match=r"u_applied must be 3 finite numbers"):
        Guidance(CFG, FIELD, solver).step(_plant(), 0, u_applied=u)


def test_a_lead_in_ends_along_the_path_start_not_its_end(solver: BaselineSolver) -> None:
    along = np.arange(0.0, 20.0, 0.1)  # 1 m/s at Ts: a row along +x, then one along +y
    corner = np.zeros((2 * len(along), NX))
    corner[: len(along), 0] = along
    corner[len(along) :, 0], corner[len(along) :, 1] = 20.0, along + 0.1
    corner[len(along) :, 2] = math.pi / 2
    g = Guidance(CFG, corner, solver)
    g.step(_plant(x=-12.0, y=-6.0), 0)
    half = APPROACH_ALIGN_M / 2  # on the final straight into the start, along +x (not +y)
    np.testing.assert_allclose(g.path.point(g.approach_m - half), [-half, 0.0], atol=0.02)


def test_a_stop_record_has_the_horizon_s_shapes_for_an_odd_horizon() -> None:
    odd = CFG.updated(N=9)
    cmd = Guidance(odd, FIELD, BaselineSolver(odd)).standstill(0, "at rest")
    assert cmd.x_plan.shape == (10, NX) and np.all(np.isnan(cmd.x_plan))
    assert cmd.u_plan.shape == (9, NU) and np.all(cmd.u_plan == 0.0)


def test_an_unimportable_solver_module_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    from controller import guidance

    monkeypatch.setitem(guidance.SOLVER_REGISTRY, "baseline", "controller.no_such_solver:X")
    with pytest.raises(ValueError, match="solver 'baseline' is not available"):
        guidance.make_solver(CFG)


@pytest.mark.parametrize("config", [CFG, TIME_CFG], ids=["path", "time"])
def test_the_yaw_is_taken_onto_the_reference_s_branch(
    solver: BaselineSolver, time_solver: BaselineSolver, config: NmpcConfig
) -> None:
    inner = solver if config is CFG else time_solver
    for theta, expected in (
        (2 * math.pi, 0.0),
        (2 * math.pi - 0.3, -0.3),
        (-4 * math.pi + 0.2, 0.2),
    ):
        rec = Recording(inner)
        Guidance(config, FIELD, rec).step(_plant(theta=theta), 0)
        assert rec.calls[0][0][2] == pytest.approx(expected, abs=1e-12), theta


def test_a_malformed_state_is_refused_for_its_shape_not_stopped_as_a_jackknife(
    solver: BaselineSolver,
) -> None:
    five = np.array([0.0, 0.0, 0.0, 0.0, 1.3])  # beta-like 1.3 rad at index 4, one entry short
    g = Guidance(CFG, FIELD, solver)
    with pytest.raises(ValueError, match="shape"):
        g.step(five, 0)
    assert not g.stopping


def test_a_path_formulation_named_by_a_parsed_string_has_the_path_limit(
    solver: BaselineSolver,
) -> None:
    """A config read from a file carries a string that is equal to, not the same object as, the
    literal "path": the jackknife limit must still be the path formulation's."""
    parsed = CFG.updated(reference="".join(["pa", "th"]))
    beta = math.radians(66.0)  # beyond 65 deg, inside pi/2
    cmd = Guidance(parsed, FIELD, solver).step(_plant(theta=beta, beta=beta), 0)
    assert "jackknife" in cmd.status


def _on_the_first_turn(angle: float, beta: float) -> np.ndarray:
    """The trailer axle on the paper field's first turn (centre (40, 5), R 5 m, CCW), `angle` rad
    into it, heading along the arc, with hitch angle `beta` (theta_r = theta_t + beta)."""
    polar = -math.pi / 2 + angle
    x, y = 40.0 + 5.0 * math.cos(polar), 5.0 + 5.0 * math.sin(polar)
    return _plant(x=x, y=y, theta=polar + math.pi / 2 + beta, beta=beta)


def test_a_start_inside_a_curve_joins_only_with_the_curves_hitch_angle(
    solver: BaselineSolver,
) -> None:
    """Standing inside the first turn with a straight hitch was a stall (every plan that drives
    first carries the trailer off the arc): such a start takes the lead-in from the path start;
    with the hitch at the curve's steady angle it joins where it stands."""
    needed = steady_hitch_angle(CFG.vehicle.d1, CFG.vehicle.d2, 1.0 / 5.0)
    assert math.degrees(needed) == pytest.approx(20.13, abs=0.01)  # atan(d2/R) + asin(d1/|OH|)
    fits = Guidance(CFG, FIELD, solver)
    fits.step(_on_the_first_turn(0.6, needed + math.radians(9.0)), 0)
    assert fits.approach_m == 0.0 and fits.progress == pytest.approx(40.0 + 3.0, abs=0.1)
    straight = Guidance(CFG, FIELD, solver)
    straight.step(_on_the_first_turn(0.6, 0.0), 0)
    assert straight.approach_m > 0.0  # 43 m from the path start: a lead-in, not a join
    bent_wrong = Guidance(CFG, FIELD, solver)
    bent_wrong.step(_on_the_first_turn(0.6, -needed), 0)
    assert bent_wrong.approach_m > 0.0


def test_the_steady_hitch_angle_drives_the_circle_in_the_models_kinematics() -> None:
    d1, d2 = 0.5, 1.3
    assert steady_hitch_angle(d1, d2, 0.0) == 0.0
    for kappa in (1 / 2.3, -1 / 5.0, 1 / 40.0):
        beta = steady_hitch_angle(d1, d2, kappa)
        radius = 1.0 / abs(kappa)
        rear_axle = math.sqrt(radius**2 + d2**2 - d1**2)  # its distance from the centre
        # theta_t' = theta_r' = omega: v_r sin(beta) = omega (d2 + d1 cos(beta)), v_r = omega R_A
        assert rear_axle * math.sin(abs(beta)) == pytest.approx(d2 + d1 * math.cos(beta), abs=1e-12)
        assert math.copysign(1.0, beta) == math.copysign(1.0, kappa)
