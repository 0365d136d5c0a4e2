"""`tractor-sil run`: the main job — a scenario through the whole FMU -> Zenoh -> NMPC -> CAN loop."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import can
import zenoh

from contract import ContractError
from controller.config import CONTROLLER_MODELS, SOLVERS
from scenario import ScenarioError
from sil.commands.closed_loop import add_path_arguments, path_options
from sil.commands.common import (
    add_output_arguments,
    add_scenario_argument,
    load_scenario_arg,
    one_line,
    output_dir,
    setup_logging,
    sigterm_as_interrupt,
)
from sil.report import write_report
from sil.runner import RunConfig, RunError, run_sil

if TYPE_CHECKING:
    from scenario import Scenario


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "run", help="run the SIL loop (default: the paper's field, trailer-aware NMPC, embedded)"
    )
    add_scenario_argument(p)
    p.add_argument(
        "--controller", choices=CONTROLLER_MODELS, help="NMPC model (default: the scenario's)"
    )
    p.add_argument("--solver", choices=SOLVERS, help="NMPC solver (default: the scenario's)")
    p.add_argument("--mode", choices=("lockstep", "realtime"), help="default: the scenario's")
    p.add_argument(
        "--layout",
        choices=("inline", "processes"),
        help="controller and gateway as threads here, or as child processes (default: scenario's)",
    )
    p.add_argument("--steps", type=int, help="number of Ts steps (default: whole scenario)")
    p.add_argument("--horizon", type=int, help="NMPC horizon N (default: the scenario's, 60)")
    p.add_argument(
        "--fmu", type=Path, help="plant FMU (default: the scenario's, else the built one)"
    )
    p.add_argument("--can-interface", default="virtual", help="python-can interface")
    p.add_argument("--can-channel", help="CAN channel (default: a fresh virtual channel)")
    p.add_argument(
        "--noise",
        type=float,
        nargs=2,
        metavar=("POS_M", "ANGLE_RAD"),
        help="std of Gaussian measurement noise on positions and on angles (default: scenario's)",
    )
    p.add_argument(
        "--latency-steps", type=int, help="the published state is K steps old (default: scenario's)"
    )
    p.add_argument(
        "--robust",
        choices=("on", "off"),
        help="realistic scenarios: the sensed controller (EKF + delay compensation, default on) "
        "or today's controller handed the true state (off)",
    )
    add_path_arguments(p)
    add_output_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.verbose)
    sigterm_as_interrupt()
    try:
        more, start, stops = path_options(args)
        scenario = load_scenario_arg(args)
        spec = scenario.spec
        if error := _realism_error(args, scenario):
            print(f"tractor-sil run: {error}", file=sys.stderr)
            return 2
        noise = (args.noise[0],) * 2 + (args.noise[1],) * 4 if args.noise else scenario.noise_std
        config = RunConfig(
            out=output_dir(args, args.controller or spec.controller.model),
            scenario=scenario.label,
            resolved=scenario,
            controller=args.controller or spec.controller.model,
            solver=args.solver or spec.controller.solver,
            mode=args.mode or spec.run.mode,
            layout=args.layout or spec.run.layout,
            steps=args.steps if args.steps is not None else spec.run.steps,
            horizon=args.horizon if args.horizon is not None else spec.controller.horizon,
            can_interface=args.can_interface,
            can_channel=args.can_channel,
            progress=not args.no_progress,
            noise_std=noise,
            latency_steps=(
                args.latency_steps if args.latency_steps is not None else scenario.latency_steps
            ),
            fmu=args.fmu,
            reference=more.get("reference"),
            v_max=more.get("v_max"),
            allow_reverse=more.get("allow_reverse", False),
            start=None if start.is_nominal else start,
            stops=stops,
            robust=args.robust != "off",
        )
        result = run_sil(config)
    except (
        RunError,
        ScenarioError,
        ContractError,
        ValueError,
        OSError,
        can.CanError,
        zenoh.ZError,
    ) as exc:
        print(f"tractor-sil run: {one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM before the first step: nothing to keep
        print("tractor-sil run: interrupted before the run started", file=sys.stderr)
        return 130
    try:
        report = write_report(result.out, result.metrics, config)
        print(report.read_text())
    except Exception as exc:  # a run that went badly may lack what the report shows
        print(f"tractor-sil run: no report: {one_line(exc)}", file=sys.stderr)
    print(f"outputs in {result.out.resolve()}")
    print(json.dumps({"exit": result.metrics["exit"]}))
    return 0 if result.exit_reason == "completed" else 1


def _realism_error(args: argparse.Namespace, scenario: Scenario) -> str | None:
    """--robust only with realistic sensors; the ideal plant's shortcuts never with them."""
    if args.robust is not None and not scenario.realistic:
        return f"--robust needs a realistic scenario ([sensors] model), not {scenario.label}"
    if scenario.realistic and (args.latency_steps or args.noise):
        return (
            "--noise / --latency-steps are the ideal plant's shortcuts; a realistic scenario "
            "models sensors and latency itself"
        )
    return None
