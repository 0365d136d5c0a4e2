"""Latency sweep 0-300 ms and lag sweep 0-0.5 s: turn e_y with and without compensation.

In one process (sil.realistic_loop: FMU + valves + sensors + EKF + fast NMPC; no CAN loss), over
the paper field's first row and first headland turn. Latency: the ECU applies commands K cycles
late (no lags); "with" predicts to the instant the command takes effect, "without" hands the NMPC
the estimate as it is. Lags: tau_gamma = tau_phi = tau (no delay); "nmpc" models the lags in the
EKF, the prediction and the NMPC's own model (NmpcConfig.lags), "ekf" in the EKF and the
prediction only, "none" nowhere. Writes a JSON table and docs/figures/realism_sweeps.png.

    .venv/bin/python benchmarks/realism_sweeps.py [--steps 340] [--out runs/realism_sweeps.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from controller.config import NmpcConfig  # noqa: E402
from controller.extended_model import Lags  # noqa: E402
from controller.reference import scenario_reference  # noqa: E402
from controller.sensed import SensingConfig  # noqa: E402
from sil.actuators import ActuatorConfig  # noqa: E402
from sil.closed_loop import metrics_for  # noqa: E402
from sil.realism import Realism, realistic  # noqa: E402
from sil.realistic_loop import run_realistic  # noqa: E402

LATENCIES_MS = (0, 100, 200, 300)
LAGS_S = (0.0, 0.1, 0.2, 0.3, 0.5)


def _turn_ey(realism: Realism, steps: int) -> float | None:
    nmpc = NmpcConfig(solver="fast", reference="time")
    reference = scenario_reference("paper-field", nmpc.Ts)
    log, _ = run_realistic(nmpc, reference, realism, steps=steps)
    value = metrics_for(log, reference)["tracking"]["world"]["ey_turn_max"]
    return None if value is None else round(value * 100, 2)


LAG_VARIANTS = ("nmpc", "ekf", "none")  # where the lags are modelled


def _profile(delay_steps: int, tau: float, compensate: bool, lag_nmpc: bool = True) -> Realism:
    base = realistic()
    assert base.sensing is not None
    lags = Lags(tau, tau, 0.0) if compensate else Lags()
    delay = delay_steps * 0.1
    sensing = SensingConfig(
        replace(base.sensing.estimator, lags=lags),
        command_delay_s=delay,
        compensate=compensate,
        clock_delay_s=delay,
        nmpc_lags="all" if lag_nmpc else "none",
    )
    return replace(
        base,
        actuators=ActuatorConfig(delay_steps=delay_steps),
        fmu_params={"tau_gamma": tau, "tau_phi": tau},
        can_loss=0.0,
        sensing=sensing,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=340)
    parser.add_argument("--out", type=Path, default=REPO / "runs" / "realism_sweeps.json")
    parser.add_argument("--figure", type=Path, default=REPO / "docs/figures/realism_sweeps.png")
    args = parser.parse_args()
    table: dict = {"latency_ms": {}, "lag_s": {}, "steps": args.steps}
    for ms in LATENCIES_MS:
        row = {c: _turn_ey(_profile(ms // 100, 0.0, c), args.steps) for c in (True, False)}
        table["latency_ms"][ms] = {"with": row[True], "without": row[False]}
        print(
            f"latency {ms:3d} ms: turn e_y with {row[True]} cm, without {row[False]} cm", flush=True
        )
    for tau in LAGS_S:
        row = {
            v: _turn_ey(_profile(0, tau, v != "none", v == "nmpc"), args.steps)
            for v in LAG_VARIANTS
        }
        table["lag_s"][tau] = row
        print(
            f"lag {tau:.1f} s: turn e_y " + ", ".join(f"{v} {row[v]} cm" for v in row), flush=True
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(table, indent=2) + "\n")
    _plot(table, args.figure)
    print(f"table in {args.out}, figure in {args.figure}")


STYLES = {
    "with": ("o-", "with compensation"),
    "without": ("s--", "without compensation"),
    "nmpc": ("o-", "lags in EKF, prediction and NMPC"),
    "ekf": ("^-.", "lags in EKF and prediction only"),
    "none": ("s--", "lags modelled nowhere"),
}


def _plot(table: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, unit in ((axes[0], "latency_ms", "latency (ms)"), (axes[1], "lag_s", "tau (s)")):
        xs = [float(x) for x in table[key]]
        for mode in next(iter(table[key].values())):
            ys = [table[key][x][mode] for x in table[key]]
            ys = [float("nan") if y is None else min(y, 100.0) for y in ys]
            ax.plot(xs, ys, STYLES[mode][0], label=STYLES[mode][1])
        ax.axhline(12.0, color="grey", lw=0.8, ls=":", label="paper band (12 cm)")
        ax.set_xlabel(unit)
        ax.set_ylabel("turn e_y max (cm, capped at 100)")
        ax.legend()
        ax.grid(alpha=0.3)
    axes[0].set_title("command latency")
    axes[1].set_title("servo lag (tau_gamma = tau_phi)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
