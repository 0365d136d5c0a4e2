"""Arguments every component command shares: where its Zenoh session listens/connects, keys."""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

from contract import KeySpace, loopback
from contract.errors import ContractError
from contract.zenoh_acl import with_role_acl
from contract.zenoh_config import ZenohEndpoints, with_auth
from sil.credentials import password_from, users_in

if TYPE_CHECKING:
    from scenario import Scenario


def add_zenoh_arguments(
    parser: argparse.ArgumentParser, default_listen: int | None, user: str | None = None
) -> None:
    group = parser.add_argument_group("zenoh (loopback peers by default; multicast is always off)")
    group.add_argument(
        "--zenoh-config", type=Path, help="JSON5 zenoh config file (overrides ports)"
    )
    group.add_argument("--listen", type=int, default=default_listen, help="TCP port on 127.0.0.1")
    group.add_argument(
        "--connect", type=int, action="append", default=[], help="peer port on 127.0.0.1 (repeat)"
    )
    group.add_argument(
        "--router", help="connect as a client to this router endpoint, e.g. tcp/127.0.0.1:7447"
    )
    group.add_argument(
        "--allow-remote",
        action="store_true",
        help="allow endpoints off loopback (field links between machines)",
    )
    group.add_argument(
        "--auth-file",
        type=Path,
        help="user:password dictionary: authenticate as --zenoh-user and accept only its users",
    )
    group.add_argument(
        "--zenoh-user", default=user, help=f"user name in --auth-file (default {user})"
    )
    group.add_argument("--prefix", default="tractor", help="key prefix (default tractor)")
    group.add_argument("--vehicle-id", default="sil", help="vehicle id in the keys (default sil)")


def add_output_arguments(parser: argparse.ArgumentParser) -> None:
    """--out, --no-progress and --verbose, as every run-like command has them."""
    parser.add_argument(
        "--out", type=Path, help="output folder (default: a new folder under runs/)"
    )
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("-v", "--verbose", action="store_true")


def output_dir(args: argparse.Namespace, label: str) -> Path:
    """--out, or runs/<date-time>-<label>."""
    return args.out or Path("runs") / time.strftime(f"%Y%m%d-%H%M%S-{label}")


def zenoh_config_text(args: argparse.Namespace) -> str | Path:
    """The config to open the session with: a file, a router client, or loopback peers."""
    auth_file = getattr(args, "auth_file", None)
    if args.zenoh_config is not None:
        if auth_file is not None:
            raise ContractError(
                "--auth-file goes with --listen/--router; in --zenoh-config FILE "
                "set transport/auth/usrpwd yourself"
            )
        return args.zenoh_config
    if args.router:
        text = ZenohEndpoints(mode="client", connect=[args.router]).to_json5()
    else:
        text = loopback(args.listen, args.connect)
    if auth_file is None:
        return text
    if not args.zenoh_user:
        raise ContractError("--auth-file needs --zenoh-user")
    secret = password_from(auth_file, args.zenoh_user)
    # With the role rules: a remote authenticated as one role cannot publish another's keys.
    config = with_auth(text, args.zenoh_user, secret, str(auth_file))
    return with_role_acl(config, key_space(args), readers=users_in(auth_file))


def key_space(args: argparse.Namespace) -> KeySpace:
    return KeySpace(prefix=args.prefix, vehicle_id=args.vehicle_id)


def wait_for_interrupt(failed: threading.Event | None = None, announce: str = "") -> None:
    """Block until Ctrl-C or SIGTERM (or `failed` is set), so a component shuts down cleanly.
    `announce` goes to stderr once SIGTERM is handled (a supervisor may signal right after it)."""
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    if announce:
        print(announce, file=sys.stderr, flush=True)
    try:
        while not done.wait(0.5) and not (failed is not None and failed.is_set()):
            pass
    except KeyboardInterrupt:
        pass


def one_line(exc: BaseException) -> str:
    """An exception as one line for the terminal (zenoh and python-can errors span several)."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 300 else text[:297] + "..."


def sigterm_as_interrupt() -> None:
    """SIGTERM ends a run like Ctrl-C: the loop stops and every output is written."""

    def interrupt(*_: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)


def setup_logging(verbose: bool) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format="%(asctime)s %(name)s %(levelname)s %(message)s",
    )


def add_scenario_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scenario",
        default="paper-field",
        metavar="NAME|FILE",
        help="a built-in scenario (`tractor-sil scenarios`) or a scenario .toml file "
        "(default paper-field)",
    )


def load_scenario_arg(args: argparse.Namespace) -> Scenario:
    """The scenario of --scenario; raises ScenarioError (one line) when it cannot be used."""
    from scenario import load_scenario  # loaded on use: pydantic and shapely start slowly

    return load_scenario(args.scenario)
