"""The guidance controller: plant state in, one safe command out, every sample.

It validates the measurement, maps it to the controller model's state, builds the reference
window, calls the selected NMPC solver and applies the failure policy: a failed or non-finite
solve never yields a command; the shifted previous plan is used instead (flagged), and after
`max_failures` consecutive failures the controller commands a controlled stop (latched until
reset): v_f and the rates ramped to 0 within the per-step rate limits.

With the path formulation (NmpcConfig.reference = "path") the guidance also tracks the
controlled point's own progress s along the path: it is measured each sample by projecting onto
the path near the previous progress (never more than a few metres ahead, so nothing is skipped)
and is node 0 of the OCP's progress state. A trailer articulation beta outside the controller's
range (or a jackknifed plant beyond ±pi/2) is a controlled stop with a logged reason.
"""

from __future__ import annotations

import importlib
import logging
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from controller.approach import dubins
from controller.config import REGISTERED_SOLVERS, NmpcConfig
from controller.model import NU, NX, STATE_NAMES, plant_to_controller
from controller.ocp import GAMMA, LAG_STATES, PHI, lag_index, ocp_arrays, reference_window
from controller.path_table import PathTable
from controller.reference import Line, ReferencePath, sample_path
from controller.solver_api import NmpcSolver, SolveResult
from controller.steady_turn import front_speed_reference, steady_hitch_angle

log = logging.getLogger(__name__)

# Solvers by name, "module:callable(config) -> NmpcSolver", imported on first use.
SOLVER_REGISTRY: dict[str, str | Callable[[NmpcConfig], NmpcSolver]] = {
    "baseline": "controller.baseline:BaselineSolver",
    "fast": "controller.fast:FastSolver",
}

POSITION_LIMIT = 1e5  # m; anything farther is a corrupt measurement, not a field
YAW_LIMIT = 1e3  # rad; the unwrapped yaw of a plausible run stays far below
ANGLE_LIMIT = math.pi / 2  # rad; |gamma|, |beta|, |phi| at or beyond this are not physical

MODE_NMPC, MODE_FALLBACK, MODE_STOP = "nmpc", "fallback", "stop"
BETA, BETA_MARGIN = 4, math.radians(5.0)  # a plant beta this far beyond beta_max is stopped
ON_PATH_M, ON_PATH_DEG = 0.3, 10.0  # a start this close to the path start needs no approach
CURVE_KAPPA = 0.01  # 1/m; a join where the path curves more needs the curve's hitch angle
APPROACH_MAX_M = 60.0  # farther from the path start: refuse (controlled stop naming why)
APPROACH_SPEED = 1.0  # m/s along the lead-in
APPROACH_RADIUS = 5.0  # m; lead-in arcs: the paper field's turns (2.2x the vehicle's minimum)
APPROACH_ALIGN_M = 4.0  # the lead-in ends with this much straight line into the path start
STALL_V = 0.05  # m/s; commanding less than this before the path end, with no progress, is a stall
STALL_S = 10.0  # s of stall before a controlled stop (an operator hold commands more: not a stall)
STALL_PROGRESS_M = 0.5  # m; less progress than this over STALL_S is a stall (creeping 5 cm/s)


def register_solver(name: str, factory: Callable[[NmpcConfig], NmpcSolver]) -> None:
    SOLVER_REGISTRY[name] = factory
    REGISTERED_SOLVERS.add(name)


def make_solver(config: NmpcConfig) -> NmpcSolver:
    entry = SOLVER_REGISTRY.get(config.solver)
    if entry is None:
        raise ValueError(f"unknown solver {config.solver!r}; known: {sorted(SOLVER_REGISTRY)}")
    if isinstance(entry, str):
        module_name, attr = entry.split(":")
        try:
            entry = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"solver {config.solver!r} is not available ({entry}): {exc}") from exc
    return entry(config)


@dataclass(frozen=True)
class Command:
    """One sample's decision. `u` is always safe to apply."""

    step: int
    u: np.ndarray  # (NU,) [v_f, omega1, omega2]
    mode: str  # "nmpc", "fallback" (shifted previous plan) or "stop" (controlled stop)
    solve_ok: bool  # this sample's solve succeeded (False also when no solve was attempted)
    status: str  # the solver's status word, or why there was no solve
    solve_ms: float
    iterations: int
    consecutive_failures: int
    x_plan: np.ndarray  # (N+1, NX) plan in the controller model's state (NaN if none)
    u_plan: np.ndarray  # (N, NU)
    progress: float = math.nan  # path formulation: measured progress s of the controlled point (m)

    @property
    def fallback(self) -> bool:
        return self.mode == MODE_FALLBACK


class Guidance:
    """The NMPC controller object used by the closed loop and the Zenoh service."""

    def __init__(
        self,
        config: NmpcConfig,
        reference: ReferencePath | np.ndarray,
        solver: NmpcSolver | None = None,
    ) -> None:
        self.config = config
        states = reference.states() if isinstance(reference, ReferencePath) else reference
        states = np.asarray(states, dtype=float)
        if states.ndim != 2 or states.shape[1] != NX or len(states) == 0:
            raise ValueError(f"reference must have shape (K>0, {NX}), got {states.shape}")
        if not np.all(np.isfinite(states)):
            raise ValueError("reference contains non-finite values")
        self.reference = states
        # the front speed each sample needs (time formulation with speed_feedforward)
        self._v_ref = (
            front_speed_reference(states, config.Ts, config.vehicle, config.model)
            if config.speed_feedforward
            else None
        )
        self.path = PathTable.from_states(states, config.Ts) if config.reference == "path" else None
        self._field_path = self.path
        self.solver = solver if solver is not None else make_solver(config)
        self._du_max = ocp_arrays(config).du_max[:NU]
        self.reset()

    def reset(self) -> None:
        """Back to rest: no plan, no failures, not stopping; the vehicle is assumed at rest."""
        self.solver.reset()
        self.u_last = np.zeros(NU)
        self._plan: SolveResult | None = None
        self._plan_age = 0
        self.failures = 0
        self.stopping = False
        self.stop_reason = ""
        self.progress: float | None = None  # path formulation: s of the controlled point
        self.path, self.approach_m = self._field_path, 0.0  # the lead-in is planned per start
        self._entry = 0.0  # progress where the first engagement joins the path
        self._s_plan: np.ndarray | None = None  # progress of the last accepted plan's nodes
        self._vs_last = 0.0  # progress rate of the last command
        self._last_point = np.zeros(2)  # controlled point at the last progress measurement
        # progress over the last STALL_S of samples that could be a stall (sliding window)
        self._stall_window: deque[float] = deque(maxlen=round(STALL_S / self.config.Ts) + 1)
        self._applied_v: float | None = None  # v_f in force this step, if the caller knows it

    def step(
        self,
        x_plant: np.ndarray,
        t: int,
        u_applied: np.ndarray | None = None,
        drift: np.ndarray | None = None,
        servos: np.ndarray | None = None,
    ) -> Command:
        """Command for step t from the plant's trailer-aware state [x_t, y_t, theta_r, gamma, beta, phi].

        u_applied: the command actually in force (default: our own last command), for Δu₀.
        drift: an estimated world-frame slide of the whole vehicle (m/s, e.g. a side slope). The
        kinematics are translation-invariant, so the slid trajectory is the model's plus drift·t:
        tracking the window shifted by -drift·t is exact, offset-free. Both formulations: node i
        is i·Ts ahead, whether its reference is a time sample or a path point at progress s̄_i.
        servos: [gamma_cmd, phi_cmd, v_act] of a lagged NMPC model (config.lags), e.g. an
        estimator's; None: the servos settled (the angles as measured, the last speed command).
        """
        try:  # an array for the jackknife check
            x = np.asarray(x_plant, dtype=float)
        except (TypeError, ValueError):  # not numeric, or ragged: validate_plant_state says so
            x = x_plant
        beta_reason = self._beta_out_of_range(x)
        if beta_reason:  # a jackknifing plant is a fault to stop on, not a bad message
            x = np.array(x, dtype=float)
            x[BETA] = 0.0
        x = validate_plant_state(x)
        if not isinstance(t, int | np.integer) or isinstance(t, bool) or t < 0:
            raise ValueError(f"step index must be an integer >= 0, got {t!r}")
        self._applied_v = None
        if u_applied is not None:
            self.u_last = validate_input(u_applied, "u_applied")
            self._applied_v = float(self.u_last[0])
        if beta_reason and not self.stopping:
            self._latch_stop(beta_reason)
        if self.stopping:
            return self._stop(int(t), f"stopping (latched): {self.stop_reason}", 0.0, 0)
        z = plant_to_controller(self.config.vehicle, self.config.model, x)
        lag = self._servo_states(x, servos)
        slide = None if drift is None else _valid_drift(drift)
        if self.path is None:
            window = reference_window(self.reference, int(t), self.config.N)
            if slide is not None:
                window = _slid(window, slide, self.config.Ts)
            if self._v_ref is not None:
                window = np.column_stack([window, _speed_window(self._v_ref, int(t), len(window))])
            z[2] += 2 * math.pi * round((window[0, 2] - z[2]) / (2 * math.pi))  # path's branch
            result = self._solve(np.concatenate([z, lag]), window, self.u_last.copy())
        else:
            result = self._solve_on_path(z, lag, slide)
        if result.ok:
            return self._accept(int(t), result)
        return self._fail(int(t), result)

    def standstill(self, t: int, status: str) -> Command:
        """A stop command (ramped within the rate limits) that does not latch: no state yet."""
        return self._stop(int(t), status, 0.0, 0)

    def _beta_out_of_range(self, x: object) -> str:
        """Why the plant's beta is beyond what the controller handles, or ''."""
        if not isinstance(x, np.ndarray) or x.shape != (NX,) or not np.isfinite(x[BETA]):
            return ""  # validate_plant_state names the problem
        beta = float(x[BETA])
        limit = ANGLE_LIMIT
        if self.config.reference == "path":
            limit = min(limit, self.config.beta_max + BETA_MARGIN)
        if abs(beta) < limit:
            return ""
        return (
            f"plant beta {math.degrees(beta):.1f} deg beyond the controller's range "
            f"±{math.degrees(limit):.1f} deg (jackknife)"
        )

    def _latch_stop(self, reason: str) -> None:
        self.stopping, self.stop_reason = True, reason
        log.warning("controlled stop: %s", reason)

    # -- path formulation -------------------------------------------------------------------
    def _plan_approach(self, z: np.ndarray) -> str:
        """On first engagement: a lead-in from an off-path start, or why not ('' if fine)."""
        path = self._field_path
        assert path is not None
        # the controlled point's heading: the trailer's, or the front wheels'
        trailer = self.config.model == "trailer"
        heading = z[2] - z[BETA] if trailer else z[2] + z[3] + z[5]
        entry = path.first_entry(z[:2], heading, ON_PATH_M, math.radians(ON_PATH_DEG))
        if entry is not None and self._fits_the_curve(z, entry):
            self._entry = entry  # standing on the path (the start, a re-engagement): join there
            return ""
        distance = float(np.linalg.norm(z[:2] - path.xy[0]))
        error = path.heading_error(0.0, heading)
        if distance > APPROACH_MAX_M:
            return (
                f"start {distance:.1f} m from the path start, heading {math.degrees(error):.0f} "
                f"deg off: beyond the approach range ({APPROACH_MAX_M:g} m)"
            )
        cfg = self.config
        radius = APPROACH_RADIUS
        yaw0 = float(path.yaw[0])
        tangent = np.array([math.cos(yaw0), math.sin(yaw0)])
        aligned = path.xy[0] - APPROACH_ALIGN_M * tangent
        speed = min(APPROACH_SPEED, float(path.speed[0]))
        # straight first: the tractor needs room to swing out before the trailer can curve
        ahead = z[:2] + APPROACH_ALIGN_M * np.array([math.cos(heading), math.sin(heading)])
        segments: list = [Line(z[:2].copy(), ahead, speed)]
        segments += dubins(ahead, heading, aligned, yaw0, radius, speed)
        segments.append(Line(aligned, path.xy[0].copy(), speed))
        self._entry = 0.0
        lead = sample_path(segments, cfg.Ts).states()
        self.path = PathTable.from_states(np.vstack([lead[:-1], self.reference]), cfg.Ts)
        self.approach_m = self.path.length - path.length  # the field part is the same chords
        log.info(
            "approach: %.1f m lead-in from %.1f m off the path start", self.approach_m, distance
        )
        return ""

    def _fits_the_curve(self, z: np.ndarray, entry: float) -> bool:
        """Whether the trailer's hitch angle suits the path's curve where it would join: from a
        start inside a curve with the hitch far from the curve's steady angle, every plan that
        drives first carries the trailer off the arc, so standing is the OCP's optimum (a stall).
        Such a start takes the lead-in from the path start instead (or its refusal)."""
        if self.config.model != "trailer":
            return True
        path = self._field_path
        assert path is not None
        kappa = float(np.interp(entry, path.s, path.kappa))
        if abs(kappa) < CURVE_KAPPA:  # on a straight a bent hitch straightens as it drives
            return True
        needed = steady_hitch_angle(self.config.vehicle.d1, self.config.vehicle.d2, kappa)
        if abs(float(z[BETA]) - needed) <= math.radians(ON_PATH_DEG):
            return True
        log.info(
            "start inside a curve at s = %.1f m (radius %.1f m) with hitch angle %.0f deg, the "
            "curve needs %.0f deg: not joining there",
            entry,
            1.0 / abs(kappa),
            math.degrees(float(z[BETA])),
            math.degrees(needed),
        )
        return False

    def _servo_states(self, x: np.ndarray, servos: np.ndarray | None) -> np.ndarray:
        """The lagged model's servo states (empty without lags)."""
        if not self.config.lagged:
            return np.zeros(0)
        if servos is None:
            return np.array([x[GAMMA], x[PHI], self.u_last[0]])
        lag = np.asarray(servos, dtype=float)
        if lag.shape != (LAG_STATES,) or not np.all(np.isfinite(lag)):
            raise ValueError(
                f"servos must be 3 finite numbers [gamma_cmd, phi_cmd, v_act], got {servos!r}"
            )
        return lag

    def _solve_on_path(
        self, z: np.ndarray, lag: np.ndarray, slide: np.ndarray | None = None
    ) -> SolveResult:
        N, Ts = self.config.N, self.config.Ts
        if self.progress is None:
            refusal = self._plan_approach(z)
            if refusal:
                return _failed(f"refused: {refusal}", N)
        path = self.path
        assert path is not None
        # first engagement: where it joins (the lead-in starts at 0)
        s0, _ = path.advance(z[:2], self.progress, self._last_point, self._entry)
        self._last_point = z[:2].copy()
        self.progress = s0
        if self._s_plan is None:
            s_bar = s0 + np.arange(N + 1) * Ts * float(path.speed_cap(s0))
        else:
            ahead = self._s_plan[1:]
            s_bar = np.concatenate([ahead, ahead[-1:] + (ahead[-1] - ahead[-2])])
            s_bar = np.maximum.accumulate(np.maximum(s_bar, s0))
            s_bar[0] = s0
        window = path.parameters(s_bar)
        if slide is not None:  # the path points the model must reach for the slid vehicle to
            window = _slid(window, slide, Ts)  # be on the path (progress stays measured on it)
        z[2] += 2 * math.pi * round((window[0, 2] - z[2]) / (2 * math.pi))  # path's branch
        x0 = np.concatenate([z, [s0], lag])
        # the progress rate is virtual: never let it start above what the cap allows
        self._vs_last = min(self._vs_last, float(window[0, 5]) + self.config.progress_dv_max)
        result = self._solve(x0, window, np.append(self.u_last, self._vs_last))
        if not result.ok or result.x_plan.shape[1] != NX + 1:
            return result
        self._s_plan = result.x_plan[:, NX].copy()
        self._vs_last = float(result.u[NU])
        return SolveResult(
            True,
            result.u[:NU].copy(),
            result.x_plan[:, :NX].copy(),
            result.u_plan[:, :NU].copy(),
            result.status,
            result.solve_ms,
            result.iterations,
        )

    # -- policy ---------------------------------------------------------------------------
    def _solve(self, z: np.ndarray, window: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        try:
            result = self.solver.solve(z, window, u_prev)
        except (RuntimeError, ArithmeticError, ValueError) as exc:
            return _failed(f"solver error: {exc}", self.config.N)
        if self.config.lagged and result.x_plan.ndim == 2:  # the plan without the servo states
            result = replace(result, x_plan=result.x_plan[:, : lag_index(self.config)])
        finite = all(np.all(np.isfinite(a)) for a in (result.u, result.x_plan, result.u_plan))
        if result.ok and not finite:
            return _failed("non-finite solution", self.config.N, result.solve_ms)
        return result

    def _accept(self, t: int, result: SolveResult) -> Command:
        self._plan, self._plan_age, self.failures = result, 0, 0
        stall = self._stalled(float(result.u[0]))
        if stall:
            self._latch_stop(stall)
            return self._stop(t, f"stopping: {stall}", result.solve_ms, result.iterations)
        return self._issue(t, result.u, MODE_NMPC, True, result)

    def _stalled(self, v_f: float) -> str:
        """Why the path formulation is stuck short of the path end, or ''. Never sit still in
        "nmpc". Stuck: under STALL_PROGRESS_M of progress in STALL_S while either the plan keeps
        standing (v_f < STALL_V, e.g. a turn tighter than the vehicle can drive) or the vehicle
        is driven (applied v_f >= STALL_V) but does not move (stuck, slipping, a dead drive).
        An operator or ECU hold (applied 0, our plan driving on) is neither: it ends by itself."""
        if self.path is None or self.progress is None:
            return ""
        ahead = self.progress < self.path.length - 0.5  # closer: arriving, not stalled
        standing_plan = v_f < STALL_V
        driven = self._applied_v is not None and self._applied_v >= STALL_V
        if not ahead or not (standing_plan or driven):
            self._stall_window.clear()
            return ""
        window = self._stall_window
        window.append(self.progress)
        if len(window) < window.maxlen or window[-1] - window[0] >= STALL_PROGRESS_M:
            return ""  # not that long yet, or slow but moving on
        at = f"stalled at s = {self.progress - self.approach_m:.1f} m: under "
        at += f"{STALL_PROGRESS_M:g} m of progress in {STALL_S:g} s, short of the path end"
        if standing_plan:
            return f"{at} (the plan stands: a turn tighter than the vehicle can follow?)"
        return f"{at} (driven at {self._applied_v:.2f} m/s but not moving: stuck or slipping?)"

    def _fail(self, t: int, result: SolveResult) -> Command:
        self.failures += 1
        if result.status.startswith("refused:"):
            self._latch_stop(result.status)
            return self._stop(t, result.status, 0.0, 0)
        if self.failures >= self.config.max_failures or self._plan is None:
            self._latch_stop(f"{self.failures} failed solve(s): {result.status}")
            return self._stop(
                t,
                f"stop after {self.failures} failure(s): {result.status}",
                result.solve_ms,
                result.iterations,
            )
        self._plan_age += 1
        plan = self._plan
        age = min(self._plan_age, self.config.N - 1)
        u = _rate_limited(plan.u_plan[age], self.u_last, self._du_max)
        x_plan = np.vstack([plan.x_plan[age:], np.repeat(plan.x_plan[-1:], age, axis=0)])
        u_plan = np.vstack([plan.u_plan[age:], np.repeat(plan.u_plan[-1:], age, axis=0)])
        shifted = SolveResult(
            False, u, x_plan, u_plan, result.status, result.solve_ms, result.iterations
        )
        return self._issue(t, u, MODE_FALLBACK, False, shifted)

    def _stop(self, t: int, status: str, solve_ms: float, iterations: int) -> Command:
        u = _rate_limited(np.zeros(NU), self.u_last, self._du_max)
        N = self.config.N
        record = SolveResult(
            False, u, np.full((N + 1, NX), np.nan), np.zeros((N, NU)), status, solve_ms, iterations
        )
        return self._issue(t, u, MODE_STOP, False, record)

    def _issue(self, t: int, u: np.ndarray, mode: str, ok: bool, r: SolveResult) -> Command:
        self.u_last = np.array(u, dtype=float)
        return Command(
            t,
            self.u_last.copy(),
            mode,
            ok,
            r.status,
            r.solve_ms,
            r.iterations,
            self.failures,
            r.x_plan,
            r.u_plan,
            math.nan if self.progress is None else self.progress - self.approach_m,
        )


def _valid_drift(drift: np.ndarray) -> np.ndarray:
    try:
        w = np.asarray(drift, dtype=float)
    except (TypeError, ValueError):
        w = np.array([np.nan])
    if w.shape != (2,) or not np.all(np.isfinite(w)) or np.hypot(*w) > 1.0:
        raise ValueError(f"drift must be 2 finite numbers (m/s, |drift| <= 1), got {drift!r}")
    return w


def _slid(window: np.ndarray, drift: np.ndarray, Ts: float) -> np.ndarray:
    """The window's positions moved by -drift·t, node i at t = i·Ts (a copy)."""
    shifted = window.copy()
    shifted[:, 0:2] -= np.outer(np.arange(len(window)) * Ts, drift)
    return shifted


def _speed_window(v_ref: np.ndarray, t: int, nodes: int) -> np.ndarray:
    """v_ref of the window's nodes, indexed like reference_window (past the end: the last, 0)."""
    return v_ref[np.minimum(np.arange(t, t + nodes), len(v_ref) - 1)]


def _rate_limited(target: np.ndarray, last: np.ndarray, du_max: np.ndarray) -> np.ndarray:
    return last + np.clip(target - last, -du_max, du_max)


def _failed(status: str, N: int, solve_ms: float = 0.0) -> SolveResult:
    return SolveResult(
        False,
        np.full(NU, np.nan),
        np.full((N + 1, NX), np.nan),
        np.full((N, NU), np.nan),
        status,
        solve_ms,
        0,
    )


def validate_plant_state(x_plant: np.ndarray) -> np.ndarray:
    """The plant's 6-vector, or a ValueError naming what is wrong with it."""
    try:
        x = np.asarray(x_plant, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"plant state is not numeric: {exc}") from exc
    if x.shape != (NX,):
        raise ValueError(f"plant state must have shape ({NX},) {STATE_NAMES}, got {x.shape}")
    for name, value in zip(STATE_NAMES, x, strict=True):
        if not math.isfinite(value):
            raise ValueError(f"plant state {name} is not finite: {value}")
    if np.any(np.abs(x[:2]) > POSITION_LIMIT):
        raise ValueError(f"plant position {x[:2]} beyond ±{POSITION_LIMIT:g} m")
    if abs(x[2]) > YAW_LIMIT:
        raise ValueError(f"plant theta_r = {x[2]} rad beyond ±{YAW_LIMIT:g} rad")
    for i in (3, 4, 5):
        if abs(x[i]) >= ANGLE_LIMIT:
            raise ValueError(f"plant {STATE_NAMES[i]} = {x[i]:.4g} rad is beyond ±pi/2")
    return x


def validate_input(u: np.ndarray, name: str = "u") -> np.ndarray:
    try:
        arr = np.asarray(u, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} is not numeric: {exc}") from exc
    if arr.shape != (NU,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be {NU} finite numbers [v_f, omega1, omega2], got {u!r}")
    return arr
