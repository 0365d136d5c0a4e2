"""`tractor-sil faults`: inject every fault of the matrix into a running SIL loop, measure the
outcome, write DIR/faults.json; exit 1 if any row failed."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from scenario import ScenarioError
from sil.commands.common import add_scenario_argument, load_scenario_arg, setup_logging
from sil.runner import RunError, prepare_output_dir


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("faults", help="run the fault-injection matrix")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--only", action="append", help="run only this row (repeat); see --list")
    parser.add_argument("--list", action="store_true", help="list the rows and exit")
    add_scenario_argument(parser)
    parser.add_argument("-v", "--verbose", action="store_true")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from sil.faults.common import ACTIVE
    from sil.faults.matrix import ROWS, run_matrix

    if args.list:
        print("\n".join(ROWS))
        return 0
    unknown = sorted(set(args.only or ()) - set(ROWS))
    if unknown:
        print(f"tractor-sil faults: unknown row(s) {unknown}; known: {list(ROWS)}", file=sys.stderr)
        return 2
    setup_logging(args.verbose)
    try:
        ACTIVE["scenario"] = load_scenario_arg(args)
        out = prepare_output_dir(args.out)
    except (RunError, ScenarioError) as exc:
        print(f"tractor-sil faults: {exc}", file=sys.stderr)
        return 2
    rows = run_matrix(out, args.only)
    for row in rows:
        print(f"{'PASS' if row.passed else 'FAIL'}  {row.fault}")
    failed = sum(not r.passed for r in rows)
    print(f"{len(rows) - failed} passed, {failed} failed; details in {out / 'faults.json'}")
    return 1 if failed else 0
