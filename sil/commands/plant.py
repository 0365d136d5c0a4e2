"""`tractor-sil plant`: the plant side alone (FMU + virtual tractor ECU), with the controller and
the gateway running elsewhere (`tractor-sil controller`, `tractor-sil gateway`)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import can
import zenoh

from contract import ContractError
from controller.config import CONTROLLER_MODELS
from scenario import ScenarioError
from sil.commands.common import (
    add_output_arguments,
    add_scenario_argument,
    add_zenoh_arguments,
    load_scenario_arg,
    one_line,
    output_dir,
    setup_logging,
    sigterm_as_interrupt,
    zenoh_config_text,
)
from sil.runner import RunConfig, RunError, run_sil

DEFAULT_PORT = 7447


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "plant", help="run the plant FMU + virtual ECU alone, against a remote controller/gateway"
    )
    add_scenario_argument(p)
    p.add_argument(
        "--controller",
        choices=CONTROLLER_MODELS,
        help="which point starts on the path (trailer axle or front axle; default: scenario's)",
    )
    p.add_argument("--mode", choices=("lockstep", "realtime"), help="default: the scenario's")
    p.add_argument(
        "--fmu", type=Path, help="plant FMU (default: the scenario's, else the built one)"
    )
    p.add_argument("--steps", type=int, help="number of Ts steps (default: whole scenario)")
    p.add_argument("--can-interface", default="socketcan", help="python-can interface")
    p.add_argument("--can-channel", default="vcan0", help="CAN channel shared with the gateway")
    p.add_argument("--deadline", type=float, default=2.0, help="lockstep: s to wait per command")
    add_output_arguments(p)
    add_zenoh_arguments(p, default_listen=DEFAULT_PORT, user="plant")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.verbose)
    try:
        scenario = load_scenario_arg(args)
        plant_zenoh = zenoh_config_text(args)
    except (ScenarioError, ContractError) as exc:
        print(f"tractor-sil plant: {exc}", file=sys.stderr)
        return 2
    spec = scenario.spec
    config = RunConfig(
        out=output_dir(args, "plant"),
        scenario=scenario.label,
        resolved=scenario,
        controller=args.controller or spec.controller.model,
        mode=args.mode or spec.run.mode,
        layout="external",
        steps=args.steps if args.steps is not None else spec.run.steps,
        noise_std=scenario.noise_std,
        latency_steps=scenario.latency_steps,
        fmu=args.fmu,
        can_interface=args.can_interface,
        can_channel=args.can_channel,
        deadline_s=args.deadline,
        vehicle_id=args.vehicle_id,
        prefix=args.prefix,
        plant_zenoh=plant_zenoh,
        allow_remote=args.allow_remote,
        progress=not args.no_progress,
    )
    sigterm_as_interrupt()
    try:
        result = run_sil(config)
    except (RunError, ContractError, ValueError, OSError, can.CanError, zenoh.ZError) as exc:
        # e.g. CanInitializationError: the CAN hub is not up yet; ZError: a busy port
        print(f"tractor-sil plant: {one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM before the first step: nothing to keep
        print("tractor-sil plant: interrupted before the run started", file=sys.stderr)
        return 130
    print(json.dumps({"out": str(result.out), "exit": result.metrics["exit"]}))
    return 0 if result.exit_reason == "completed" else 1
