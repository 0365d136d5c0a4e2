"""`tractor-sil controller`: the NMPC Zenoh service alone (e.g. on its own machine)."""

from __future__ import annotations

import argparse
import sys

import zenoh

from contract import ContractError
from contract.zenoh_session import open_session
from controller.config import CONTROLLER_MODELS, SOLVERS, NmpcConfig
from controller.reference import SCENARIOS
from controller.service import NmpcService
from sil.commands.common import (
    add_zenoh_arguments,
    key_space,
    one_line,
    setup_logging,
    wait_for_interrupt,
    zenoh_config_text,
)

DEFAULT_PORT = 7448


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("controller", help="run the NMPC as a Zenoh service")
    parser.add_argument("--controller", choices=CONTROLLER_MODELS, default="trailer")
    parser.add_argument("--solver", choices=SOLVERS, default="fast")
    parser.add_argument("--scenario", choices=SCENARIOS, default="paper-field")
    parser.add_argument("--horizon", type=int, default=60, help="N (default 60)")
    parser.add_argument("-v", "--verbose", action="store_true")
    add_zenoh_arguments(parser, default_listen=DEFAULT_PORT, user="controller")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.verbose)
    try:
        config = NmpcConfig(model=args.controller, solver=args.solver, N=args.horizon)
        session = open_session(zenoh_config_text(args), allow_remote=args.allow_remote)
    except (ContractError, ValueError, zenoh.ZError) as exc:  # ZError: e.g. the port is busy
        print(f"tractor-sil controller: {one_line(exc)}", file=sys.stderr)
        return 2
    try:
        with NmpcService(session, config, keys=key_space(args), scenario=args.scenario) as svc:
            print(f"controller: serving {key_space(args).root} (Ctrl-C to stop)", file=sys.stderr)
            wait_for_interrupt(svc.failed)
            if svc.failed.is_set():  # a worker ended: the token is withdrawn, exit non-zero
                print("tractor-sil controller: a worker ended; stopping", file=sys.stderr)
                return 1
    finally:
        session.close()
    return 0
