"""Arguments every component command shares: where its Zenoh session listens/connects, keys."""

from __future__ import annotations

import argparse
import logging
import signal
import threading
import time
from pathlib import Path

from contract import KeySpace, loopback
from contract.zenoh_config import ZenohEndpoints
from scenario import Scenario, load_scenario


def add_zenoh_arguments(parser: argparse.ArgumentParser, default_listen: int | None) -> None:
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
    if args.zenoh_config is not None:
        return args.zenoh_config
    if args.router:
        return ZenohEndpoints(mode="client", connect=[args.router]).to_json5()
    return loopback(args.listen, args.connect)


def key_space(args: argparse.Namespace) -> KeySpace:
    return KeySpace(prefix=args.prefix, vehicle_id=args.vehicle_id)


def wait_for_interrupt() -> None:
    """Block until Ctrl-C or SIGTERM, so a component shuts down cleanly on either."""
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        while not done.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass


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
    return load_scenario(args.scenario)
