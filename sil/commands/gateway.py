"""`tractor-sil gateway`: the Zenoh <-> CAN gateway alone (e.g. on the tractor's computer)."""

from __future__ import annotations

import argparse
import sys

import can
import zenoh

from contract import ContractError
from gateway.bridge import Gateway, GatewayConfig
from gateway.bus import BusConfig
from gateway.core import MAX_COMMAND_TIMEOUT_S, CoreConfig
from sil.commands.common import (
    add_zenoh_arguments,
    key_space,
    one_line,
    setup_logging,
    wait_for_interrupt,
    zenoh_config_text,
)
from sil.gc_freeze import start_up_heap_frozen

DEFAULT_PORT = 7449


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("gateway", help="run the Zenoh <-> CAN gateway alone")
    parser.add_argument(
        "--interface", default="virtual", help="python-can interface: virtual, socketcan, ..."
    )
    parser.add_argument("--channel", default="vcan0", help="CAN channel, e.g. vcan0 or can0")
    parser.add_argument("--bitrate", type=int, help="for interfaces that set it (not socketcan)")
    parser.add_argument("--clock", choices=("realtime", "lockstep"), default="realtime")
    parser.add_argument(
        "--command-timeout",
        type=float,
        default=CoreConfig.command_timeout_s,
        metavar="S",
        help="send off once no command came for this long (default %(default)s s, at most "
        f"{MAX_COMMAND_TIMEOUT_S:g} s)",
    )
    parser.add_argument(
        "--ecu-timeout",
        type=float,
        metavar="S",
        help="the ECU counts as lost (its session forgotten, off sent) after no valid "
        "ArticulatedState/EcuSession for this long (default: the DBC's TimeoutMs, 0.3 s)",
    )
    parser.add_argument(
        "--auto-reengage",
        action="store_true",
        help="SIL only: restart the engage handshake as soon as the ECU reports not engaged "
        "(default: hold off until the ECU reports off / none, i.e. its operator acknowledged)",
    )
    parser.add_argument(
        "--bus-lost-timeout",
        type=float,
        default=GatewayConfig.bus_lost_s,
        metavar="S",
        help="while the CAN bus is gone, reconnect with back-off; after this long without it "
        "withdraw alive/gateway and exit 1 (default %(default)s s)",
    )
    parser.add_argument("-v", "--verbose", action="store_true")
    add_zenoh_arguments(parser, default_listen=DEFAULT_PORT, user="gateway")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.verbose)
    try:
        config = GatewayConfig(
            keys=key_space(args),
            zenoh_config=zenoh_config_text(args),
            allow_remote=args.allow_remote,
            bus=BusConfig(args.interface, args.channel, args.bitrate),
            clock=args.clock,
            bus_lost_s=args.bus_lost_timeout,
            core=CoreConfig(
                command_timeout_s=args.command_timeout,
                auto_reengage=args.auto_reengage,
                ecu_timeout_s=args.ecu_timeout,
            ),
        )
        gateway = Gateway(config)
        gateway.start()
    except (ContractError, ValueError, can.CanError, zenoh.ZError) as exc:
        print(f"tractor-sil gateway: {one_line(exc)}", file=sys.stderr)
        return 2
    try:
        print(
            f"gateway: {args.interface}:{args.channel} <-> {config.keys.root} (Ctrl-C to stop)",
            file=sys.stderr,
        )
        with start_up_heap_frozen():  # no 100 ms collector pause in the command path
            wait_for_interrupt(gateway.failed)
        if gateway.failed.is_set():  # no bus for too long: the token is already withdrawn
            print(f"tractor-sil gateway: {gateway.failure}; stopping", file=sys.stderr)
            return 1
    finally:
        gateway.stop()
        print(f"gateway: stopped; {gateway.stats()}", file=sys.stderr)
    return 0
