"""What the realistic profile's mid-row maximum (35.8 s, the second row's first mid-row second)
is made of: the estimate's error or the control, and the trailer's d2 estimate around it.

In one process (sil.realistic_loop: FMU + valves + sensors + EKF + fast NMPC; no CAN loss), the
robust controller on the paper field's first row, first turn and second row (40 s), with the
trailer's d2 estimation varied, then parts of the plant and the controller. Prints the largest mid-row lateral error (on truth), when it
is, the estimate's lateral error handed to the NMPC at that step (the trailer axle's, across
the row), and the d2 estimate at the first turn's entry, its exit and at the maximum.

    .venv/bin/python benchmarks/realism_mid_row.py
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from controller.config import NmpcConfig  # noqa: E402
from controller.extended_model import D2, Lags  # noqa: E402
from controller.reference import scenario_reference  # noqa: E402
from controller.sensed import SensedGuidance  # noqa: E402
from sil.metrics import errors, mid_row_mask  # noqa: E402
from sil.realism import Realism, realistic  # noqa: E402
from sil.realistic_loop import run_realistic  # noqa: E402

STEPS = 400
NMPC = NmpcConfig(solver="fast", reference="time")
RECORD: list[tuple[float, np.ndarray, float]] = []  # (t_state, estimate x6, d2 estimate)


class RecordingSensed(SensedGuidance):
    def step(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        cmd = super().step(*args, **kwargs)
        e = self.last_estimate
        if e is not None and self.ekf.x is not None:
            RECORD.append((e.t_state, e.x.copy(), float(self.ekf.x[D2])))
        return cmd


def _variants() -> dict[str, Realism]:
    base = realistic(NMPC)
    assert base.sensing is not None
    sensing, estimator = base.sensing, base.sensing.estimator

    def with_estimator(**changes: object) -> Realism:
        return replace(base, sensing=replace(sensing, estimator=replace(estimator, **changes)))

    return {
        "the profile (d2 process 0.002 m/sqrt(s))": base,
        "plant d2 = the controller's": replace(
            base, fmu_params={**base.fmu_params, "d2": NMPC.vehicle.d2}
        ),
        "d2 not estimated (held at 1.3 m)": with_estimator(estimate_d2=False),
        "d2 process noise 1e-4 m/sqrt(s)": with_estimator(d2_process_std=1e-4),
        "d2 process noise 0.01 m/sqrt(s)": with_estimator(d2_process_std=0.01),
        "valves at the NMPC's 15 deg/s": replace(
            base, actuators=replace(base.actuators, rate_limit=NMPC.omega_max)
        ),
        "no servo lags (plant and controller)": realistic(NMPC, lags=Lags()),
        "without the speed feedforward": realistic(NMPC, speed_feedforward=False),
    }


def main() -> None:
    import sil.realistic_loop as loop

    loop.SensedGuidance = RecordingSensed  # type: ignore[misc]
    reference = scenario_reference("paper-field", NMPC.Ts)
    mid_mask = mid_row_mask(reference, 3.0)
    print(
        "| variant | mid-row max e_y | at | estimate's e_y there | d2 at 18 / 27 / max |\n"
        "|---|---|---|---|---|"
    )
    for name, realism in _variants().items():
        RECORD.clear()
        log, _ = run_realistic(NMPC, reference, realism, steps=STEPS)
        a = log.arrays()
        e = errors(reference, a["time"], a["state"][:, 0:2])
        mid = mid_mask[e["k"]]
        ey = 100 * np.asarray(e["ey"])
        i = int(np.flatnonzero(mid)[np.argmax(np.abs(ey[mid]))])
        t_max = float(e["time"][i])
        # the estimate handed to the NMPC for (about) that instant, against the same reference
        times = np.array([r[0] for r in RECORD]) - realism.clock_delay_s
        states = np.array([r[1][0:2] for r in RECORD])
        est = errors(reference, times, states)
        j = int(np.argmin(np.abs(np.asarray(est["time"]) - t_max)))
        d2 = {t: RECORD[int(np.argmin(np.abs(times - t)))][2] for t in (18.0, 27.0, t_max)}
        print(
            f"| {name} | {ey[i]:+.2f} cm | {t_max:.1f} s | {100 * est['ey'][j]:+.2f} cm | "
            + " / ".join(f"{v:.3f}" for v in d2.values())
            + " m |"
        )


if __name__ == "__main__":
    main()
