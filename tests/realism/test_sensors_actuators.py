"""Plant-side realism: sensor geometry, rates, latency, GNSS quality; valves and command delay."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.model import VehicleParams
from sil.actuators import ActuatorConfig, Actuators, valve
from sil.fmu_plant import FmuPlant
from sil.sensors import SensorsConfig, SensorSuite
from sil.sensors.angle import AngleSensor
from sil.sensors.base import Timing
from sil.sensors.gnss import GnssSensor, Outage, antenna_pose


def test_an_antenna_at_the_front_axle_reads_the_fmus_front_axle() -> None:
    """The sensors' geometry agrees with the FMU's own (independent C code)."""
    p = VehicleParams(d2=1.365)
    with FmuPlant(None, params={"d2": p.d2}) as plant:
        for _ in range(30):
            plant.set_inputs(1.5, 0.1, 0.15)
            plant.do_step(0.1)
        x, out = plant.state(), plant.outputs()
    pose = antenna_pose(x, p, "front", p.L_f)
    assert pose[:2] == pytest.approx([out["x_f"], out["y_f"]], abs=1e-9)
    rear = antenna_pose(x, p, "rear", p.L_r)  # the rear axle, L_r behind the joint
    assert rear[:2] == pytest.approx([out["x_r"], out["y_r"]], abs=1e-9)


def test_rate_latency_and_gnss_quality_schedule() -> None:
    gnss = GnssSensor(
        sigma_m=0.0,
        heading_sigma=0.0,
        floats=(Outage(0.5, 1.0, sigma_m=0.3),),
        dropouts=(Outage(1.0, 1.2),),
        timing=Timing(rate_hz=5.0, latency_s=0.2),
    )
    suite = SensorSuite(
        SensorsConfig(gnss=gnss, angles=(AngleSensor("gamma", 0.0),)), VehicleParams(), 0.1
    )
    x = np.zeros(6)
    delivered = {k: suite.step(k, x) for k in range(14)}
    gnss_t = [(k, r.t, r.quality) for k, rs in delivered.items() for r in rs if r.sensor == "gnss"]
    # every 2nd step (5 Hz), delivered 2 steps (0.2 s) after it was measured
    assert [(k, round(t, 3)) for k, t, _ in gnss_t] == [
        (2, 0.0),
        (4, 0.2),
        (6, 0.4),
        (8, 0.6),
        (10, 0.8),
        (12, 1.0),
    ]
    assert [q for *_, q in gnss_t] == ["fixed", "fixed", "fixed", "float", "float", "none"]
    gamma = [k for k, rs in delivered.items() for r in rs if r.sensor == "gamma"]
    assert gamma == list(range(14))  # 10 Hz, no latency
    none = next(r for rs in delivered.values() for r in rs if r.quality == "none")
    assert all(math.isnan(v) for v in none.values.values())


@pytest.mark.parametrize(
    "make",
    [
        lambda: GnssSensor(body="roof"),
        lambda: GnssSensor(lever_arm=math.nan),
        lambda: GnssSensor(sigma_m=-0.01),
        lambda: AngleSensor("theta"),
        lambda: Timing(rate_hz=0.0),
        lambda: Timing(latency_s=-0.1),
        lambda: Outage(2.0, 1.0),
        lambda: SensorsConfig(angles=(AngleSensor("gamma"), AngleSensor("gamma"))),
        lambda: ActuatorConfig(rate_limit=0.0),
        lambda: ActuatorConfig(deadband=-1.0),
        lambda: ActuatorConfig(delay_steps=1.5),
        lambda: ActuatorConfig(rate_limit=0.1, deadband=0.2),
    ],
)
def test_bad_sensor_and_actuator_options_are_refused(make) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError):
        make()


def test_valves_deadband_rate_limit_and_command_delay() -> None:
    config = ActuatorConfig(rate_limit=0.2, deadband=0.01, delay_steps=2)
    assert valve(0.005, config) == 0.0 and valve(-0.5, config) == -0.2 and valve(0.1, config) == 0.1
    act = Actuators(config)
    out = [act.apply(float(i), 0.1 * i, -0.1 * i) for i in range(1, 5)]
    assert out[0] == (0.0, 0.0, 0.0) and out[1] == (0.0, 0.0, 0.0)  # two cycles late
    assert out[2] == pytest.approx((1.0, 0.1, -0.1)) and out[3] == pytest.approx((2.0, 0.2, -0.2))
