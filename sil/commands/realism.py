"""`tractor-sil realism`: the issue-9 report, side by side through the whole chain."""

from __future__ import annotations

import argparse
import sys

from contract import ContractError
from sil.commands.common import add_output_arguments, output_dir, setup_logging
from sil.runner import RunError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "realism",
        help="today's vs the robust controller, ideal vs realistic plant, GNSS trouble",
    )
    p.add_argument(
        "--steps", type=int, default=340, help="Ts steps per case (default 340: the first turn)"
    )
    p.add_argument("--full", action="store_true", help="the whole field for every case")
    add_output_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.verbose)
    if not args.full and args.steps < 1:
        print("tractor-sil realism: --steps must be >= 1", file=sys.stderr)
        return 2
    from sil.realism_report import run_cases, write_report

    out = output_dir(args, "realism")
    steps = None if args.full else args.steps
    try:
        rows = run_cases(out, steps)
    except (RunError, ContractError, ValueError, OSError) as exc:
        print(f"tractor-sil realism: {exc}", file=sys.stderr)
        return 2
    print(write_report(out, rows, steps).read_text())
    return 0
