"""With a perfect model and a known delay, the compensated loop matches the undelayed one.

Real parts throughout: the FMU, the sensor models (noise-free here), the EKF, the fast NMPC. The
plant has the controller's geometry and no lags; the ECU applies each command one or two cycles
late. Compensated, the trajectory is the undelayed one shifted by the delay; uncompensated, not."""

from __future__ import annotations

import numpy as np
import pytest

from controller.config import NmpcConfig
from controller.estimator import EstimatorConfig
from controller.reference import scenario_reference
from controller.sensed import SensingConfig
from sil.actuators import ActuatorConfig
from sil.realism import Realism
from sil.realistic_loop import run_realistic
from sil.sensors import SensorsConfig
from sil.sensors.angle import AngleSensor
from sil.sensors.gnss import GnssSensor

STEPS = 120  # 12 s of the first row, with the start-up transient


def _perfect_sensors() -> SensorsConfig:
    exact = 1e-5  # the EKF needs some sigma; this is far below anything that moves the loop
    angles = tuple(AngleSensor(j, exact) for j in ("gamma", "phi", "beta"))
    return SensorsConfig(GnssSensor(sigma_m=exact, heading_sigma=exact), angles)


def _run(delay_steps: int, compensate: bool) -> np.ndarray:
    nmpc = NmpcConfig(solver="fast", N=30, reference="time")
    reference = scenario_reference("paper-field", nmpc.Ts)
    delay = delay_steps * nmpc.Ts
    realism = Realism(
        sensors=_perfect_sensors(),
        actuators=ActuatorConfig(delay_steps=delay_steps),
        sensing=SensingConfig(
            EstimatorConfig(), command_delay_s=delay, compensate=compensate, clock_delay_s=delay
        ),
    )
    log, _ = run_realistic(nmpc, reference, realism, steps=STEPS + delay_steps)
    return np.array(log.state)[delay_steps:, :2]  # on the reference clock of each run


@pytest.fixture(scope="module")
def undelayed() -> np.ndarray:
    return _run(0, True)


def test_compensated_loop_matches_the_undelayed_loop(undelayed: np.ndarray) -> None:
    compensated = np.max(np.hypot(*(_run(2, True) - undelayed).T))
    uncompensated = np.max(np.hypot(*(_run(2, False) - undelayed).T))
    assert compensated < 0.005, f"compensated loop departs {compensated:.4f} m from the undelayed"
    assert uncompensated > 5 * compensated and uncompensated > 0.01
