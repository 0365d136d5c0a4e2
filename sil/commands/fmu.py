"""`tractor-sil fmu path|demo`: locate the built plant FMU, or run it open loop.

The demo is a scripted headland-like U-turn of the FMU, written to CSV and PNG (what `make run`
shows until the SIL loop exists)."""

from __future__ import annotations

import argparse
import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sil.fmu_locator import fmu_path
from sil.fmu_plant import INPUT_NAMES, FmuPlant

DEG = math.pi / 180


@dataclass(frozen=True)
class DemoResult:
    csv_path: Path
    png_path: Path
    rows: int


def _rate_towards(value: float, target: float, rate: float, dt: float) -> float:
    """Joint rate that reaches target without overshooting within one step."""
    error = target - value
    return math.copysign(min(rate, abs(error) / dt), error)


def scripted_inputs(t: float, state: np.ndarray, dt: float) -> tuple[float, float, float]:
    """Straight, articulate + steer left until heading ~180 degrees, straighten, straight back.

    The only feedback is the switch on the rear heading (as a driver would watch the row).
    """
    theta_r, gamma, phi = state[2], state[3], state[5]
    turning = t >= 8.0 and theta_r < math.pi - 25 * DEG
    gamma_target, phi_target = (25 * DEG, 12 * DEG) if turning else (0.0, 0.0)
    v_f = 1.9 if t < 7.0 or theta_r > math.pi - 5 * DEG else 1.3
    omega1 = _rate_towards(gamma, gamma_target, 15 * DEG, dt)
    omega2 = _rate_towards(phi, phi_target, 15 * DEG, dt)
    return v_f, omega1, omega2


def run_demo(out_dir: Path, duration: float = 40.0, dt: float = 0.1) -> DemoResult:
    out_dir.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, float]] = []
    with FmuPlant() as plant:
        for _ in range(round(duration / dt)):
            inputs = scripted_inputs(plant.time, plant.state(), dt)
            rows.append(
                {
                    "time": plant.time,
                    **dict(zip(INPUT_NAMES, inputs, strict=True)),
                    **plant.outputs(),
                }
            )
            plant.set_inputs(*inputs)
            plant.do_step(dt)
        rows.append(
            {"time": plant.time, **dict(zip(INPUT_NAMES, inputs, strict=True)), **plant.outputs()}
        )
    csv_path = out_dir / "fmu_demo.csv"
    with csv_path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    png_path = out_dir / "fmu_demo.png"
    _plot(rows, png_path)
    return DemoResult(csv_path, png_path, len(rows))


def _plot(rows: list[dict[str, float]], png_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    col = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [3, 2]})
    ax.plot(col["x_t"], col["y_t"], label="trailer axle (x_t, y_t)")
    ax.plot(col["x_r"], col["y_r"], label="rear axle (x_r, y_r)")
    ax.plot(col["x_f"], col["y_f"], label="front axle (x_f, y_f)")
    for i in range(0, len(rows), 40):
        r = rows[i]
        ax.plot(
            [r["x_t"], r["x_h"], r["x_r"], r["x_f"]],
            [r["y_t"], r["y_h"], r["y_r"], r["y_f"]],
            "k.-",
            lw=0.8,
            ms=3,
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("FMU open-loop demo: headland-like U-turn (vehicle every 4 s)")
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, alpha=0.3)
    for name in ("gamma", "phi", "beta"):
        ax2.plot(col["time"], np.degrees(col[name]), label=f"{name} [deg]")
    ax2.plot(col["time"], col["v_f"] * 10, label="v_f x10 [m/s]")
    ax2.set_xlabel("t [s]")
    ax2.legend(fontsize=8)
    ax2.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    plt.close(fig)


def _path(args: argparse.Namespace) -> int:
    print(fmu_path(args.fmi))
    return 0


def _demo(args: argparse.Namespace) -> int:
    result = run_demo(Path(args.out), duration=args.duration)
    print(f"wrote {result.csv_path} ({result.rows} rows) and {result.png_path}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("fmu", help="the vehicle plant FMU")
    commands = parser.add_subparsers(dest="fmu_command", required=True, metavar="SUBCOMMAND")
    path = commands.add_parser("path", help="print the absolute path of the built FMU")
    path.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
    path.set_defaults(func=_path)
    demo = commands.add_parser("demo", help="open-loop U-turn of the plant: CSV + PNG")
    demo.add_argument("--out", default="runs/fmu-demo", help="output directory")
    demo.add_argument("--duration", type=float, default=40.0, help="simulated seconds")
    demo.set_defaults(func=_demo)
