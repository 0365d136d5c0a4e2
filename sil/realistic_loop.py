"""The realism profiles in one process, no middleware: FMU + valves + sensors + (sensed) guidance.

For sweeps and benchmarks, where thousands of steps per setting matter more than the transport;
the whole chain (`tractor-sil run --scenario paper-field-realistic`) runs the same pieces over
Zenoh and CAN. Frame loss is the one part of a profile this loop does not model.
Without `sensing` the guidance is today's: handed the true state, as old as the sensors' latency."""

from __future__ import annotations

from collections import deque

import numpy as np

from controller.config import NmpcConfig
from controller.guidance import Guidance
from controller.model import STATE_NAMES
from controller.reference import ReferencePath
from controller.sensed import SensedGuidance
from sil.actuators import Actuators
from sil.closed_loop import STOP_TAIL_S, ClosedLoopLog, start_state
from sil.fmu_plant import FmuPlant
from sil.plant_node import _plant_geometry
from sil.realism import Realism
from sil.sensors import SensorSuite


def run_realistic(
    nmpc: NmpcConfig,
    reference: ReferencePath,
    realism: Realism,
    steps: int | None = None,
    state_delay_steps: int = 0,
) -> tuple[ClosedLoopLog, SensedGuidance | None]:
    """state_delay_steps: without sensing, the true state handed over is this many steps old.
    The log's time is the reference clock's (it starts realism.clock_delay_s after step 0)."""
    nmpc = realism.nmpc_config(nmpc)
    total = steps or len(reference) + round(STOP_TAIL_S / nmpc.Ts)
    x0 = start_state(nmpc, reference)
    initial = dict(zip(STATE_NAMES, map(float, x0), strict=True))
    guidance = Guidance(nmpc, reference)
    sensed = SensedGuidance(guidance, realism.sensing) if realism.sensing is not None else None
    suite = (
        SensorSuite(realism.sensors, _plant_geometry(realism.fmu_params), nmpc.Ts)
        if realism.sensors is not None
        else None
    )
    actuators = Actuators(realism.actuators)
    log = ClosedLoopLog()
    old: deque[np.ndarray] = deque(maxlen=state_delay_steps + 1)
    applied = np.zeros(3)  # what the valves delivered over the last step (the ECU's report)
    with FmuPlant(None, params=realism.fmu_params, initial=initial) as plant:
        for k in range(total):
            x = plant.state()
            if sensed is not None and suite is not None:
                cmd = sensed.step(suite.step(k, x), k, k * nmpc.Ts, applied)
            else:
                old.append(x)
                cmd = guidance.step(old[0], k)
            log.record(k * nmpc.Ts - realism.clock_delay_s, x, plant.outputs(), cmd)
            applied = np.array(actuators.apply(*(float(v) for v in cmd.u)))
            plant.set_inputs(*applied)
            plant.do_step(nmpc.Ts)
    return log, sensed
