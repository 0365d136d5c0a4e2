"""The `tractor-sil` command line: each subcommand lives in its own module under sil.commands."""

from __future__ import annotations

import argparse
import importlib
import sys

# Subcommand modules, each with `register(subparsers) -> None`; the parser it adds sets `func`.
COMMAND_MODULES: tuple[str, ...] = (
    "sil.commands.fmu",
    "sil.commands.closed_loop",
    "sil.commands.controller",
    "sil.commands.configure",
    "sil.commands.gateway",
    "sil.commands.run",
    "sil.commands.faults",
    "sil.commands.plant",
    "sil.commands.compare",
    "sil.commands.realism",
    "sil.commands.scenario",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tractor-sil",
        description="Software-in-the-loop for an articulated tractor-trailer guided by NMPC.",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("tractor-sil: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
