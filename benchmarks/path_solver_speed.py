"""Fast solver (RTI + HPIPM): path-parametrised vs time-indexed formulation, one process.

Two closed loops on the paper field against two plant FMUs, stepped alternately (one sample of
each in turn) so both see the same machine load; solve time is the wall time of Guidance.step's
solve (Command.solve_ms). The target: path formulation within 1.5x of the time formulation.

    .venv/bin/python benchmarks/path_solver_speed.py [--steps K] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from controller.config import NmpcConfig  # noqa: E402
from controller.guidance import Guidance  # noqa: E402
from controller.model import STATE_NAMES  # noqa: E402
from controller.reference import scenario_reference  # noqa: E402
from sil.closed_loop import start_state  # noqa: E402
from sil.fmu_plant import FmuPlant  # noqa: E402

TARGET_RATIO = 1.5


def stats(ms: list[float]) -> dict[str, float]:
    a = np.asarray(ms, dtype=float)
    return {q: float(np.percentile(a, p)) for q, p in (("median", 50), ("p95", 95), ("p99", 99))}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600, help="samples per formulation")
    parser.add_argument("--out", type=Path, default=None, help="also write the figures as JSON")
    args = parser.parse_args()
    loops = {}
    for name in ("time", "path"):
        config = NmpcConfig(solver="fast", reference=name)
        reference = scenario_reference("paper-field", config.Ts)
        initial = dict(zip(STATE_NAMES, map(float, start_state(config, reference)), strict=True))
        plant = FmuPlant(initial=initial).__enter__()
        loops[name] = (config, Guidance(config, reference), plant, [], [])
    try:
        for k in range(args.steps):
            for config, guidance, plant, times, iterations in loops.values():
                cmd = guidance.step(plant.state(), k)
                if cmd.mode == "nmpc":
                    times.append(cmd.solve_ms)
                    iterations.append(cmd.iterations)
                plant.set_inputs(*(float(v) for v in cmd.u))
                plant.do_step(config.Ts)
    finally:
        for _, _, plant, _, _ in loops.values():
            plant.__exit__(None, None, None)
    result = {name: stats(loop[3]) for name, loop in loops.items()}
    for name, loop in loops.items():
        result[name]["solved"] = len(loop[3])
        result[name]["iterations_median"] = float(np.median(loop[4]))
    result["ratio_median"] = result["path"]["median"] / result["time"]["median"]
    result["ratio_p95"] = result["path"]["p95"] / result["time"]["p95"]
    result["target_ratio"] = TARGET_RATIO
    print(json.dumps(result, indent=2))
    if args.out:
        args.out.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
