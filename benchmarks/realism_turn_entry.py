"""What the realistic profile's along-track error at the first turn entry is made of, piece by piece.

In one process (sil.realistic_loop: FMU + valves + sensors + EKF + fast NMPC; no CAN loss), the
robust controller on the paper field's first row and first turn entry (24 s), with one part of
the profile taken away at a time. Prints the trailer's along-track error: its mean on the row
(10-18 s) and its minimum at the turn entry (18-22 s).

    .venv/bin/python benchmarks/realism_turn_entry.py
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from controller.config import NmpcConfig  # noqa: E402
from controller.extended_model import Lags  # noqa: E402
from controller.reference import scenario_reference  # noqa: E402
from sil.metrics import errors  # noqa: E402
from sil.realism import Realism, realistic  # noqa: E402
from sil.realistic_loop import run_realistic  # noqa: E402

STEPS = 240
NMPC = NmpcConfig(solver="fast", reference="time")


def _variants() -> dict[str, Realism]:
    base = realistic(NMPC)
    assert base.sensing is not None
    sensing, estimator = base.sensing, base.sensing.estimator
    return {
        "the profile": base,
        "valves at the NMPC's 15 deg/s": replace(
            base, actuators=replace(base.actuators, rate_limit=NMPC.omega_max)
        ),
        "no command delay": replace(
            base,
            actuators=replace(base.actuators, delay_steps=0),
            sensing=replace(sensing, command_delay_s=0.0, clock_delay_s=0.3),
        ),
        "no speed lag (tau_v = 0)": replace(
            base,
            fmu_params={**base.fmu_params, "tau_v": 0.0},
            sensing=replace(
                sensing, estimator=replace(estimator, lags=Lags(0.2, 0.2, 0.0)), clock_delay_s=0.1
            ),
        ),
        "plant d2 = the controller's": replace(
            base, fmu_params={**base.fmu_params, "d2": NMPC.vehicle.d2}
        ),
        "without the speed feedforward": realistic(NMPC, speed_feedforward=False),
    }


def main() -> None:
    reference = scenario_reference("paper-field", NMPC.Ts)
    print("| variant | row mean along-track | turn entry minimum |\n|---|---|---|")
    for name, realism in _variants().items():
        log, _ = run_realistic(NMPC, reference, realism, steps=STEPS)
        a = log.arrays()
        e = errors(reference, a["time"], a["state"][:, 0:2])
        t, along = e["time"], 100 * np.asarray(e["along"])
        row, entry = (t >= 10) & (t < 18), (t >= 18) & (t < 22)
        print(f"| {name} | {np.mean(along[row]):.2f} cm | {np.min(along[entry]):.2f} cm |")


if __name__ == "__main__":
    main()
