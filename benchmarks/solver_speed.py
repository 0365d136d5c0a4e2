"""Baseline (IPOPT collocation) vs fast (RTI + HPIPM) NMPC on the same closed loop, one process.

Both run the paper field against the plant FMU (fmpy), trailer-aware model, one after the other.
Solve time is the wall time of solve() including Python overhead (what the guidance waits for);
for the fast solver its preparation (linearisation) and feedback (QP) phases are also reported.

    .venv/bin/python benchmarks/solver_speed.py [--steps K] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from controller.baseline import BaselineSolver  # noqa: E402
from controller.config import NmpcConfig  # noqa: E402
from controller.fast import FastSolver  # noqa: E402
from controller.guidance import Guidance  # noqa: E402
from controller.reference import scenario_reference  # noqa: E402
from controller.solver_api import SolveResult  # noqa: E402
from sil.closed_loop import metrics_for, run_closed_loop, start_state  # noqa: E402
from sil.fmu_plant import FmuPlant  # noqa: E402


class PhaseTimer:
    """Wraps the fast solver to keep its per-call preparation and feedback times."""

    def __init__(self, solver: FastSolver) -> None:
        self.solver = solver
        self.prepare_ms: list[float] = []
        self.feedback_ms: list[float] = []

    def solve(self, x0: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        result = self.solver.solve(x0, x_ref, u_prev)
        self.prepare_ms.append(self.solver.last_prepare_ms)
        self.feedback_ms.append(self.solver.last_feedback_ms)
        return result

    def reset(self) -> None:
        self.solver.reset()


def distribution(ms: list[float] | np.ndarray) -> dict[str, float]:
    a = np.asarray(ms, dtype=float)
    return {
        "median": float(np.median(a)),
        "p95": float(np.percentile(a, 95)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
        "mean": float(a.mean()),
    }


def run(name: str, solver: object, config: NmpcConfig, steps: int | None) -> dict:
    reference = scenario_reference("paper-field", config.Ts)
    x0 = start_state(config, reference)
    names = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")
    initial = dict(zip(names, map(float, x0), strict=True))
    v = config.vehicle
    params = {"L_f": v.L_f, "L_r": v.L_r, "d1": v.d1, "d2": v.d2}
    guidance = Guidance(config, reference, solver=solver)
    started = time.perf_counter()
    with FmuPlant(params=params, initial=initial) as plant:
        log = run_closed_loop(config, reference, plant, steps=steps, guidance=guidance)
    wall = time.perf_counter() - started
    arrays = log.arrays()
    metrics = metrics_for(log, reference)
    solved = arrays["mode"] == "nmpc"
    print(f"{name}: {len(arrays['time'])} steps in {wall:.1f} s")
    return {
        "solve_ms": distribution(arrays["solve_ms"][solved]),
        "failures": metrics["timing"]["failures"],
        "tracking": metrics["tracking"],
        "trailer_xy": arrays["state"][:, 0:2],
        "wall_s": wall,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=None, help="samples (default: whole field)")
    parser.add_argument("--out", type=Path, default=None, help="write the JSON summary here")
    args = parser.parse_args(argv)
    if args.steps is not None and args.steps < 1:
        parser.error("--steps must be >= 1")
    config = NmpcConfig(reference="time")
    fast = PhaseTimer(FastSolver(config.updated(solver="fast")))
    results = {
        "baseline": run("baseline", BaselineSolver(config), config, args.steps),
        "fast": run("fast", fast, config.updated(solver="fast"), args.steps),
    }
    results["fast"]["prepare_ms"] = distribution(fast.prepare_ms)
    results["fast"]["feedback_ms"] = distribution(fast.feedback_ms)
    path_gap = np.linalg.norm(
        results["baseline"].pop("trailer_xy") - results["fast"].pop("trailer_xy"), axis=1
    )
    summary = {
        "steps": args.steps,
        **results,
        "ratio_median": results["baseline"]["solve_ms"]["median"]
        / results["fast"]["solve_ms"]["median"],
        "ratio_p99": results["baseline"]["solve_ms"]["p99"] / results["fast"]["solve_ms"]["p99"],
        "agreement": {"trailer_path_gap_max_m": float(path_gap.max())},
    }
    print_summary(summary)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(summary, indent=2) + "\n")
    return 0


def print_summary(s: dict) -> None:
    rows = [
        ("baseline solve", s["baseline"]["solve_ms"]),
        ("fast solve", s["fast"]["solve_ms"]),
        ("fast prepare", s["fast"]["prepare_ms"]),
        ("fast feedback", s["fast"]["feedback_ms"]),
    ]
    print(f"{'ms':16s} {'median':>8s} {'p95':>8s} {'p99':>8s} {'max':>8s}")
    for label, d in rows:
        print(f"{label:16s} {d['median']:8.2f} {d['p95']:8.2f} {d['p99']:8.2f} {d['max']:8.2f}")
    print(f"ratio baseline/fast: median {s['ratio_median']:.1f}x, p99 {s['ratio_p99']:.1f}x")
    print(
        f"trailer path gap fast vs baseline: {s['agreement']['trailer_path_gap_max_m'] * 100:.2f} cm"
    )
    for name in ("baseline", "fast"):
        w = s[name]["tracking"]["world"]
        print(
            f"{name}: ey_straight_mid_max {w['ey_straight_mid_max'] * 100:.2f} cm, "
            f"ey_turn_max {w['ey_turn_max'] * 100:.2f} cm, "
            f"ex_max_settled {w['ex_max_settled'] * 100:.2f} cm, failures {s[name]['failures']}"
        )


if __name__ == "__main__":
    sys.exit(main())
