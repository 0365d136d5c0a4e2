"""Estimator + delay-compensated prediction cost per step, beside baselines measured in the same run.

Runs the paper-field-realistic profile in one process (sil.realistic_loop pieces) with the fast
NMPC and times, per step, (a) the EKF's receive (checks, prediction, updates) plus the
prediction to the instant the command takes effect, inside the loop, and (b) the fast solve.
Then replays that run's readings and commands through the EKF + prediction twice, alternating
step by step on the same inputs: today's implementation and the one before the buffered CasADi
calls (controller/estimator.py and delay.py of commit OLD_COMMIT, loaded from git history for
this measurement only), and a fixed numpy workload (the 12x12 algebra of one EKF step) as a
yardstick of the host's speed. Prints absolute medians, p95 and the ratios.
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
OLD_COMMIT = "fafba62"  # the EKF before the buffered calls (one DM-converting call per piece)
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


def _old_modules() -> tuple[types.ModuleType, types.ModuleType]:
    """controller/delay.py and estimator.py as of OLD_COMMIT, as modules of their own."""
    modules = []
    for name in ("delay", "estimator"):
        source = subprocess.run(
            ["git", "-C", str(REPO), "show", f"{OLD_COMMIT}:controller/{name}.py"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        source = source.replace("from controller.delay import", "from old_delay import")
        module = types.ModuleType(f"old_{name}")
        sys.modules[module.__name__] = module  # dataclasses look their module up
        exec(compile(source, f"{OLD_COMMIT}:controller/{name}.py", "exec"), module.__dict__)
        modules.append(module)
    return modules[0], modules[1]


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
    old_delay, old_estimator = _old_modules()
    new = _replayer(Ekf, Predictor, CommandHistory, sensing)
    old = _replayer(old_estimator.Ekf, old_delay.Predictor, old_delay.CommandHistory, sensing)
    times: dict[str, list[float]] = {"new": [], "old": [], "numpy": []}
    for s in steps:
        times["new"].append(new(s))
        times["old"].append(old(s))
        times["numpy"].append(_numpy_workload())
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
        (f"estimator + prediction, replay, before ({OLD_COMMIT})", replay["old"]),
        ("numpy yardstick (12x12 EKF algebra)", replay["numpy"]),
        ("fast NMPC solve, the paper's", solve),
        ("fast NMPC solve, speed feedforward", solve_ff),
        (f"fast NMPC solve, feedforward + lags {lagged.lags}", solve_lagged),
    ):
        _line(name, ms)
    new, old = np.median(replay["new"]), np.median(replay["old"])
    print(f"speed-up (median, replay) before / now: {old / new:.2f}x")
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
