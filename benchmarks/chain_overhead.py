"""What the whole loop costs beyond the NMPC solve, per step: Zenoh hops, JSON, the gateway,
cantools + E2E, the CAN bus, the virtual ECU and the FMU step.

Measured in one process, same steps, two ways (ratio printed):
  baseline  the in-process closed loop (NMPC -> FMU, no middleware): step wall time - solve time
  chain     `tractor-sil run` lockstep, inline and as processes: step wall time - solve time
Then the real-time factor of the whole paper field through the chain with the fast solver
(target >= 20x) unless --steps is given.

    .venv/bin/python benchmarks/chain_overhead.py [--steps K] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from controller.config import NmpcConfig
from controller.guidance import Guidance
from controller.model import STATE_NAMES
from controller.reference import scenario_reference
from sil.closed_loop import start_state
from sil.fmu_plant import FmuPlant
from sil.runner import RunConfig, RunContext, RunHooks, run_sil


class StepClock(RunHooks):
    def __init__(self) -> None:
        self.stamps: list[float] = []

    def on_start(self, context: RunContext) -> None:
        self.stamps.append(time.perf_counter())

    def on_step(self, k: int, context: RunContext, record: object) -> bool:
        self.stamps.append(time.perf_counter())
        return True


def direct_overhead(steps: int) -> np.ndarray:
    config = NmpcConfig(solver="fast", reference="time")
    reference = scenario_reference("paper-field", config.Ts)
    x0 = start_state(config, reference)
    guidance = Guidance(config, reference)
    overhead = []
    with FmuPlant(initial=dict(zip(STATE_NAMES, x0, strict=True))) as plant:
        for k in range(steps):
            t0 = time.perf_counter()
            cmd = guidance.step(plant.state(), k)
            plant.set_inputs(*map(float, cmd.u))
            plant.do_step(config.Ts)
            overhead.append((time.perf_counter() - t0) * 1e3 - cmd.solve_ms)
    return np.array(overhead)


def chain_overhead(steps: int, layout: str) -> tuple[np.ndarray, dict]:
    clock = StepClock()
    with tempfile.TemporaryDirectory() as tmp:
        config = RunConfig(out=Path(tmp), steps=steps, layout=layout, progress=False)
        result = run_sil(config, clock)
        solve = np.loadtxt(Path(tmp) / "trajectory.csv", delimiter=",", skiprows=1, usecols=-1)
    wall_ms = np.diff(clock.stamps) * 1e3
    return wall_ms - solve[: len(wall_ms)], result.metrics


def stats(ms: np.ndarray) -> dict[str, float]:
    ms = ms[5:]  # the first steps include JIT warm-up and Zenoh route set-up
    return {q: float(np.percentile(ms, p)) for q, p in (("median", 50), ("p95", 95), ("p99", 99))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--full", action="store_true", help="also time the whole paper field")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    direct = stats(direct_overhead(args.steps))
    results: dict[str, object] = {"steps": args.steps, "direct_overhead_ms": direct}
    print(
        f"in-process loop, beyond the solve: median {direct['median']:.3f} ms, p95 {direct['p95']:.3f} ms"
    )
    for layout in ("inline", "processes"):
        overhead, _ = chain_overhead(args.steps, layout)
        s = stats(overhead)
        results[f"{layout}_overhead_ms"] = s
        print(
            f"whole chain ({layout}), beyond the solve: median {s['median']:.3f} ms, "
            f"p95 {s['p95']:.3f} ms, p99 {s['p99']:.3f} ms "
            f"(x{s['median'] / max(direct['median'], 1e-9):.1f} the in-process loop)"
        )
    if args.full:
        with tempfile.TemporaryDirectory() as tmp:
            m = run_sil(RunConfig(out=Path(tmp), progress=False)).metrics
        rtf = m["timing"]["realtime_factor"]
        results["full_field"] = {
            "realtime_factor": rtf,
            "steps": m["steps"],
            "solve_ms": m["timing"]["solve_ms"],
        }
        print(f"whole paper field through the chain: x{rtf:.1f} real time ({m['steps']} steps)")
    if args.out:
        args.out.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
