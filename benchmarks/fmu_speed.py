"""Plant FMU speed and accuracy, all measured in this run and compared as ratios.

Prints:
  * us per setReal + doStep(0.1 s) + getReal through fmpy's FMU2Slave / FMU3Slave methods,
  * the same through sil.fmu_plant.FmuPlant (prebuilt ctypes arrays, all 15 outputs fetched),
  * raw C: the model's doStep(0.1 s) without any FMI layer (build/fmu/bench_step),
  * accuracy of a 60 s random NMPC-like run against scipy DOP853 at rtol = atol = 1e-12,
    for the default RK4 sub-step and two others.
Run: .venv/bin/python benchmarks/fmu_speed.py [--quick]
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "fmu"))

from fmu_reference import random_segments, rhs  # noqa: E402

from sil.fmu_locator import fmu_path  # noqa: E402
from sil.fmu_plant import FmuPlant  # noqa: E402

DT = 0.1
INPUTS = ["v_f", "omega1", "omega2"]
OUTPUTS = ["x_t", "y_t", "theta_r", "gamma", "beta", "phi"]


def best_of(repeats: int, run) -> float:
    return min(run() for _ in range(repeats))


def fmpy_us_per_step(version: int, n: int) -> float:
    path = fmu_path(version)
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(path))
    cls = FMU2Slave if version == 2 else FMU3Slave
    fmu = cls(
        guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier
    )
    fmu.instantiate()
    if version == 2:
        fmu.setupExperiment(startTime=0.0)
        set_, get = fmu.setReal, fmu.getReal
    else:
        set_, get = fmu.setFloat64, fmu.getFloat64
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    in_vr, out_vr = [vr[n] for n in INPUTS], [vr[n] for n in OUTPUTS]
    t = 0.0

    def run() -> float:
        nonlocal t
        start = time.perf_counter()
        for k in range(n):
            set_(in_vr, [1.5, 0.1 if k % 100 < 50 else -0.1, 0.05])
            fmu.doStep(t, DT)
            t += DT
            get(out_vr)
        return (time.perf_counter() - start) / n * 1e6

    us = best_of(3, run)
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)
    return us


def plant_us_per_step(n: int) -> float:
    with FmuPlant() as plant:

        def run() -> float:
            start = time.perf_counter()
            for k in range(n):
                plant.set_inputs(1.5, 0.1 if k % 100 < 50 else -0.1, 0.05)
                plant.do_step(DT)
            return (time.perf_counter() - start) / n * 1e6

        return best_of(3, run)


def raw_c(steps: int) -> dict[str, float]:
    exe = ROOT / "build" / "fmu" / "bench_step"
    runs = [
        json.loads(
            subprocess.run(
                [str(exe), str(DT), "0.02", str(steps)], check=True, capture_output=True, text=True
            ).stdout
        )
        for _ in range(3)
    ]
    return min(runs, key=lambda r: r["ns_per_step"])


def accuracy(h_max: float, segments: list, reference: np.ndarray) -> float:
    with FmuPlant(params={"h_max": h_max}) as plant:
        states = []
        for duration, u in segments:
            plant.set_inputs(*u)
            plant.do_step(duration)
            states.append(plant.state())
    return float(np.max(np.hypot(*(np.array(states)[:, :2] - reference[:, :2]).T)))


def reference_run(segments: list) -> np.ndarray:
    x, out = np.zeros(6), []
    for duration, u in segments:
        sol = solve_ivp(
            lambda _t, y, u=u: rhs(y, u), (0, duration), x, method="DOP853", rtol=1e-12, atol=1e-12
        )
        x = sol.y[:, -1]
        out.append(x)
    return np.array(out)


def main() -> None:
    quick = "--quick" in sys.argv
    n = 5000 if quick else 20000
    us2, us3, us_plant = fmpy_us_per_step(2, n), fmpy_us_per_step(3, n), plant_us_per_step(n)
    c = raw_c(50000 if quick else 200000)
    c_us = c["ns_per_step"] / 1000
    print(f"communication step {DT} s, default RK4 sub-step 0.02 s (5 sub-steps per call)")
    print(f"  fmpy FMU2Slave setReal+doStep+getReal : {us2:7.2f} us/step")
    print(
        f"  fmpy FMU3Slave setFloat64+doStep+get  : {us3:7.2f} us/step  ({us3 / us2:.2f} x FMI 2)"
    )
    print(
        f"  FmuPlant set_inputs+do_step (+15 outs): {us_plant:7.2f} us/step  "
        f"({us_plant / us2:.2f} x fmpy FMI 2)"
    )
    print(
        f"  raw C model doStep (no FMI, no Python): {c_us:7.2f} us/step = "
        f"{c['steps_per_s']:,.0f} steps/s, {c['ns_per_substep']:.0f} ns per RK4 sub-step"
    )
    print(
        f"  Python+FMI overhead: fmpy FMI 2 = {us2 / c_us:.1f} x raw C, "
        f"FmuPlant = {us_plant / c_us:.1f} x raw C"
    )
    segments = random_segments(np.random.default_rng(1), 600, DT)
    reference = reference_run(segments)
    print("60 s random run (|v_f| <= 2 m/s, |omega| <= 15 deg/s) vs DOP853 rtol=atol=1e-12:")
    errors = {h: accuracy(h, segments, reference) for h in (0.05, 0.02, 0.01)}
    for h, e in errors.items():
        tag = " (default)" if h == 0.02 else ""
        print(f"  h_max = {h:5.3f} s{tag}: max position error {e:.2e} m")
    print(
        f"  error ratio h 0.05/0.02 = {errors[0.05] / errors[0.02]:.1f} "
        f"(RK4 order 4 predicts {(0.05 / 0.02) ** 4:.1f})"
    )


if __name__ == "__main__":
    main()
