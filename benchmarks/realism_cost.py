"""Estimator + delay-compensated prediction cost per step, beside baselines measured in the same run.

Runs the paper-field-realistic profile in one process (sil.realistic_loop pieces) with the fast
NMPC and times, per step, (a) the EKF's receive (checks, prediction, updates) plus the
prediction to the instant the command takes effect, inside the loop, and (b) the fast solve.
Then replays that run's readings and commands through the EKF + prediction three times,
alternating step by step on the same inputs: today's implementation (compiled to C), the one
before it (CasADi's virtual machine through bound buffers, commit BEFORE_COMMIT) and the first
one (one DM-converting CasADi call per piece, commit FIRST_COMMIT; both loaded from git history
for this measurement only), and a fixed numpy workload (the 12x12 algebra of one EKF step) as a
yardstick of the host's speed; then today's alone, step after step (its caches warm: what the
loop's cache misses cost). Prints absolute medians, p95 and the ratios.
Budget (issue 9): estimator + prediction <= 0.2 ms per step. Also times the fast solve with the
speed feedforward only and as the robust controller runs it (feedforward + servo lags).

    .venv/bin/python benchmarks/realism_cost.py [--steps 300]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
import types
from collections.abc import Callable
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from contract.measurement import Reading  # noqa: E402
from controller.config import NmpcConfig  # noqa: E402
from controller.delay import CommandHistory, Predictor, predict  # noqa: E402
from controller.ekf_library import library  # noqa: E402
from controller.estimator import Ekf  # noqa: E402
from controller.guidance import Guidance  # noqa: E402
from controller.model import STATE_NAMES  # noqa: E402
from controller.reference import scenario_reference  # noqa: E402
from controller.sensed import SensedGuidance, SensingConfig  # noqa: E402
from sil.actuators import Actuators  # noqa: E402
from sil.closed_loop import start_state  # noqa: E402
from sil.fmu_plant import FmuPlant  # noqa: E402
from sil.plant_node import _plant_geometry  # noqa: E402
from sil.realism import realistic  # noqa: E402
from sil.sensors import SensorSuite  # noqa: E402

IDLE_FAST_SOLVE_MS = 2.55  # NOTES.md: the fast solver's median on the paper field, idle host
BEFORE_COMMIT = "c300b20"  # the EKF before the C code: CasADi's VM through bound buffers
FIRST_COMMIT = "fafba62"  # the EKF before the buffered calls (one DM-converting call per piece)
# each commit's EKF modules, in import order
OLD_MODULES = {
    BEFORE_COMMIT: ("buffered", "delay", "kalman_update", "estimator"),
    FIRST_COMMIT: ("delay", "estimator"),
}
Step = tuple[tuple[Reading, ...], int, float, np.ndarray]


class TimedSensed(SensedGuidance):
    """Times the estimator and the prediction apart from the solve inside one step, and records
    each step's readings and command for the replay."""

    def __init__(self, *args: object) -> None:
        super().__init__(*args)  # type: ignore[arg-type]
        self.estimate_ms: list[float] = []
        self.solve_ms: list[float] = []
        self.steps: list[Step] = []

    def step(self, readings, k, t):  # type: ignore[no-untyped-def,override]
        start = time.perf_counter()
        self.ekf.receive(readings, t)
        if self.ekf.x is not None:
            predict(self.predictor, self.history, self.ekf.x, self.ekf.t, t + 0.1)
        self.estimate_ms.append((time.perf_counter() - start) * 1e3)
        cmd = super().step((), k, t)  # readings already fused; this is the solve (+ prediction)
        self.solve_ms.append(cmd.solve_ms)
        self.steps.append((readings, k, t, np.array(cmd.u)))
        return cmd


def _run(nmpc: NmpcConfig, steps: int) -> TimedSensed:
    reference = scenario_reference("paper-field", nmpc.Ts)
    realism = realistic(nmpc)
    assert realism.sensing is not None and realism.sensors is not None
    sensed = TimedSensed(Guidance(nmpc, reference), realism.sensing)
    suite = SensorSuite(realism.sensors, _plant_geometry(realism.fmu_params), nmpc.Ts)
    actuators = Actuators(realism.actuators)
    initial = dict(zip(STATE_NAMES, map(float, start_state(nmpc, reference)), strict=True))
    with FmuPlant(None, params=realism.fmu_params, initial=initial) as plant:
        for k in range(steps):
            cmd = sensed.step(suite.step(k, plant.state()), k, k * nmpc.Ts)
            plant.set_inputs(*actuators.apply(*(float(v) for v in cmd.u)))
            plant.do_step(nmpc.Ts)
    return sensed


def _old_modules(commit: str) -> dict[str, types.ModuleType]:
    """The EKF's modules as of commit, as modules of their own (importing each other)."""
    modules: dict[str, types.ModuleType] = {}
    for name in OLD_MODULES[commit]:
        source = subprocess.run(
            ["git", "-C", str(REPO), "show", f"{commit}:controller/{name}.py"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        for other in modules:
            source = source.replace(
                f"from controller.{other} import", f"from old_{commit}_{other} import"
            )
            source = source.replace(
                f"from controller import {other}", f"import old_{commit}_{other} as {other}"
            )
        module = types.ModuleType(f"old_{commit}_{name}")
        sys.modules[module.__name__] = module  # dataclasses look their module up
        exec(compile(source, f"{commit}:controller/{name}.py", "exec"), module.__dict__)
        modules[name] = module
    return modules


def _replayer(
    ekf_class: type, predictor_class: type, history_class: type, sensing: SensingConfig
) -> Callable[[Step], float]:
    """One EKF + prediction fed step by step; each call returns its ms for that step."""
    vehicle = NmpcConfig().vehicle
    history, predictor = history_class(), predictor_class(vehicle, sensing.estimator.lags)
    ekf = ekf_class(sensing.estimator, vehicle, history, predictor)
    delay = sensing.command_delay_s

    def step(s: Step) -> float:
        readings, _, t, u = s
        start = time.perf_counter()
        ekf.receive(readings, t)
        if ekf.x is not None:
            predict(predictor, history, ekf.x, ekf.t, t + delay)
        ms = (time.perf_counter() - start) * 1e3
        history.record(t + delay, u)
        return ms

    return step


def _numpy_workload() -> float:
    """ms of a fixed 12x12 EKF-sized algebra: propagation, 6-row gain, update (the yardstick)."""
    rng = np.random.default_rng(0)
    A, P, H = np.eye(12) + 0.01 * rng.standard_normal((12, 12)), np.eye(12), rng.random((6, 12))
    start = time.perf_counter()
    for _ in range(10):
        P2 = A @ P @ A.T + np.diag(np.full(12, 1e-4))
        PHt = P2 @ H.T
        K = np.linalg.solve(H @ PHt + np.eye(6), PHt.T).T
        P2 = P2 - K @ PHt.T
    return (time.perf_counter() - start) * 1e3 / 10


def _replay(steps: list[Step], sensing: SensingConfig) -> dict[str, np.ndarray]:
    replayers = {"new": _replayer(Ekf, Predictor, CommandHistory, sensing)}
    for key, commit in (("before", BEFORE_COMMIT), ("first", FIRST_COMMIT)):
        old = _old_modules(commit)
        delay, estimator = old["delay"], old["estimator"]
        replayers[key] = _replayer(estimator.Ekf, delay.Predictor, delay.CommandHistory, sensing)
    times: dict[str, list[float]] = {k: [] for k in (*replayers, "numpy")}
    for s in steps:
        for key, replay in replayers.items():
            times[key].append(replay(s))
        times["numpy"].append(_numpy_workload())
    alone = _replayer(Ekf, Predictor, CommandHistory, sensing)  # back to back: caches warm
    times["alone"] = [alone(s) for s in steps]
    return {k: np.array(v[5:]) for k, v in times.items()}


def _line(name: str, ms: np.ndarray) -> None:
    print(f"{name:56s} median {np.median(ms):.3f} ms  p95 {np.percentile(ms, 95):.3f} ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    args = parser.parse_args()
    paper = NmpcConfig(solver="fast", reference="time")
    lagged = realistic(paper).nmpc_config(paper)
    feedforward = paper.updated(speed_feedforward=True)
    run = _run(paper, args.steps)
    est, solve = np.array(run.estimate_ms[5:]), np.array(run.solve_ms[5:])
    solve_ff = np.array(_run(feedforward, args.steps).solve_ms[5:])
    solve_lagged = np.array(_run(lagged, args.steps).solve_ms[5:])
    sensing = realistic(paper).sensing
    assert sensing is not None
    replay = _replay(run.steps, sensing)
    for name, ms in (
        ("estimator + prediction, in the loop", est),
        ("estimator + prediction, replay", replay["new"]),
        ("estimator + prediction, replay alone (back to back)", replay["alone"]),
        (f"estimator + prediction, replay, before ({BEFORE_COMMIT}, CasADi VM)", replay["before"]),
        (f"estimator + prediction, replay, first ({FIRST_COMMIT})", replay["first"]),
        ("numpy yardstick (12x12 EKF algebra)", replay["numpy"]),
        ("fast NMPC solve, the paper's", solve),
        ("fast NMPC solve, speed feedforward", solve_ff),
        (f"fast NMPC solve, feedforward + lags {lagged.lags}", solve_lagged),
    ):
        _line(name, ms)
    new = np.median(replay["new"])
    before, first = np.median(replay["before"]), np.median(replay["first"])
    print(f"speed-up (median, replay) before ({BEFORE_COMMIT}) / now: {before / new:.2f}x")
    print(f"speed-up (median, replay) first ({FIRST_COMMIT}) / now: {first / new:.2f}x")
    print(f"EKF library compiled to C: {library().compiled}")
    ratio = np.median(est) / np.median(solve)
    print(f"ratio (median) estimator+prediction in the loop / solve: {ratio:.3f}")
    yardstick = new / np.median(replay["numpy"])
    print(f"ratio (median) estimator+prediction replay / numpy yardstick: {yardstick:.2f}")
    ff_ratio = np.median(solve_ff) / np.median(solve)
    print(f"ratio (median) solve with the speed feedforward / the paper's: {ff_ratio:.2f}")
    lag_ratio = np.median(solve_lagged) / np.median(solve)
    print(f"ratio (median) solve with feedforward + lags / the paper's: {lag_ratio:.2f} (9 vs 6)")
    print(
        f"budget 0.2 ms per step here (in the loop): {'met' if np.median(est) <= 0.2 else 'NOT met'}"
    )
    # On a loaded host both slow down alike; the ratio carries over to the idle solve time.
    scaled = ratio * IDLE_FAST_SOLVE_MS
    print(
        f"at the idle fast solve ({IDLE_FAST_SOLVE_MS} ms, NOTES.md) the ratio means "
        f"{scaled:.3f} ms per step: budget {'met' if scaled <= 0.2 else 'NOT met'} (estimate)"
    )


if __name__ == "__main__":
    main()
