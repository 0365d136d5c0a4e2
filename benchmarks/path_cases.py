"""The cases of issue 15 on the whole paper field, one `tractor-sil closed-loop` run each.

    .venv/bin/python benchmarks/path_cases.py OUT [--reference path|time] [--steps N] [CASE ...]

Writes OUT/<reference>/<case>/ (the command's usual outputs) and prints one table row per case:
missed path, completed, cross-track (mid-row, straights, turns), trailer speed on straights and in
turns, max |beta|, min v_f, controlled stops and failures. A refused case prints its one-line
error. Time-indexed runs are usually cut (--steps): the damage is done within 700-900 steps.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from scenario import load_scenario
from sil.metrics import compute_metrics

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the field file is shared with the tests
from field_toml import rectangle_field  # noqa: E402

CLI = [sys.executable, "-m", "sil.cli", "closed-loop", "--solver", "fast"]


def _five_semicircle_rows(name: str, working_width: float, description: str) -> str:
    """5 rows x 40 m at the paper's speeds, semicircle turns of radius working_width / 2."""
    return rectangle_field(
        name,
        length=40.0,
        rows=5,
        working_width=working_width,
        description=description,
        turn="semicircle",
        v_straight=1.92,
        v_turn=1.3,
    )


# Near the tightest semicircle the scenario engine accepts (R = 2.4 m; below 2.3 m it refuses).
TIGHT_FIELD = _five_semicircle_rows(
    "tight-turns", 4.8, "5 rows x 40 m, 4.8 m apart: R = 2.4 m semicircles, near the feasible 2.3 m"
)
TIGHTER_FIELD = _five_semicircle_rows(  # the R = 1 m turns: refused by the scenario engine
    "tight-turns-r1", 2.0, "5 rows x 40 m, 2 m apart: R = 1 m semicircles"
)

CASES: dict[str, list[str]] = {
    "nominal": [],
    "offset2": ["--start-offset", "2"],
    "offset5": ["--start-offset", "5"],
    "heading30": ["--start-heading", "30"],
    "heading90": ["--start-heading", "90"],
    "stop5": ["--stop-at", "10", "--stop-for", "5"],
    "stop15": ["--stop-at", "10", "--stop-for", "15"],
    "stop_in_turn": ["--stop-at", "27", "--stop-for", "15"],
    "vmax1.5": ["--v-max", "1.5"],
    "turns_r2.4": ["--scenario", "{tight}"],
    "turns_r1": ["--scenario", "{tighter}"],
    "realistic": ["--scenario", "paper-field-realistic"],
}


def run_case(name: str, args: list[str], out: Path, reference: str, steps: int | None) -> str:
    case_dir = out / reference / name
    scenarios = {"tight": out / "tight-turns.toml", "tighter": out / "tight-turns-r1.toml"}
    argv = [a.format(**{k: str(v) for k, v in scenarios.items()}) for a in args]
    cmd = [*CLI, "--reference", reference, "--out", str(case_dir), *argv]
    if steps is not None:
        cmd += ["--steps", str(steps)]
    start = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        return f"| {name} | refused (exit {done.returncode}): {done.stderr.strip()[-160:]} |"
    return row(name, case_dir, wall)


def rescored(case_dir: Path) -> dict:
    """metrics.json recomputed from trajectory.npz with the current metrics code."""
    a = np.load(case_dir / "trajectory.npz", allow_pickle=False)
    scenario = json.loads((case_dir / "run.json").read_text()).get("scenario", "paper-field")
    reference = load_scenario(scenario).reference(float(a["time"][1] - a["time"][0]))
    failures = int(np.sum(a["mode"] != "nmpc"))
    return compute_metrics(
        reference,
        a["time"],
        a["state"][:, :2],
        a["solve_ms"],
        failures,
        len(a["time"]),
        lead_in=a["progress"] < 0.0,
    )


def row(name: str, case_dir: Path, wall: float, rescore: bool = False) -> str:
    m = rescored(case_dir) if rescore else json.loads((case_dir / "metrics.json").read_text())
    p = m["tracking"]["path"]
    a = np.load(case_dir / "trajectory.npz", allow_pickle=False)
    beta = float(np.degrees(np.max(np.abs(a["state"][:, 4]))))
    modes = {str(v) for v in a["mode"]}
    cm = lambda key: "-" if p[key] is None else f"{100 * p[key]:.1f}"  # noqa: E731
    ms = lambda key: "-" if p[key] is None else f"{p[key]:.2f}"  # noqa: E731
    return (
        f"| {name} | {p['missed_m']:.2f} | {100 * p['completed']:.1f} % | "
        f"{cm('cross_track_straight_mid_max')} / {cm('cross_track_straight_max')} / "
        f"{cm('cross_track_turn_max')} | {ms('speed_straight_max')} / {ms('speed_turn_max')} | "
        f"{beta:.0f}° | {float(np.min(a['u'][:, 0])):.2f} | {','.join(sorted(modes))} | "
        f"{m['timing']['failures']} | {m['steps']} | {wall:.0f} s |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("cases", nargs="*", help=f"default: all of {', '.join(CASES)}")
    parser.add_argument("--reference", choices=("path", "time"), default="path")
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument(
        "--rescore", action="store_true", help="no runs: table rows from OUT's runs, re-scored"
    )
    args = parser.parse_intermixed_args()
    unknown = set(args.cases) - set(CASES)
    if unknown:
        parser.error(f"unknown case(s) {sorted(unknown)}; known: {', '.join(CASES)}")
    args.cases = args.cases or list(CASES)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "tight-turns.toml").write_text(TIGHT_FIELD)
    (args.out / "tight-turns-r1.toml").write_text(TIGHTER_FIELD)
    print(
        f"| case ({args.reference}) | missed m | completed | cross-track cm mid / straights / "
        "turns | trailer speed m/s straights / turns | max abs beta | min v_f | modes | failures "
        "| steps | wall |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.cases:
        case_dir = args.out / args.reference / name
        if args.rescore:
            if (case_dir / "trajectory.npz").is_file():
                print(row(name, case_dir, float("nan"), rescore=True), flush=True)
            continue
        print(run_case(name, CASES[name], args.out, args.reference, args.steps), flush=True)


if __name__ == "__main__":
    main()
