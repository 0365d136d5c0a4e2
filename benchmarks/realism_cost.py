"""Estimator + delay-compensated prediction cost per step, against the fast NMPC solve, same run.

Runs the paper-field-realistic profile in one process (sil.realistic_loop pieces) and times, per
step, (a) the EKF's receive (checks, prediction, updates) plus the prediction to the instant the
command takes effect, and (b) the fast solver's solve. Prints medians, p95 and the ratio.
Budget (issue 9): estimator + prediction <= 0.2 ms per step; the ratio is the machine-independent
figure. Runs three times, same process: the NMPC on the paper's model and cost, with the speed
feedforward only (NmpcConfig.speed_feedforward), and as the robust controller runs it (the
feedforward and the servo lags in its model, NmpcConfig.lags); prints the solve-time ratios.

    .venv/bin/python benchmarks/realism_cost.py [--steps 300]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from controller.config import NmpcConfig  # noqa: E402
from controller.delay import predict  # noqa: E402
from controller.guidance import Guidance  # noqa: E402
from controller.model import STATE_NAMES  # noqa: E402
from controller.reference import scenario_reference  # noqa: E402
from controller.sensed import SensedGuidance  # noqa: E402
from sil.actuators import Actuators  # noqa: E402
from sil.closed_loop import start_state  # noqa: E402
from sil.fmu_plant import FmuPlant  # noqa: E402
from sil.plant_node import _plant_geometry  # noqa: E402
from sil.realism import realistic  # noqa: E402
from sil.sensors import SensorSuite  # noqa: E402

IDLE_FAST_SOLVE_MS = 2.55  # NOTES.md: the fast solver's median on the paper field, idle host


class TimedSensed(SensedGuidance):
    """Times the estimator and the prediction apart from the solve inside one step."""

    def __init__(self, *args: object) -> None:
        super().__init__(*args)  # type: ignore[arg-type]
        self.estimate_ms: list[float] = []
        self.solve_ms: list[float] = []

    def step(self, readings, k, t):  # type: ignore[no-untyped-def,override]
        start = time.perf_counter()
        self.ekf.receive(readings, t)
        if self.ekf.x is not None:
            predict(self.predictor, self.history, self.ekf.x, self.ekf.t, t + 0.1)
        self.estimate_ms.append((time.perf_counter() - start) * 1e3)
        cmd = super().step((), k, t)  # readings already fused; this is the solve (+ prediction)
        self.solve_ms.append(cmd.solve_ms)
        return cmd


def _run(nmpc: NmpcConfig, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """(estimator + prediction ms, solve ms) per step after the first five."""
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
    return np.array(sensed.estimate_ms[5:]), np.array(sensed.solve_ms[5:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    args = parser.parse_args()
    paper = NmpcConfig(solver="fast", reference="time")
    lagged = realistic(paper).nmpc_config(paper)
    feedforward = paper.updated(speed_feedforward=True)
    est, solve = _run(paper, args.steps)
    _, solve_ff = _run(feedforward, args.steps)
    _, solve_lagged = _run(lagged, args.steps)
    for name, ms in (
        ("estimator + prediction", est),
        ("fast NMPC solve, the paper's", solve),
        ("fast NMPC solve, speed feedforward", solve_ff),
        (f"fast NMPC solve, feedforward + lags {lagged.lags}", solve_lagged),
    ):
        print(f"{name:52s} median {np.median(ms):.3f} ms  p95 {np.percentile(ms, 95):.3f} ms")
    ratio = np.median(est) / np.median(solve)
    print(f"ratio (median) estimator+prediction / solve: {ratio:.3f}")
    ff_ratio = np.median(solve_ff) / np.median(solve)
    print(f"ratio (median) solve with the speed feedforward / the paper's: {ff_ratio:.2f}")
    lag_ratio = np.median(solve_lagged) / np.median(solve)
    print(
        f"ratio (median) solve with feedforward + lags / the paper's: {lag_ratio:.2f} (9 vs 6 states)"
    )
    print(f"budget 0.2 ms per step: {'met' if np.median(est) <= 0.2 else 'NOT met'} (median here)")
    # On a loaded host both slow down alike; the ratio carries over to the idle solve time.
    scaled = ratio * IDLE_FAST_SOLVE_MS
    print(
        f"at the idle fast solve ({IDLE_FAST_SOLVE_MS} ms, NOTES.md) the ratio means "
        f"{scaled:.3f} ms per step: budget {'met' if scaled <= 0.2 else 'NOT met'} (estimate)"
    )


if __name__ == "__main__":
    main()
