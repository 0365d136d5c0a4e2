"""`tractor-sil compare`: the same field through the whole loop with the tractor-only and the
trailer-aware NMPC, side by side (the paper's two examples): one figure and one table."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from contract import ContractError
from controller.config import SOLVERS
from scenario import ScenarioError
from sil.commands.common import (
    add_output_arguments,
    add_scenario_argument,
    load_scenario_arg,
    output_dir,
    setup_logging,
)
from sil.runner import RunConfig, RunError, run_sil

MODELS = ("tractor", "trailer")
TITLES = {
    "tractor": "tractor-only NMPC (steers the front axle)",
    "trailer": "trailer-aware NMPC (steers the trailer axle)",
}
ROWS = (
    ("world", "ey_straight_mid_max"),
    ("world", "ey_straight_max"),
    ("world", "ey_turn_max"),
    ("world", "ex_max_settled"),
    ("path", "cross_track_straight_max"),
    ("path", "cross_track_turn_max"),
    ("path", "along_track_max"),
)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("compare", help="tractor-only vs trailer-aware NMPC, side by side")
    add_scenario_argument(p)
    p.add_argument("--solver", choices=SOLVERS, help="default: the scenario's")
    p.add_argument("--steps", type=int, help="number of Ts steps (default: whole scenario)")
    add_output_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.verbose)
    out = output_dir(args, "compare")
    metrics = {}
    try:
        scenario = load_scenario_arg(args)
        spec = scenario.spec
        for model in MODELS:
            config = RunConfig(
                out=out / model,
                scenario=scenario.label,
                resolved=scenario,
                controller=model,
                solver=args.solver or spec.controller.solver,
                horizon=spec.controller.horizon,
                steps=args.steps if args.steps is not None else spec.run.steps,
                noise_std=scenario.noise_std,
                latency_steps=scenario.latency_steps,
                progress=not args.no_progress,
            )
            metrics[model] = run_sil(config).metrics
    except (RunError, ScenarioError, ContractError, ValueError, OSError) as exc:
        print(f"tractor-sil compare: {exc}", file=sys.stderr)
        return 2
    table = write_table(out, metrics)
    write_figure(out)
    print(table)
    print(f"outputs in {out.resolve()}")
    return 0


def write_table(out: Path, metrics: dict[str, dict]) -> str:
    lines = [
        "| trailer error | tractor-only NMPC | trailer-aware NMPC |",
        "|---|---|---|",
    ]
    for frame, key in ROWS:
        cells = [_cm(metrics[m]["tracking"][frame][key]) for m in MODELS]
        lines.append(f"| {key} | {cells[0]} | {cells[1]} |")
    table = "\n".join(lines) + "\n"
    (out / "compare.md").write_text(table)
    summary = {m: {"tracking": metrics[m]["tracking"], "exit": metrics[m]["exit"]} for m in MODELS}
    (out / "compare.json").write_text(json.dumps(summary, indent=2) + "\n")
    return table


def write_figure(out: Path) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(14, 6.5), sharey=True)
    for ax, model in zip(axes, MODELS, strict=True):
        d = np.load(out / model / "trajectory.npz")
        ax.plot(d["path_xy"][:, 0], d["path_xy"][:, 1], "k--", lw=1, label="reference")
        ax.plot(d["state"][:, 0], d["state"][:, 1], lw=1.6, label="trailer axle")
        ax.plot(d["front_xy"][:, 0], d["front_xy"][:, 1], lw=1, alpha=0.8, label="front axle")
        ax.set(aspect="equal", xlabel="x [m]", title=TITLES[model])
        ax.legend(loc="center", fontsize=9)
    axes[0].set_ylabel("y [m]")
    fig.tight_layout()
    png = out / "compare.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def _cm(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.1f} cm"
