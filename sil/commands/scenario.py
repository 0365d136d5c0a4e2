"""`tractor-sil scenarios` (the built-ins) and `tractor-sil scenario check|show FILE`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from scenario import Scenario, ScenarioError


def register(subparsers: argparse._SubParsersAction) -> None:
    listing = subparsers.add_parser("scenarios", help="list the built-in scenarios")
    listing.set_defaults(func=list_builtins)
    p = subparsers.add_parser("scenario", help="check or draw a scenario file")
    actions = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    check = actions.add_parser("check", help="validate and print the resolved scenario (TOML)")
    check.add_argument("file", metavar="NAME|FILE")
    check.set_defaults(func=check_scenario)
    show = actions.add_parser("show", help="draw field, holes, rows and route to DIR/NAME.png")
    show.add_argument("file", metavar="NAME|FILE")
    show.add_argument("--out", type=Path, required=True, help="output folder")
    show.set_defaults(func=show_scenario)


def list_builtins(args: argparse.Namespace) -> int:
    from scenario import builtin_names, load_scenario

    for name in builtin_names():
        print(f"{name:14s} {load_scenario(name).spec.description}")
    return 0


def check_scenario(args: argparse.Namespace) -> int:
    from scenario import load_scenario
    from scenario.scenario import DEFAULT_TS

    try:
        scenario = load_scenario(args.file)
        fmu = _checked_plant(scenario)
    except (ScenarioError, ValueError, OSError) as exc:
        print(f"tractor-sil scenario check: {exc}", file=sys.stderr)
        return 2
    reference = scenario.reference(DEFAULT_TS)
    print(scenario.to_toml(), end="")
    print(
        f"# ok: {len(reference)} samples ({reference.duration:.1f} s, {reference.s[-1]:.1f} m), "
        f"feasible turn radius {scenario.min_radius:.2f} m, plant FMU {fmu}",
        file=sys.stderr,
    )
    return 0


def _checked_plant(scenario: Scenario) -> Path:
    """The plant FMU with the scenario's parameters and variable names, as `run` checks it."""
    from sil.fmu_check import check_plant_fmu
    from sil.fmu_locator import fmu_path
    from sil.fmu_variables import VariableNames

    names = VariableNames(scenario.plant_variables)
    return check_plant_fmu(scenario.fmu or fmu_path(2), scenario.plant_params(), names)


def show_scenario(args: argparse.Namespace) -> int:
    from scenario import load_scenario
    from sil.scenario_figure import draw_scenario

    try:
        scenario = load_scenario(args.file)
        args.out.mkdir(parents=True, exist_ok=True)
    except (ScenarioError, OSError) as exc:
        print(f"tractor-sil scenario show: {exc}", file=sys.stderr)
        return 2
    png = draw_scenario(scenario, args.out / f"{scenario.name}.png")
    print(png)
    return 0
