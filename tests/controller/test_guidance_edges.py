"""Guidance edges the full mutation run of controller/guidance.py found untested, with the real
baseline solver of test_guidance_path_units (N = 10): the on-path start tolerance, the stall
window, the lead-in's geometry, the controlled point's heading by model, the yaw's branch, the
path formulation's solves and the records of stops and failures, input and reference checks.
Solver wrappers only record what the guidance asks or rewrite one real answer."""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest
from test_guidance_path_units import (
    CFG,
    FIELD,
    STALL_STEPS,
    TIME_CFG,
    StandingPlans,
    _on_the_first_turn,
    _plant,
)

from controller.baseline import BaselineSolver
from controller.config import NmpcConfig
from controller.guidance import (
    APPROACH_ALIGN_M,
    MODE_FALLBACK,
    MODE_NMPC,
    MODE_STOP,
    Command,
    Guidance,
    steady_hitch_angle,
    validate_input,
    validate_plant_state,
)
from controller.model import NU, NX, controller_to_plant
from controller.reference import Arc, Line, sample_path
from controller.solver_api import SolveResult
from controller.steady_turn import front_speed_reference


@pytest.fixture(scope="module")
def solver() -> BaselineSolver:
    return BaselineSolver(CFG)


@pytest.fixture(scope="module")
def time_solver() -> BaselineSolver:
    return BaselineSolver(TIME_CFG)


@pytest.mark.parametrize(
    ("y", "heading_deg", "approach"),
    [(0.29, 0.0, False), (0.31, 0.0, True), (0.0, 9.5, False), (0.0, 10.5, True)],
)
def test_a_start_within_0_3_m_and_10_deg_of_the_path_start_needs_no_approach(
    solver: BaselineSolver, y: float, heading_deg: float, approach: bool
) -> None:
    g = Guidance(CFG, FIELD, solver)
    g.step(_plant(y=y, theta=math.radians(heading_deg)), 0)
    assert (g.approach_m > 0.0) is approach


def test_the_stall_stop_comes_after_10_s_of_standing_not_sooner(solver: BaselineSolver) -> None:
    """docs: 10 s at under 5 cm/s with under 0.5 m of progress is a stall (CFG.Ts = 0.1 s)."""
    assert CFG.Ts == 0.1
    g = Guidance(CFG, FIELD.states(), StandingPlans(solver, 0.0))
    modes = [g.step(_plant(x=1.0), k).mode for k in range(100)]
    assert set(modes) == {MODE_NMPC}  # 9.9 s of standing: not yet
    assert g.step(_plant(x=1.0), 100).mode == MODE_STOP


def test_a_guidance_command_is_frozen(solver: BaselineSolver) -> None:
    cmd = Guidance(CFG, FIELD, solver).step(_plant(), 0)
    with pytest.raises(AttributeError):
        cmd.mode = MODE_STOP  # type: ignore[misc]


# -- from the full mutation run: inputs, references, step indices --------------------------------


def test_angles_just_inside_pi_half_are_physical_states() -> None:
    inside = math.pi / 2 - 1e-9
    validate_plant_state(_plant(gamma=inside, beta=-inside, phi=inside))


@pytest.mark.parametrize(
    ("state", "message"),
    [
        (_plant(theta=2e5), r"plant theta_r = 200000.0 rad beyond ±1000 rad"),  # not a position
        (_plant(x=2e5, y=7.0, theta=0.5), re.escape(f"plant position {np.array([2e5, 7.0])} ")),
    ],
)
def test_a_yaw_is_not_a_position_and_the_position_message_shows_x_and_y(
    state: np.ndarray, message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        validate_plant_state(state)


@pytest.mark.parametrize(
    "state",
    [
        ["a"] * 5,
        ["a", 0, 0, 0, 0, 0],  # six entries: was numpy's own ValueError
        [{}] * 6,  # was a raw TypeError
        [[1.0, 2.0], [3.0]] * 3,  # ragged: numpy cannot even take its shape
        ["a"] * 7,
        {"x": 1.0},
        [[0.0] * 6] * 2,
    ],
)
def test_a_non_numeric_plant_state_of_any_shape_is_named_so(
    solver: BaselineSolver, state: object
) -> None:
    g = Guidance(CFG, FIELD, solver)
    with pytest.raises(ValueError, match=r"plant state (is not numeric|must have shape)"):
        g.step(state, 0)  # type: ignore[arg-type]
    assert not g.stopping


@pytest.mark.parametrize("u", [["a", 0, 0], {"v": 1.0}, object()])
def test_a_non_numeric_input_is_named_so(u: object) -> None:
    with pytest.raises(ValueError, match="u_applied is not numeric"):
        validate_input(u, "u_applied")  # type: ignore[arg-type]


@pytest.mark.parametrize("state", [np.zeros(3), np.zeros((2, NX)), np.zeros((NX, 2)), np.zeros(0)])
def test_a_short_or_two_dimensional_state_is_refused_for_its_shape(
    solver: BaselineSolver, state: np.ndarray
) -> None:
    """The jackknife check reads beta (index 4) only from a 6-vector: anything else is refused
    by the state check, never an IndexError."""
    with pytest.raises(ValueError, match="shape"):
        Guidance(CFG, FIELD, solver).step(state, 0)


@pytest.mark.parametrize(
    "reference",
    [np.zeros((0, NX)), np.zeros(NX), np.zeros((3, NX, 2)), np.zeros((10, NX + 1))],
    ids=["empty", "one-dimensional", "three-dimensional", "seven-columns"],
)
def test_a_reference_of_another_shape_is_refused(
    time_solver: BaselineSolver, reference: np.ndarray
) -> None:
    with pytest.raises(ValueError, match=r"reference must have shape \(K>0, 6\)"):
        Guidance(TIME_CFG, reference, time_solver)


def test_a_one_sample_reference_is_a_reference(time_solver: BaselineSolver) -> None:
    g = Guidance(TIME_CFG, np.zeros((1, NX)), time_solver)
    assert g.step(_plant(), 0).mode == MODE_NMPC


@pytest.mark.parametrize("config", [CFG, TIME_CFG], ids=["path", "time"])
def test_a_negative_step_index_is_refused_in_both_formulations(
    solver: BaselineSolver, time_solver: BaselineSolver, config: NmpcConfig
) -> None:
    g = Guidance(config, FIELD, solver if config is CFG else time_solver)
    with pytest.raises(ValueError, match="step index must be an integer >= 0, got -1"):
        g.step(_plant(), -1)


# -- the controlled point's heading and the curve fit: model names, indices -----------------------

PARSED_TRAILER = "".join(["trai", "ler"])  # equal to "trailer", not the interned literal


def test_a_trailer_model_named_by_a_parsed_string_controls_the_trailer(
    solver: BaselineSolver,
) -> None:
    parsed = CFG.updated(model=PARSED_TRAILER)
    on = Guidance(parsed, FIELD, solver)  # the trailer on the row's heading, the tractor 0.4 off
    on.step(_plant(theta=0.4, beta=0.4), 0)
    assert on.approach_m == 0.0
    straight = Guidance(parsed, FIELD, solver)  # in the turn with a straight hitch: no join
    straight.step(_on_the_first_turn(0.6, 0.0), 0)
    assert straight.approach_m > 0.0


@pytest.fixture(scope="module")
def tractor_solver() -> BaselineSolver:
    return BaselineSolver(CFG.updated(model="tractor"))


@pytest.mark.parametrize(
    ("z", "approach"),
    [
        ([0.0, 0.0, 0.0, 0.0, 0.3, 0.0], False),  # a bent hitch: the front wheels on the row
        ([0.0, 0.0, 0.0, 0.0, 0.0, 0.3], True),  # phi turns the front wheels 17 deg off
    ],
)
def test_the_front_axle_heading_ignores_beta(
    tractor_solver: BaselineSolver, z: list[float], approach: bool
) -> None:
    cfg = CFG.updated(model="tractor")
    g = Guidance(cfg, FIELD, tractor_solver)
    g.step(controller_to_plant(cfg.vehicle, "tractor", np.array(z)), 0)
    assert (g.approach_m > 0.0) is approach


def test_the_tractor_model_joins_inside_a_curve_whatever_its_hitch_angle(
    tractor_solver: BaselineSolver,
) -> None:
    """The curve's steady hitch angle is a trailer matter: the front axle on the first turn,
    heading along it, with a straight hitch joins where it stands."""
    cfg = CFG.updated(model="tractor")
    polar = -math.pi / 2 + 0.6
    z = np.array([40.0 + 5.0 * math.cos(polar), 5.0 + 5.0 * math.sin(polar), 0.6, 0.0, 0.0, 0.0])
    g = Guidance(cfg, FIELD, tractor_solver)
    g.step(controller_to_plant(cfg.vehicle, "tractor", z), 0)
    assert g.approach_m == 0.0 and g.progress == pytest.approx(43.0, abs=0.1)


def _curving_start(kappa: float) -> np.ndarray:
    """10 m along +x whose first chord (dyadic: 0.125 m) has curvature `kappa` to the last bit."""
    ds = 0.125
    states = np.zeros((80, NX))
    states[:, 0] = ds * np.arange(80)
    states[1:, 2] = kappa * ds
    return states


def test_the_curve_fit_is_inclusive_at_10_deg(solver: BaselineSolver) -> None:
    """A hitch exactly 10 deg from the curve's steady angle fits; the next float beyond does not
    (a curvature whose steady angle plus 10 deg is a float: the test is exact)."""
    bound = math.radians(10.0)
    for kappa in np.linspace(0.05, 0.2, 301):
        needed = steady_hitch_angle(CFG.vehicle.d1, CFG.vehicle.d2, float(kappa))
        if (needed + bound) - needed == bound:
            break
    else:
        pytest.fail("no curvature with an exact bound")
    g = Guidance(CFG, _curving_start(float(kappa)), solver)
    assert g._field_path.kappa[0] == kappa
    beta = needed + bound
    assert g._fits_the_curve(_plant(beta=beta), 0.0)
    assert not g._fits_the_curve(_plant(beta=math.nextafter(beta, 2.0)), 0.0)


def test_a_curve_of_exactly_0_01_per_m_needs_its_hitch_angle(solver: BaselineSolver) -> None:
    """CURVE_KAPPA is where a curve starts: joining at a curvature of exactly 0.01 1/m with a
    15 deg hitch (the curve needs ~1 deg) takes a lead-in; just under it, a straight, it joins."""
    beta = math.radians(15.0)
    for kappa, joins in ((0.01, False), (0.0099, True)):
        g = Guidance(CFG, _curving_start(kappa), solver)
        assert g._field_path.kappa[0] == kappa
        g.step(_plant(theta=beta, beta=beta), 0)  # the trailer on the path start's heading
        assert (g.approach_m == 0.0) is joins


# -- the lead-in ----------------------------------------------------------------------------------

AWAY = sample_path([Line(np.array([30.0, 0.0]), np.array([60.0, 0.0]), 1.0)], CFG.Ts).states()


@pytest.mark.parametrize(("x", "refused"), [(-30.0, False), (-31.0, True)])
def test_the_approach_range_is_measured_from_the_path_start_and_includes_60_m(
    solver: BaselineSolver, x: float, refused: bool
) -> None:
    cmd = Guidance(CFG, AWAY, solver).step(_plant(x=x), 0)  # 60 m and 61 m from (30, 0)
    assert (cmd.mode == MODE_STOP) is refused, cmd.status
    assert ("61.0 m from the path start" in cmd.status) is refused


def _arc_start(speed: float = 1.0) -> np.ndarray:
    """A path that curves from its very start: R = 5 m to the left from (0, 0) heading +x."""
    arc = Arc(np.array([0.0, 5.0]), 5.0, -math.pi / 2, math.pi / 2, speed)
    return sample_path([arc], CFG.Ts).states()


def test_a_refusal_names_the_heading_error_at_the_path_start(solver: BaselineSolver) -> None:
    cmd = Guidance(CFG, _arc_start(), solver).step(_plant(x=-70.0, theta=0.5), 0)
    assert "heading 29 deg off" in cmd.status, cmd.status  # 0.5 rad off yaw 0 (1 m in: 17 deg)


def test_a_lead_in_into_a_curving_path_ends_along_its_first_heading(
    solver: BaselineSolver,
) -> None:
    g = Guidance(CFG, _arc_start(), solver)
    g.step(_plant(x=-12.0, y=-6.0), 0)
    final = (g.path.s > g.approach_m - APPROACH_ALIGN_M + 0.2) & (g.path.s < g.approach_m - 0.2)
    wrapped = np.remainder(g.path.yaw[final] + math.pi, 2 * math.pi) - math.pi
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-9)  # yaw[0], not yaw[1] (1.1 deg on)
    # the lead-in's arcs have the 5 m radius (chords: a hair more curvature)
    lead = g.path.s < g.approach_m
    assert np.max(np.abs(g.path.kappa[lead])) == pytest.approx(1 / 5.0, rel=0.01)


def test_a_lead_in_drives_at_the_path_start_s_own_speed(solver: BaselineSolver) -> None:
    """0.5 m/s over the first chord, 0.8 m/s after: the lead-in takes the first (min with 1)."""
    xs = np.concatenate([[0.0], 0.05 + 0.08 * np.arange(200)])
    states = np.zeros((len(xs), NX))
    states[:, 0] = xs
    g = Guidance(CFG, states, solver)
    assert g._field_path.speed[0] == pytest.approx(0.5) and g._field_path.speed[-1] > 0.5
    g.step(_plant(x=-10.0, y=-5.0), 0)
    lead = g.path.s < g.approach_m - 0.1
    np.testing.assert_allclose(g.path.speed[lead], 0.5, rtol=0.01)


def test_the_not_joining_log_names_the_curve_s_radius(
    solver: BaselineSolver, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.INFO, logger="controller.guidance"):
        Guidance(CFG, FIELD, solver).step(_on_the_first_turn(0.6, 0.0), 0)
    assert "(radius 5.0 m)" in caplog.text, caplog.text


# -- stalls ---------------------------------------------------------------------------------------

DYADIC = np.zeros((161, NX))  # 20 m along +x in chords of 0.125 m: progress is exact
DYADIC[:, 0] = 0.125 * np.arange(161)


def _stall_modes(
    speed: float, positions: list[float], solver: BaselineSolver, config: NmpcConfig = CFG, **kw
) -> tuple[list[str], Guidance]:
    g = Guidance(config, DYADIC, StandingPlans(solver, speed))
    modes = [g.step(_plant(x=x), k, **kw).mode for k, x in enumerate(positions)]
    return modes, g


@pytest.mark.parametrize(
    ("applied", "stalls"), [(0.0, False), (0.04, False), (0.05, True), (0.3, True)]
)
def test_driven_but_not_moving_is_a_stall_from_stall_v_on(
    solver: BaselineSolver, applied: float, stalls: bool
) -> None:
    """The plan drives (0.5 m/s), the vehicle stands at s = 2 m: a stall once the applied v_f is
    at least 5 cm/s (an operator hold below that is no stall), after 10 s (101 samples)."""
    u = np.array([applied, 0.0, 0.0])
    modes, g = _stall_modes(0.5, [2.0] * (STALL_STEPS + 1), solver, u_applied=u)
    assert modes[:-1] == [MODE_NMPC] * STALL_STEPS
    assert (modes[-1] == MODE_STOP) is stalls
    if stalls:
        assert "stalled at s = 2.0 m" in g.stop_reason
        assert f"(driven at {applied:.2f} m/s but not moving" in g.stop_reason


@pytest.mark.parametrize(
    "positions",
    [
        [2.0] + [2.25] * (STALL_STEPS - 1) + [2.5],  # 0.5 m between the window's ends: moving
        [2.0] + [2.3] * (STALL_STEPS - 1) + [2.6],  # 0.6 m overall, 0.3 m in the last 9.9 s
    ],
)
def test_the_stall_window_spans_first_to_last_sample_and_0_5_m_is_moving(
    solver: BaselineSolver, positions: list[float]
) -> None:
    modes, _ = _stall_modes(0.0, positions, solver)
    assert modes == [MODE_NMPC] * (STALL_STEPS + 1)


def test_the_stall_window_is_10_s_at_any_sample_time(solver: BaselineSolver) -> None:
    """Ts = 0.4 s: 25 intervals (an odd count) make 26 samples of standing before the stop."""
    slow = CFG.updated(Ts=0.4)
    modes, _ = _stall_modes(0.0, [2.0] * 26, solver, slow)
    assert modes == [MODE_NMPC] * 25 + [MODE_STOP]


@pytest.mark.parametrize(("x", "stalls"), [(19.5, False), (19.375, True)])
def test_arriving_starts_exactly_half_a_metre_before_the_path_end(
    solver: BaselineSolver, x: float, stalls: bool
) -> None:
    modes, _ = _stall_modes(0.0, [x] * (STALL_STEPS + 1), solver)
    assert (modes[-1] == MODE_STOP) is stalls


# -- the path formulation's solves and the records ------------------------------------------------


class Rewritten:
    """The real solver; answer i is passed through `rewrite[i]` (when given): a solver that
    reports a failure with a full plan, plans an uneven progress, or raises. Records the calls."""

    def __init__(
        self, inner: BaselineSolver, rewrite: dict[int, Callable[[SolveResult], SolveResult]]
    ):
        self.inner, self.rewrite = inner, rewrite
        self.calls: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def solve(self, x0: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        self.calls.append((x0.copy(), x_ref.copy(), u_prev.copy()))
        result = self.inner.solve(x0, x_ref, u_prev)
        change = self.rewrite.get(len(self.calls) - 1)
        return result if change is None else change(result)

    def reset(self) -> None:
        self.inner.reset()


def _reported_failure(r: SolveResult) -> SolveResult:
    return replace(r, ok=False, status="Infeasible", iterations=7)


def _raises(r: SolveResult) -> SolveResult:
    raise RuntimeError("casadi died")


def test_a_reported_failure_with_a_whole_plan_is_a_fallback_on_the_path(
    solver: BaselineSolver,
) -> None:
    rec = Rewritten(solver, {1: _reported_failure})
    g = Guidance(CFG, FIELD, rec)
    first = g.step(_plant(), 0)
    cmd = g.step(_plant(x=0.05), 1)
    assert cmd.mode == MODE_FALLBACK and not cmd.solve_ok and cmd.status == "Infeasible"
    assert cmd.iterations == 7 and cmd.consecutive_failures == 1
    np.testing.assert_allclose(cmd.x_plan[:-1], first.x_plan[1:])  # the first plan, shifted


def test_the_progress_grid_extends_by_the_plan_s_last_step(solver: BaselineSolver) -> None:
    uneven = np.append(0.1 * np.arange(CFG.N), 2.0)  # 0, 0.1, ..., 0.9, then 2.0

    def progress(r: SolveResult) -> SolveResult:
        x_plan = r.x_plan.copy()
        x_plan[:, NX] = uneven
        return replace(r, x_plan=x_plan)

    rec = Rewritten(solver, {0: progress})
    g = Guidance(CFG, FIELD, rec)
    g.step(_plant(), 0)
    g.step(_plant(x=0.05), 1)
    window = rec.calls[1][1]
    np.testing.assert_allclose(window[-2:, 4], [2.0, 3.1], atol=1e-12)  # 2.0 + (2.0 - 0.9)


def test_an_odd_horizon_plans_on_n_plus_1_progress_nodes() -> None:
    odd = CFG.updated(N=9)
    rec = Rewritten(BaselineSolver(odd), {})
    cmd = Guidance(odd, FIELD, rec).step(_plant(), 0)
    assert cmd.mode == MODE_NMPC and rec.calls[0][1].shape == (10, 6)


def test_the_progress_rate_is_capped_by_the_first_node_s_cap(solver: BaselineSolver) -> None:
    """Near the path end the cap falls along the window: the first node's counts."""
    rec = Rewritten(solver, {})
    g = Guidance(CFG, DYADIC, rec)
    g.step(_plant(x=18.5), 0)
    g._vs_last = 5.0  # far above any cap here
    g.step(_plant(x=18.5), 1)
    _, window, u_prev = rec.calls[1]
    assert window[0, 5] > window[-1, 5] + 0.1
    assert u_prev[NU] == pytest.approx(window[0, 5] + CFG.progress_dv_max, abs=1e-12)


def test_stop_and_failure_records_carry_no_solve_time_iterations_or_success(
    solver: BaselineSolver,
) -> None:
    g = Guidance(CFG, FIELD, Rewritten(solver, {1: _raises}))
    g.step(_plant(), 0)
    fallback = g.step(_plant(x=0.05), 1)
    assert fallback.mode == MODE_FALLBACK and fallback.status == "solver error: casadi died"
    assert (fallback.solve_ms, fallback.iterations, fallback.solve_ok) == (0.0, 0, False)
    g._latch_stop("test")
    latched = g.step(_plant(x=0.05), 2)
    assert latched.mode == MODE_STOP and latched.status == "stopping (latched): test"
    assert (latched.solve_ms, latched.iterations, latched.solve_ok) == (0.0, 0, False)
    first = Guidance(CFG, FIELD, Rewritten(solver, {0: _raises})).step(_plant(), 0)
    assert first.mode == MODE_STOP and first.status.startswith("stop after 1 failure(s)")
    assert (first.solve_ms, first.iterations, first.solve_ok) == (0.0, 0, False)


# -- the yaw's branch: the one nearest the window's first node ------------------------------------

TURNING = np.zeros((60, NX))  # a reference whose yaw turns 0.1 rad a step, from 4 rad
TURNING[:, 0], TURNING[:, 2] = 0.1 * np.arange(60), 4.0 + 0.1 * np.arange(60)


@pytest.mark.parametrize(
    "offset",
    [
        0.1,
        0.1 + 2 * math.pi,
        0.1 - 4 * math.pi,
        math.pi + 0.3,
        -math.pi + 0.3,
        -math.pi + 0.05,  # the first node's branch; the second node's (0.1 rad on) differs
        6 * math.pi + 0.1,
    ],
)
def test_the_time_formulation_takes_the_yaw_nearest_the_first_node(
    time_solver: BaselineSolver, offset: float
) -> None:
    rec = Rewritten(time_solver, {})
    Guidance(TIME_CFG, TURNING, rec).step(_plant(theta=4.0 + offset), 0)
    x0, window, _ = rec.calls[0]
    _assert_nearest_branch(x0[2], 4.0 + offset, window)


def _assert_nearest_branch(yaw: float, measured: float, window: np.ndarray) -> None:
    turns = (yaw - measured) / (2 * math.pi)
    assert turns == pytest.approx(round(turns), abs=1e-12)  # the same angle
    assert -math.pi < yaw - window[0, 2] <= math.pi, (yaw, window[0, 2], window[-1, 2])


@pytest.mark.parametrize("offset", [0.1 + 2 * math.pi, 0.1 + 6 * math.pi, -0.1 - 4 * math.pi])
def test_the_path_formulation_takes_the_yaw_nearest_the_first_node(
    solver: BaselineSolver, offset: float
) -> None:
    """Joining the second row (yaw pi) heading along it, the yaw measured some turns off."""
    rec = Rewritten(solver, {})
    Guidance(CFG, FIELD, rec).step(_plant(x=20.0, y=10.0, theta=math.pi + offset), 0)
    x0, window, _ = rec.calls[0]
    assert window[0, 2] == pytest.approx(math.pi)
    _assert_nearest_branch(x0[2], math.pi + offset, window)


def test_in_a_curve_the_yaw_branch_follows_the_first_node_not_the_last(
    solver: BaselineSolver,
) -> None:
    """On the first turn the window's yaw rises along the horizon; a measured yaw just over pi
    beyond the first node is taken a turn back (nearest the first node, not the second or last)."""
    needed = steady_hitch_angle(CFG.vehicle.d1, CFG.vehicle.d2, 1.0 / 5.0)
    rec = Rewritten(solver, {})
    g = Guidance(CFG, FIELD, rec)
    start = _on_the_first_turn(0.6, needed)
    g.step(start, 0)
    first = float(g.path.parameters(np.array([g.progress]))[0, 2])
    turned = start.copy()
    turned[2] = first + math.pi + 0.001  # theta_r (the hitch stays at the curve's angle)
    g.step(turned, 1)
    x0, window, _ = rec.calls[1]
    assert window[0, 2] == pytest.approx(first, abs=1e-9)
    assert window[1, 2] > first + 0.002 and window[-1, 2] > first + 0.05  # rising all along
    _assert_nearest_branch(x0[2], turned[2], window)


# -- the lagged model's servo states ---------------------------------------------------------------

LAGGED = TIME_CFG.updated(lags=(0.2, 0.3, 0.4))


@pytest.fixture(scope="module")
def lagged_solver() -> BaselineSolver:
    return BaselineSolver(LAGGED)


def test_without_servo_states_the_servos_are_taken_as_settled(
    lagged_solver: BaselineSolver,
) -> None:
    """The angles as measured, the speed servo at the applied v_f (not omega1 or omega2)."""
    rec = Rewritten(lagged_solver, {})
    g = Guidance(LAGGED, FIELD, rec)
    g.step(_plant(gamma=0.1, phi=-0.05), 0, u_applied=np.array([0.8, 0.2, -0.3]))
    np.testing.assert_array_equal(rec.calls[0][0][NX:], [0.1, -0.05, 0.8])


@pytest.mark.parametrize(
    "servos", [[0.0, 0.0], [0.0] * 4, [[0.0, 0.0, 0.0]], [0.0, math.nan, 0.0], [math.inf] * 3]
)
def test_servo_states_of_another_shape_or_not_finite_are_refused(
    lagged_solver: BaselineSolver, servos: list
) -> None:
    with pytest.raises(ValueError, match=r"servos must be 3 finite numbers"):
        Guidance(LAGGED, FIELD, lagged_solver).step(_plant(), 0, servos=np.array(servos))


def test_given_servo_states_are_what_the_solver_starts_from(lagged_solver: BaselineSolver) -> None:
    rec = Rewritten(lagged_solver, {})
    cmd = Guidance(LAGGED, FIELD, rec).step(_plant(), 0, servos=np.array([0.1, -0.05, 0.7]))
    np.testing.assert_array_equal(rec.calls[0][0][NX:], [0.1, -0.05, 0.7])
    assert cmd.x_plan.shape == (LAGGED.N + 1, NX)  # the plan without the servo states


def test_a_failed_lagged_solve_with_a_malformed_plan_is_a_fallback(
    lagged_solver: BaselineSolver,
) -> None:
    def flat(r: SolveResult) -> SolveResult:
        return replace(r, ok=False, x_plan=np.full(3, np.nan), status="Infeasible")

    g = Guidance(LAGGED, FIELD, Rewritten(lagged_solver, {1: flat}))
    g.step(_plant(), 0)
    assert g.step(_plant(), 1).mode == MODE_FALLBACK


# -- more of the policy: drift on the path, long stall windows, many failures, names --------------


@pytest.mark.parametrize("drift", [[0.3, 0.4], [0.0, 0.2], [-0.1, 0.0]])
def test_any_non_zero_drift_slides_the_path_window(
    solver: BaselineSolver, drift: list[float]
) -> None:
    """Either component alone moves the path formulation's window by -drift·t (it once only
    warned: the time formulation slid its window, the path formulation did not)."""
    drifted, plain = Rewritten(solver, {}), Rewritten(solver, {})
    Guidance(CFG, FIELD, drifted).step(_plant(), 0, drift=np.array(drift))
    Guidance(CFG, FIELD, plain).step(_plant(), 0)
    shift = np.outer(np.arange(CFG.N + 1) * CFG.Ts, drift)
    np.testing.assert_allclose(drifted.calls[0][1][:, :2], plain.calls[0][1][:, :2] - shift)
    np.testing.assert_array_equal(drifted.calls[0][1][:, 2:], plain.calls[0][1][:, 2:])


def test_a_stall_window_of_more_than_256_samples_still_ends_in_a_stop(
    solver: BaselineSolver,
) -> None:
    """Ts = 25 ms: 401 samples in 10 s (counts beyond CPython's cached small integers)."""
    fine = CFG.updated(Ts=0.025)
    modes, _ = _stall_modes(0.0, [2.0] * 401, solver, fine)
    assert modes == [MODE_NMPC] * 400 + [MODE_STOP]


def test_a_stall_after_a_lead_in_names_the_field_s_progress(solver: BaselineSolver) -> None:
    """Standing at the lead-in's start: s is negative, measured from the field path's start."""
    g = Guidance(CFG, DYADIC, StandingPlans(solver, 0.0))
    modes = [g.step(_plant(x=-5.0, y=-3.0), k).mode for k in range(STALL_STEPS + 1)]
    assert g.approach_m > 5.0 and modes[-1] == MODE_STOP
    assert f"stalled at s = {-g.approach_m:.1f} m" in g.stop_reason, g.stop_reason


class FailsAfterItsFirstPlan:
    """The real solver's first plan (its first N nodes, the last held to the horizon), then
    every solve raises: a long horizon's failure count without solving a long horizon."""

    def __init__(self, inner: BaselineSolver, N: int) -> None:
        self.inner, self.N, self.solved = inner, N, False

    def solve(self, x0: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        if self.solved:
            raise RuntimeError("solver died")
        self.solved = True
        short = self.inner.config.N
        r = self.inner.solve(x0, x_ref[: short + 1], u_prev)
        hold = self.N - short
        x_plan = np.vstack([r.x_plan, np.repeat(r.x_plan[-1:], hold, axis=0)])
        u_plan = np.vstack([r.u_plan, np.repeat(r.u_plan[-1:], hold, axis=0)])
        return replace(r, x_plan=x_plan, u_plan=u_plan)

    def reset(self) -> None:
        self.solved = False


def test_the_stop_comes_at_max_failures_beyond_256_too(time_solver: BaselineSolver) -> None:
    long = TIME_CFG.updated(N=302, max_failures=300)
    g = Guidance(long, FIELD, FailsAfterItsFirstPlan(time_solver, long.N))
    modes = [g.step(_plant(), k).mode for k in range(302)]
    assert modes == [MODE_NMPC] + [MODE_FALLBACK] * 299 + [MODE_STOP] * 2
    assert g.stop_reason.startswith("300 failed solve(s)")


def test_a_command_s_fallback_flag_reads_its_mode_by_value() -> None:
    cmd = Command(
        0,
        np.zeros(NU),
        "".join(["fall", "back"]),
        False,
        "",
        0.0,
        0,
        1,
        np.zeros((1, NX)),
        np.zeros((0, NU)),
    )
    assert cmd.fallback


@pytest.mark.parametrize("state", [np.zeros(NX + 1), np.zeros((1, NX))])
def test_a_state_longer_than_six_is_refused_for_its_shape(state: np.ndarray) -> None:
    with pytest.raises(ValueError, match=r"plant state must have shape \(6,\)"):
        validate_plant_state(state)


def test_a_path_formulation_named_by_a_parsed_string_tracks_progress(
    solver: BaselineSolver,
) -> None:
    parsed = CFG.updated(reference="".join(["pa", "th"]))
    g = Guidance(parsed, FIELD, solver)
    assert g.path is not None
    assert g.step(_plant(x=0.5), 0).progress == pytest.approx(0.5, abs=1e-9)


def test_progress_may_follow_as_far_as_the_point_moved_in_both_coordinates(
    solver: BaselineSolver,
) -> None:
    """A row along +y at x = 2: from (2, 0) to (2, 2) the point moved 2 m (not |2 - x|), so the
    progress may follow all 2 m (the cap is 1.5 x moved + 0.1 m)."""
    north = np.zeros((100, NX))
    north[:, 0], north[:, 1], north[:, 2] = 2.0, 0.1 * np.arange(100), math.pi / 2
    g = Guidance(CFG, north, solver)
    g.step(_plant(x=2.0, theta=math.pi / 2), 0)
    assert g.progress == pytest.approx(0.0, abs=1e-9)
    g.step(_plant(x=2.0, y=2.0, theta=math.pi / 2), 1)
    assert g.progress == pytest.approx(2.0, abs=1e-9)


def test_the_speed_window_holds_the_last_reference_speed_past_an_even_length_end() -> None:
    """An even number of samples (len ^ 1 is len + 1, not len - 1): past the end, every node
    takes the last sample's v_ref."""
    ff = TIME_CFG.updated(speed_feedforward=True)
    states = sample_path([Line(np.zeros(2), np.array([4.9, 0.0]), 1.0)], ff.Ts).states()
    assert len(states) % 2 == 0
    v_ref = front_speed_reference(states, ff.Ts, ff.vehicle, ff.model)
    rec = Rewritten(BaselineSolver(ff), {})
    t = len(states) - 3
    Guidance(ff, states, rec).step(states[t], t)
    nodes = np.minimum(np.arange(t, t + ff.N + 1), len(states) - 1)
    np.testing.assert_array_equal(rec.calls[0][1][:, NX], v_ref[nodes])
