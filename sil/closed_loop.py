"""In-process closed loop: the NMPC guidance against the plant FMU through fmpy, no middleware.

Lockstep at Ts: at step k the plant state x(k·Ts) goes to the guidance, whose command is applied
over [k·Ts, (k+1)·Ts] (held at zero while an operator stop holds, sil/operator_events.py; the
guidance is told what was applied). The time formulation runs the reference plus a short tail; the
path formulation runs until the path is finished and the vehicle stands (or a controlled stop),
within a budget for slow speeds, stops and approaches.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from controller.config import NmpcConfig
from controller.guidance import Command, Guidance
from controller.model import STATE_NAMES, controller_to_plant, plant_to_controller
from controller.reference import ReferencePath
from sil.fmu_plant import FmuError
from sil.metrics import compute_metrics
from sil.operator_events import OperatorStop, StartOffset, held_command, total_hold_s

STOP_TAIL_S = 3.0  # run on after the reference ends so the final stop is part of the log
APPROACH_BUDGET_S = 120.0  # path formulation: extra time for lead-ins and recoveries
STANDING_S = 1.0  # path formulation: the run ends after standing this long at the end or stopped
STANDING_V = 1e-3  # m/s; slower counts as standing (the solver's "zero" is ~1e-6, not exactly 0)


class Plant(Protocol):
    def set_inputs(self, v_f: float, omega1: float, omega2: float) -> None: ...
    def do_step(self, dt: float) -> None: ...
    def state(self) -> np.ndarray: ...
    def outputs(self) -> dict[str, float]: ...


def start_state(
    config: NmpcConfig,
    reference: ReferencePath,
    offset: tuple[float, float, float] | StartOffset | None = None,
) -> np.ndarray:
    """At rest with the *controlled* point (trailer or front axle) on the path start, or
    `offset` from it: (lateral m, left > 0; heading error rad; hitch angle beta rad), or a
    StartOffset (metres and degrees)."""
    if offset is None:
        offset = (0.0, 0.0, 0.0)
    elif isinstance(offset, StartOffset):
        offset = (offset.offset_m, math.radians(offset.heading_deg), math.radians(offset.beta_deg))
    lateral, heading, beta = offset
    yaw = float(reference.yaw[0])
    z = np.zeros(len(STATE_NAMES))
    z[0:2] = reference.xy[0] + lateral * np.array([-np.sin(yaw), np.cos(yaw)])
    z[2], z[4] = yaw + heading, beta
    return controller_to_plant(config.vehicle, config.model, z)


def default_steps(
    config: NmpcConfig, reference: ReferencePath, stops: tuple[OperatorStop, ...] = ()
) -> int:
    """The reference and a stop tail; for the path formulation also time for a slower speed
    cap, the operator stops and an approach (the run ends early once the path is done)."""
    nominal = len(reference) + round(STOP_TAIL_S / config.Ts)
    if config.reference != "path":
        return nominal
    slower = max(1.0, float(np.max(reference.speed)) / config.v_max)
    budget = len(reference) * slower + (total_hold_s(stops) + APPROACH_BUDGET_S) / config.Ts
    return math.ceil(budget) + round(STOP_TAIL_S / config.Ts)


@dataclass
class ClosedLoopLog:
    """One row per step k (time k·Ts): the state the controller saw and what it commanded."""

    time: list[float] = field(default_factory=list)
    state: list[np.ndarray] = field(default_factory=list)
    front_xy: list[tuple[float, float]] = field(default_factory=list)
    u: list[np.ndarray] = field(default_factory=list)
    mode: list[str] = field(default_factory=list)
    status: list[str] = field(default_factory=list)
    solve_ms: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    applied: list[np.ndarray] = field(default_factory=list)  # what reached the plant
    progress: list[float] = field(default_factory=list)  # the guidance's s (NaN: time formulation)
    exit: str = "completed"  # or why the loop ended early ("fmu_error: ...")

    def record(
        self,
        t: float,
        x: np.ndarray,
        outputs: dict[str, float],
        cmd: Command,
        applied: np.ndarray | None = None,
    ) -> None:
        self.time.append(t)
        self.state.append(x)
        self.front_xy.append((outputs["x_f"], outputs["y_f"]))
        self.u.append(cmd.u)
        self.mode.append(cmd.mode)
        self.status.append(cmd.status)
        self.solve_ms.append(cmd.solve_ms)
        self.iterations.append(cmd.iterations)
        self.applied.append(cmd.u if applied is None else applied)
        self.progress.append(getattr(cmd, "progress", math.nan))  # the runner logs its own

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "time": np.array(self.time),
            "state": np.array(self.state).reshape(-1, len(STATE_NAMES)),
            "front_xy": np.array(self.front_xy).reshape(-1, 2),
            "u": np.array(self.u).reshape(-1, 3),
            "mode": np.array(self.mode, dtype=str),
            "status": np.array(self.status, dtype=str),
            "solve_ms": np.array(self.solve_ms),
            "iterations": np.array(self.iterations),
            "applied": np.array(self.applied).reshape(-1, 3),
            "progress": np.array(self.progress, dtype=float),
        }


def run_closed_loop(
    config: NmpcConfig,
    reference: ReferencePath,
    plant: Plant,
    steps: int | None = None,
    guidance: Guidance | None = None,
    stops: tuple[OperatorStop, ...] = (),
) -> ClosedLoopLog:
    """Run `steps` samples (default: default_steps); the plant must be at its start."""
    if abs(reference.Ts - config.Ts) > 1e-12:
        raise ValueError(f"reference Ts {reference.Ts} differs from the NMPC's Ts {config.Ts}")
    total = default_steps(config, reference, stops) if steps is None else steps
    if not isinstance(total, int) or total < 1:
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    guidance = guidance or Guidance(config, reference)
    log = ClosedLoopLog()
    applied = np.zeros(3)
    standing = 0
    for k in range(total):
        x = plant.state()
        cmd = guidance.step(x, k, u_applied=applied)
        applied = held_command(stops, k * config.Ts, cmd.u)
        log.record(k * config.Ts, x, plant.outputs(), cmd, applied)
        try:
            plant.set_inputs(*(float(v) for v in applied))
            plant.do_step(config.Ts)
        except FmuError as exc:  # the plant refused (e.g. a jackknife): keep what was logged
            log.exit = f"fmu_error: {' '.join(str(exc).split())}"
            break
        standing = standing + 1 if _at_rest_and_done(guidance, applied) else 0
        if steps is None and standing * config.Ts >= STANDING_S:
            break
    return log


def _at_rest_and_done(guidance: Guidance, applied: np.ndarray) -> bool:
    """Path formulation: standing still at the path end, or after a controlled stop."""
    if guidance.path is None or abs(float(applied[0])) > STANDING_V:
        return False
    done = guidance.progress is not None and guidance.progress >= guidance.path.length - 0.05
    return done or guidance.stopping


def metrics_for(log: ClosedLoopLog, reference: ReferencePath) -> dict:
    arrays = log.arrays()
    failures = int(np.sum(arrays["mode"] != "nmpc"))  # also counts held / stopping samples
    return compute_metrics(
        reference,
        arrays["time"],
        arrays["state"][:, 0:2],
        arrays["solve_ms"],
        failures,
        steps=len(arrays["time"]),
        lead_in=arrays["progress"] < 0.0,  # the path formulation's approach (NaN: none)
    )


def write_outputs(
    out: Path, log: ClosedLoopLog, reference: ReferencePath, metrics: dict, run_info: dict
) -> None:
    """metrics.json, run.json (what was run) and trajectory.npz / trajectory.csv."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    (out / "run.json").write_text(json.dumps(run_info, indent=2) + "\n")
    a = log.arrays()
    k = np.clip(np.rint(a["time"] / reference.Ts).astype(int), 0, len(reference) - 1)
    np.savez_compressed(
        out / "trajectory.npz",
        **a,
        ref_xy=reference.xy[k],
        ref_yaw=reference.yaw[k],
        ref_label=reference.labels[k],
        path_xy=reference.xy,
        path_label=reference.labels,
    )
    header = [
        "time",
        *STATE_NAMES,
        "x_f",
        "y_f",
        "v_f",
        "omega1",
        "omega2",
        "x_ref",
        "y_ref",
        "label",
        "mode",
        "solve_ms",
    ]
    with (out / "trajectory.csv").open("w") as fh:
        fh.write(",".join(header) + "\n")
        for i in range(len(a["time"])):
            row = [a["time"][i], *a["state"][i], *a["front_xy"][i], *a["u"][i], *reference.xy[k[i]]]
            fh.write(",".join(f"{v:.6g}" for v in row))
            fh.write(f",{reference.labels[k[i]]},{a['mode'][i]},{a['solve_ms'][i]:.3f}\n")


def controlled_points(config: NmpcConfig, state: np.ndarray) -> np.ndarray:
    """xy of the point the controller steers (trailer or front axle) for each logged state."""
    return np.array([plant_to_controller(config.vehicle, config.model, x)[:2] for x in state])
