"""`tractor-sil configure`: send a scenario to a running controller service over `nmpc/config`.

For a controller started elsewhere (`tractor-sil controller` on another machine): its options,
vehicle, obstacles and the reference rows travel in one config change (scenario.controller_changes).
"""

from __future__ import annotations

import argparse
import sys
import time

import zenoh

from contract import ConfigMessage, ContractError, decode, encode
from contract.zenoh_session import open_session
from controller.config import CONTROLLER_MODELS, SOLVERS
from scenario import ScenarioError
from sil.commands.common import (
    add_scenario_argument,
    add_zenoh_arguments,
    key_space,
    load_scenario_arg,
    one_line,
    zenoh_config_text,
)

DEFAULT_CONNECT = 7448  # `tractor-sil controller`'s default port


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "configure", help="send a scenario to a running controller service (nmpc/config)"
    )
    add_scenario_argument(p)
    p.add_argument("--controller", choices=CONTROLLER_MODELS, help="default: the scenario's")
    p.add_argument("--solver", choices=SOLVERS, help="default: the scenario's")
    p.add_argument("--horizon", type=int, help="N (default: the scenario's)")
    p.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for the reply")
    add_zenoh_arguments(p, default_listen=None, user="configure")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from scenario.controller_changes import controller_changes

    try:
        if not 0 < args.timeout < 3600:
            raise ValueError(f"--timeout must be in (0, 3600) s, got {args.timeout}")
        scenario = load_scenario_arg(args)
        changes = controller_changes(
            scenario, model=args.controller, solver=args.solver, N=args.horizon
        )
        connect = args.connect or ([] if args.router or args.zenoh_config else [DEFAULT_CONNECT])
        args.connect = connect
        session = open_session(zenoh_config_text(args), allow_remote=args.allow_remote)
    except (ScenarioError, ContractError, ValueError, zenoh.ZError) as exc:
        print(f"tractor-sil configure: {one_line(exc)}", file=sys.stderr)
        return 2
    try:
        reply = _send(session, key_space(args).nmpc_config, changes, args.timeout)
    finally:
        session.close()
    if reply is None:
        print(
            f"tractor-sil configure: no controller answered within {args.timeout:g} s",
            file=sys.stderr,
        )
        return 1
    if not reply.ok:
        print(
            f"tractor-sil configure: refused: {one_line(ValueError(reply.error))}", file=sys.stderr
        )
        return 2
    c = reply.config
    print(
        f"controller configured for {c.get('scenario')}: {c.get('model')} / {c.get('solver')}, "
        f"N = {c.get('N')}, {len(c.get('obstacles', []))} obstacle(s), "
        f"{len(changes['reference'])} reference rows"
    )
    return 0


def _send(session: zenoh.Session, key: str, changes: dict, timeout: float) -> ConfigMessage | None:
    """The service's reply, retried while the queryable is not discovered yet."""
    payload = encode(ConfigMessage(changes=changes))
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        left = max(0.1, deadline - time.monotonic())
        for r in session.get(key, payload=payload, timeout=left):
            if r.ok is not None:
                return decode(bytes(r.ok.payload.to_bytes()), ConfigMessage)
        time.sleep(0.2)
    return None
