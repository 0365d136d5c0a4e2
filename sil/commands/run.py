"""`tractor-sil run`: the main job — a scenario through the whole FMU -> Zenoh -> NMPC -> CAN loop."""

from __future__ import annotations

import argparse
import json
import sys

import can
import zenoh

from contract import ContractError
from controller.config import CONTROLLER_MODELS, SOLVERS
from controller.reference import SCENARIOS
from sil.commands.common import (
    add_output_arguments,
    one_line,
    output_dir,
    setup_logging,
    sigterm_as_interrupt,
)
from sil.realism import profile_for
from sil.report import write_report
from sil.runner import RunConfig, RunError, run_sil


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "run", help="run the SIL loop (default: the paper's field, trailer-aware NMPC, embedded)"
    )
    p.add_argument("--scenario", choices=SCENARIOS, default="paper-field")
    p.add_argument("--controller", choices=CONTROLLER_MODELS, default="trailer")
    p.add_argument("--solver", choices=SOLVERS, default="fast")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument(
        "--layout",
        choices=("inline", "processes"),
        default="inline",
        help="controller and gateway as threads here, or as child processes",
    )
    p.add_argument("--steps", type=int, help="number of Ts steps (default: whole scenario)")
    p.add_argument("--horizon", type=int, default=60, help="NMPC horizon N")
    p.add_argument("--can-interface", default="virtual", help="python-can interface")
    p.add_argument("--can-channel", help="CAN channel (default: a fresh virtual channel)")
    p.add_argument(
        "--noise",
        type=float,
        nargs=2,
        metavar=("POS_M", "ANGLE_RAD"),
        default=(0.0, 0.0),
        help="std of Gaussian measurement noise on positions and on angles (default none)",
    )
    p.add_argument(
        "--latency-steps", type=int, default=0, help="the published state is K steps old"
    )
    p.add_argument(
        "--robust",
        choices=("on", "off"),
        help="realistic scenarios: the sensed controller (EKF + delay compensation, default on) "
        "or today's controller handed the true state (off)",
    )
    add_output_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.verbose)
    realism = profile_for(args.scenario)
    if args.robust is not None:
        if realism is None:
            print(
                f"tractor-sil run: --robust needs a realistic scenario, not {args.scenario}",
                file=sys.stderr,
            )
            return 2
        realism = realism.with_controller(args.robust == "on")
    if realism is not None and (args.latency_steps or any(args.noise)):
        print(
            "tractor-sil run: --noise / --latency-steps are the ideal plant's shortcuts; a "
            "realistic scenario models sensors and latency itself",
            file=sys.stderr,
        )
        return 2
    out = output_dir(args, args.controller)
    config = RunConfig(
        realism=realism,
        out=out,
        scenario=args.scenario,
        controller=args.controller,
        solver=args.solver,
        mode=args.mode,
        layout=args.layout,
        steps=args.steps,
        horizon=args.horizon,
        can_interface=args.can_interface,
        can_channel=args.can_channel,
        progress=not args.no_progress,
        noise_std=(args.noise[0],) * 2 + (args.noise[1],) * 4,
        latency_steps=args.latency_steps,
    )
    sigterm_as_interrupt()
    try:
        result = run_sil(config)
    except (RunError, ContractError, ValueError, OSError, can.CanError, zenoh.ZError) as exc:
        print(f"tractor-sil run: {one_line(exc)}", file=sys.stderr)
        return 2
    try:
        report = write_report(result.out, result.metrics, config)
        print(report.read_text())
    except Exception as exc:  # a run that went badly may lack what the report shows
        print(f"tractor-sil run: no report: {one_line(exc)}", file=sys.stderr)
    print(f"outputs in {result.out.resolve()}")
    print(json.dumps({"exit": result.metrics["exit"]}))
    return 0 if result.exit_reason == "completed" else 1
