"""`tractor-sil controller`: the NMPC Zenoh service alone (e.g. on its own machine)."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

import numpy as np
import zenoh

from contract import ContractError
from contract.zenoh_session import open_session
from controller.config import CONTROLLER_MODELS, REFERENCES, SOLVERS, NmpcConfig
from controller.reference import SCENARIOS, scenario_reference
from controller.sensed import SensingConfig
from controller.service import NmpcService
from scenario import ScenarioError
from sil.commands.common import (
    add_scenario_argument,
    add_zenoh_arguments,
    key_space,
    load_scenario_arg,
    one_line,
    setup_logging,
    wait_for_interrupt,
    zenoh_config_text,
)
from sil.gc_freeze import start_up_heap_frozen
from sil.realism import realism_for

DEFAULT_PORT = 7448


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("controller", help="run the NMPC as a Zenoh service")
    parser.add_argument("--controller", choices=CONTROLLER_MODELS, help="default: the scenario's")
    parser.add_argument("--solver", choices=SOLVERS, help="default: the scenario's")
    add_scenario_argument(parser)
    parser.add_argument("--horizon", type=int, help="N (default: the scenario's, 60)")
    parser.add_argument("--reference", choices=REFERENCES, help="NMPC formulation override")
    parser.add_argument("--v-max", type=float, help="NMPC speed bound override (m/s)")
    parser.add_argument("--allow-reverse", action="store_true")
    parser.add_argument(
        "--robust",
        choices=("on", "off"),
        help="realistic scenarios: steer by plant/measurement through the EKF (default on) or "
        "by the true plant/state (off)",
    )
    parser.add_argument(
        "--command-delay",
        type=float,
        metavar="S",
        help="robust controller: seconds from a measurement's step to its command taking effect "
        "at the valves (default: the scenario's latency; a real-time plant that applies what the "
        "ECU holds as it publishes adds one cycle)",
    )
    parser.add_argument("-v", "--verbose", action="store_true")
    add_zenoh_arguments(parser, default_listen=DEFAULT_PORT, user="controller")
    parser.set_defaults(func=run)


def _scenario(
    args: argparse.Namespace,
) -> tuple[str, NmpcConfig, np.ndarray, SensingConfig | None]:
    """Name, NMPC options, state references and the sensed controller (None: steer by the true
    state). The controller's own paper-field (the same path bit for bit, tests/scenario) needs
    no scenario file: the service starts sooner."""
    if args.scenario in SCENARIOS and args.robust is None:
        config = NmpcConfig(
            model=args.controller or "trailer",
            solver=args.solver or "fast",
            N=args.horizon if args.horizon is not None else 60,
            reference="time",  # what scenario/builtin/paper-field.toml states: the paper's
        )
        return args.scenario, config, scenario_reference(args.scenario, config.Ts).states(), None
    scenario = load_scenario_arg(args)
    if args.robust is not None and not scenario.realistic:
        raise ValueError(
            f"--robust needs a realistic scenario ([sensors] model), not {scenario.label}"
        )
    config = scenario.nmpc_config(model=args.controller, solver=args.solver, N=args.horizon)
    sensing = None
    if scenario.realistic and args.robust != "off":  # as `run` does: the profile's EKF and lags
        sensing = realism_for(scenario, config).sensing
    return scenario.label, config, scenario.reference(config.Ts).states(), sensing


def _with_command_delay(sensing: SensingConfig | None, delay: float | None) -> SensingConfig | None:
    if delay is None:
        return sensing
    if sensing is None:
        raise ValueError("--command-delay is for the robust controller (a realistic scenario)")
    return replace(sensing, command_delay_s=delay)  # validated by SensingConfig: [0, 2] s


def run(args: argparse.Namespace) -> int:
    setup_logging(args.verbose)
    try:
        label, config, reference, sensing = _scenario(args)
        sensing = _with_command_delay(sensing, args.command_delay)
        config = config.updated(
            **({} if args.reference is None else {"reference": args.reference}),
            **({} if args.v_max is None else {"v_max": args.v_max}),
            **({"allow_reverse": True} if args.allow_reverse else {}),
        )
        config = sensing.nmpc_config(config) if sensing is not None else config
        session = open_session(zenoh_config_text(args), allow_remote=args.allow_remote)
    except (ScenarioError, ContractError, ValueError, zenoh.ZError) as exc:  # ZError: busy port
        print(f"tractor-sil controller: {one_line(exc)}", file=sys.stderr)
        return 2
    try:
        try:
            service = NmpcService(
                session,
                config,
                keys=key_space(args),
                scenario=label,
                reference=reference,
                sensing=sensing,
            )
        except RuntimeError as exc:  # e.g. no C compiler for the fast solver: a failure, not input
            print(
                f"tractor-sil controller: cannot build the NMPC: {one_line(exc)}", file=sys.stderr
            )
            return 1
        with service as svc:
            announce = f"controller: serving {key_space(args).root} (Ctrl-C to stop)"
            with start_up_heap_frozen():  # no 100 ms collector pause while serving
                wait_for_interrupt(svc.failed, announce)
            if svc.failed.is_set():  # a worker ended: the token is withdrawn, exit non-zero
                print("tractor-sil controller: a worker ended; stopping", file=sys.stderr)
                return 1
    finally:
        session.close()
    return 0
