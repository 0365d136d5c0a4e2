"""`tractor-sil closed-loop`: the NMPC against the plant FMU in one process, metrics to a directory."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from controller.config import CONTROLLER_MODELS, REFERENCES, SOLVERS
from controller.guidance import Guidance
from scenario import ScenarioError
from sil.closed_loop import metrics_for, run_closed_loop, start_state, write_outputs
from sil.commands.common import add_scenario_argument, load_scenario_arg
from sil.fmu_check import FmuCheckError, check_plant_fmu
from sil.fmu_locator import fmu_path
from sil.fmu_plant import FmuError, FmuPlant
from sil.fmu_variables import VariableNames
from sil.operator_events import OperatorStop, StartOffset, scenario_stops


def add_path_arguments(p: argparse.ArgumentParser) -> None:
    """Formulation, speed cap, start offsets and an operator stop (shared with `run`)."""
    p.add_argument(
        "--reference",
        choices=REFERENCES,
        default=None,
        help="path: progress along the path as an OCP state (default); time: the paper's "
        "time-indexed reference (reproduces the paper's numbers)",
    )
    p.add_argument("--v-max", type=float, default=None, help="NMPC speed bound v_max (m/s)")
    p.add_argument(
        "--allow-reverse", action="store_true", help="allow v_f < 0 (off by default: v_f >= 0)"
    )
    p.add_argument(
        "--start-offset", type=float, default=0.0, help="start left of the path start (m, <0 right)"
    )
    p.add_argument(
        "--start-heading", type=float, default=0.0, help="start heading from the path's (deg)"
    )
    p.add_argument("--start-beta", type=float, default=0.0, help="start articulation beta (deg)")
    p.add_argument(
        "--stop-at", type=float, default=None, help="operator stop: the ECU holds v_f = 0 from (s)"
    )
    p.add_argument("--stop-for", type=float, default=None, help="operator stop: for this long (s)")


def path_options(args: argparse.Namespace) -> tuple[dict, StartOffset, tuple[OperatorStop, ...]]:
    """NmpcConfig changes, start offset and operator stops from the shared options (ValueError)."""
    changes: dict = {}  # only what was given: the scenario's [controller] keys otherwise
    if args.reference is not None:
        changes["reference"] = args.reference
    if args.allow_reverse:
        changes["allow_reverse"] = True
    if args.v_max is not None:
        changes["v_max"] = args.v_max
    start = StartOffset(args.start_offset, args.start_heading, args.start_beta)
    if (args.stop_at is None) != (args.stop_for is None):
        raise ValueError("--stop-at and --stop-for go together")
    stops = () if args.stop_at is None else (OperatorStop(args.stop_at, args.stop_for),)
    return changes, start, stops


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "closed-loop",
        help="run the NMPC against the plant FMU in-process and write metrics.json",
        description="Closed loop NMPC vs the plant FMU (fmpy), lockstep at Ts; writes "
        "metrics.json, run.json, trajectory.npz and trajectory.csv to --out.",
    )
    add_scenario_argument(p)
    p.add_argument(
        "--controller",
        choices=CONTROLLER_MODELS,
        help="trailer-aware (paper §4.2) or tractor-only (front axle, §4.1) model "
        "(default: the scenario's, trailer)",
    )
    p.add_argument("--solver", choices=SOLVERS, help="default: the scenario's (fast)")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument(
        "--steps",
        type=int,
        default=None,
        help="number of samples (default: whole reference + 3 s stop tail)",
    )
    p.add_argument("--horizon", type=int, default=None, help="NMPC horizon N (default 60)")
    p.add_argument(
        "--fmu",
        type=Path,
        default=None,
        help="plant FMU (default: the scenario's, else the built one)",
    )
    p.add_argument("--plot", action="store_true", help="also write trajectory.png")
    add_path_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Everything is checked before --out is created: a refused command writes nothing."""
    if args.steps is not None and args.steps < 1:
        print("closed-loop: --steps must be >= 1", file=sys.stderr)
        return 2
    try:
        more, start, stops = path_options(args)
        scenario = load_scenario_arg(args)
        stops = stops or scenario_stops(scenario.spec.events)  # the command line's win
        config = scenario.nmpc_config(model=args.controller, solver=args.solver, N=args.horizon)
        config = config.updated(**more)
        reference = scenario.reference(config.Ts)
        params = scenario.plant_params()
        names = VariableNames(scenario.plant_variables)
        fmu = check_plant_fmu(args.fmu or scenario.fmu or fmu_path(2), params, names)
    except (ScenarioError, ValueError, FileNotFoundError, FmuCheckError) as exc:
        print(f"closed-loop: {exc}", file=sys.stderr)
        return 2
    x0 = start_state(config, reference, scenario.start_offset if start.is_nominal else start)
    initial = dict(
        zip(("x_t", "y_t", "theta_r", "gamma", "beta", "phi"), map(float, x0), strict=True)
    )
    steps = args.steps if args.steps is not None else scenario.spec.run.steps
    started = time.perf_counter()
    try:
        guidance = Guidance(config, reference)
        with FmuPlant(fmu, params=params, initial=initial, names=names) as plant:
            log = run_closed_loop(
                config, reference, plant, steps=steps, guidance=guidance, stops=stops
            )
    except (ValueError, FileNotFoundError, FmuError) as exc:
        print(f"closed-loop: {exc}", file=sys.stderr)
        return 2
    wall_s = time.perf_counter() - started
    metrics = metrics_for(log, reference) | {"exit": {"reason": log.exit}}
    info = {
        "scenario": scenario.label,
        "controller": config.model,
        "solver": config.solver,
        "reference": config.reference,
        "v_max": config.v_max,
        "allow_reverse": config.allow_reverse,
        "start": {
            "offset_m": start.offset_m,
            "heading_deg": start.heading_deg,
            "beta_deg": start.beta_deg,
        },
        "stops": [{"at_s": st.at_s, "stop_for_s": st.stop_for_s} for st in stops],
        "stop_reason": guidance.stop_reason,
        "N": config.N,
        "Ts": config.Ts,
        "steps": metrics["steps"],
        "wall_s": round(wall_s, 2),
        "exit": log.exit,
    }
    write_outputs(args.out, log, reference, metrics, info)
    scenario.write(args.out / "scenario.toml")
    if args.plot:
        from sil.closed_loop_plot import plot_trajectory

        plot_trajectory(
            args.out / "trajectory.npz",
            args.out / "trajectory.png",
            title=f"{scenario.name}: {config.model} model, {config.solver} solver",
        )
    print(json.dumps(metrics, indent=2))
    if log.exit != "completed":
        print(f"closed-loop: ended early at step {len(log.time)}: {log.exit}", file=sys.stderr)
        return 1
    return 0
