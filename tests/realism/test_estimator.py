"""The EKF against the real FMU and the real sensor models: convergence, and every bad reading."""

from __future__ import annotations

import math

import numpy as np
import pytest

from contract.measurement import Reading
from controller.config import NmpcConfig
from controller.delay import CommandHistory
from controller.estimator import Ekf, EstimatorConfig
from controller.extended_model import Lags
from controller.guidance import Guidance
from controller.model import VehicleParams
from controller.reference import scenario_reference
from controller.sensed import SensedGuidance, SensingConfig
from sil.fmu_plant import FmuPlant
from sil.sensors import SensorsConfig, SensorSuite
from sil.sensors.angle import AngleSensor
from sil.sensors.gnss import GnssSensor, Outage

TS = 0.1


def _drive(ekf: Ekf, suite: SensorSuite, steps: int, params: dict | None = None) -> np.ndarray:
    """Drive the FMU on a weaving path, feeding the EKF; returns the true state at the EKF's time
    (the last readings' time stamp)."""
    x = np.zeros(6)
    with FmuPlant(None, params=params or {}) as plant:
        for k in range(steps):
            x = plant.state()
            ekf.receive(suite.step(k, x), k * TS)
            u = np.array([1.5, 0.15 * math.sin(0.5 * k * TS), 0.1 * math.cos(0.4 * k * TS)])
            ekf.history.record((k) * TS, u)
            plant.set_inputs(*u)
            plant.do_step(TS)
    return x


def _suite(hitch: bool, seed: int = 1, plant: VehicleParams | None = None) -> SensorSuite:
    angles = (AngleSensor("gamma"), AngleSensor("phi"))
    angles += (AngleSensor("beta", math.radians(0.2)),) if hitch else ()
    config = SensorsConfig(GnssSensor(), angles, seed=seed)
    return SensorSuite(config, plant or VehicleParams(), TS)


@pytest.mark.parametrize("hitch", [True, False])
def test_converges_from_a_wrong_beta_and_a_wrong_heading(hitch: bool) -> None:
    ekf = Ekf(EstimatorConfig(), VehicleParams(), CommandHistory())
    wrong = np.array([0.3, -0.2, 0.15, 0.0, 0.25, 0.0])  # heading 8.6 deg, beta 14 deg off
    P0 = np.diag([0.5, 0.5, 0.2, 0.01, 0.3, 0.01, 0.01, 0.01, 0.5]) ** 2  # the actuated nine
    ekf.initialise(wrong, 0.0, P0)
    truth = _drive(ekf, _suite(hitch), 150)
    assert ekf.x is not None
    err = ekf.x[:6] - truth
    assert abs(err[2]) < math.radians(0.3)  # heading
    assert abs(err[4]) < math.radians(1.0 if hitch else 2.0)  # beta, even with no hitch sensor
    assert np.hypot(*err[:2]) < 0.05
    assert ekf.rejected.total() == 0 and ekf.accepted > 400


def _ready_ekf() -> Ekf:
    ekf = Ekf(EstimatorConfig(), VehicleParams(), CommandHistory())
    _drive(ekf, _suite(True), 10)
    return ekf


GOOD_GNSS = {"x": 1.0, "y": 0.0, "heading": 0.0}
CASES = {
    "non_finite": [
        Reading("gamma", 1.0, {"gamma": math.nan}),
        Reading("phi", 1.0, {"phi": math.inf}),
    ],
    "out_of_range": [
        Reading("gamma", 1.0, {"gamma": 2.0}),
        Reading("gnss", 1.0, {"x": 1e6, "y": 0.0, "heading": 0.0}),
        Reading("gnss", 1.0, {"x": 0.0, "y": 0.0, "heading": 7.0}),
        Reading("beta", 1.0, {"beta": 0.1}, {"beta": 0.0}),
    ],
    "future": [Reading("gamma", 1.5, {"gamma": 0.0})],
    "out_of_order": [Reading("gamma", 0.5, {"gamma": 0.0})],
    "duplicate": [Reading("gamma", 0.9, {"gamma": 0.0})],
    "stale": [],  # built below: a reading older than max_age that is still in order
    "no_fix": [Reading("gnss", 1.0, dict.fromkeys(GOOD_GNSS, math.nan), {}, "none")],
    "outlier": [
        Reading("gnss", 1.0, {"x": 50.0, "y": 50.0, "heading": 0.0}, {"x": 0.01, "y": 0.01})
    ],
}


@pytest.mark.parametrize("reason", sorted(CASES))
def test_each_bad_reading_is_rejected_counted_and_changes_nothing(
    reason: str, caplog: pytest.LogCaptureFixture
) -> None:
    ekf = _ready_ekf()  # last readings at t = 0.9 s
    readings = CASES[reason]
    if reason == "stale":
        ekf = Ekf(EstimatorConfig(max_age_s=0.3), VehicleParams(), CommandHistory())
        _drive(ekf, _suite(True), 10)
        ekf._last_t.pop("beta")  # a sensor whose reading arrives late for the first time
        ekf.t = 0.0  # (its own order is fine; it is just too old to use)
        readings = [Reading("beta", 0.5, {"beta": 0.0})]
    x, P, accepted = ekf.x.copy(), ekf.P.copy(), ekf.accepted  # type: ignore[union-attr]
    caplog.set_level("DEBUG", logger="tractor_sil.estimator")
    ekf.receive(tuple(readings), 1.0)
    assert ekf.rejected[reason] == len(readings) and ekf.rejected.total() == len(readings)
    assert ekf.accepted == accepted
    assert np.array_equal(ekf.x, x) and np.array_equal(ekf.P, P)  # type: ignore[arg-type]
    assert sum(reason in r.message for r in caplog.records) == len(readings)


def test_a_good_reading_after_bad_ones_is_still_fused() -> None:
    ekf = _ready_ekf()
    ekf.receive((Reading("gamma", 1.0, {"gamma": math.nan}),), 1.0)
    ekf.receive((Reading("gamma", 1.0, {"gamma": 0.0}, {"gamma": 0.01}),), 1.0)
    assert ekf.rejected.total() == 1 and ekf.t == pytest.approx(1.0)


def test_readings_out_of_time_order_in_one_message_are_fused_in_time_order() -> None:
    """Without a fusion delay nothing is held, but one message's readings are still fused in
    time order (as the hold queue hands them out): the same estimate as in order."""
    vague = {"x": 5.0, "y": 5.0, "heading": 0.5}  # consistent with any nearby truth
    late_gnss = Reading("gnss", 1.0, {"x": 6.0, "y": 0.0, "heading": 0.0}, vague)
    early_gamma = Reading("gamma", 0.95, {"gamma": 0.0}, {"gamma": 0.5})
    in_order, reversed_order = _ready_ekf(), _ready_ekf()
    in_order.receive((early_gamma, late_gnss), 1.0)
    reversed_order.receive((late_gnss, early_gamma), 1.0)
    assert reversed_order.rejected.total() == in_order.rejected.total() == 0
    assert reversed_order.accepted == in_order.accepted
    assert reversed_order.t == in_order.t == 1.0
    np.testing.assert_array_equal(reversed_order.x, in_order.x)
    np.testing.assert_array_equal(reversed_order.P, in_order.P)


def test_fusion_delay_takes_readings_of_slower_sensors_in_time_order() -> None:
    ekf = Ekf(EstimatorConfig(fusion_delay_s=0.2), VehicleParams(), CommandHistory())
    _drive(ekf, _suite(True), 10)
    vague = {"x": 5.0, "y": 5.0, "heading": 0.5}  # consistent with any nearby truth
    ekf.receive((Reading("gamma", 1.0, {"gamma": 0.0}, {"gamma": 0.5}),), 1.0)  # held
    ekf.receive((Reading("gnss", 0.95, {"x": 6.0, "y": 0.0, "heading": 0.0}, vague),), 1.05)
    assert ekf.rejected.total() == 0 and ekf.t < 0.95  # both still held (0.2 s)
    ekf.receive((), 1.2)
    assert ekf.t == pytest.approx(1.0) and ekf.rejected.total() == 0


@pytest.mark.parametrize(
    "change",
    [
        {"gnss_body": "roof"},
        {"gnss_lever_arm": 20.0},
        {"process_std": (0.1,) * 6},
        {"initial_std": (0.0,) * 9},
        {"max_age_s": 0.0},
        {"fusion_delay_s": 1.0},
        {"position_timeout_s": math.nan},
        {"gating": "yes"},
        {"estimate_d2": 1},
        {"estimate_drift": "on"},
        {"d2_std": -0.05},
        {"d2_process_std": math.inf},
        {"drift_std": 0.0},
        {"drift_process_std": math.nan},
        {"lags": Lags(tau_gamma=-0.1)} if False else {"lags": None},
    ],
)
def test_bad_estimator_options_are_refused(change: dict) -> None:
    with pytest.raises(ValueError):
        EstimatorConfig(**change)
    with pytest.raises(ValueError):
        Lags(tau_gamma=-0.1)


def test_too_long_without_a_position_ends_in_the_controlled_stop() -> None:
    reference = scenario_reference("paper-field", TS)
    nmpc = NmpcConfig(solver="fast", N=20, reference="time")
    sensed = SensedGuidance(
        Guidance(nmpc, reference), SensingConfig(EstimatorConfig(position_timeout_s=0.5))
    )
    gnss = GnssSensor(dropouts=(Outage(2.0, 10.0),))
    suite = SensorSuite(SensorsConfig(gnss=gnss), VehicleParams(), TS)
    modes = []
    with FmuPlant(None, params={}, initial={"x_t": 0.0, "y_t": 0.0}) as plant:
        for k in range(40):
            cmd = sensed.step(suite.step(k, plant.state()), k, k * TS)
            modes.append(cmd.mode)
            plant.set_inputs(*cmd.u)
            plant.do_step(TS)
    assert set(modes[:25]) == {"nmpc"}  # the fix is lost at 2.0 s; 0.5 s are tolerated
    assert set(modes[27:]) == {"stop"} and sensed.guidance.stopping and sensed.position_lost
    assert sensed.ekf.rejected["no_fix"] > 10


def test_learns_a_longer_trailer_from_the_hitch_angle_and_holds_it_without_one() -> None:
    """The plant's d2 is 5 % longer than the drawing: with a hitch sensor the weaving path's
    hitch-angle response reveals it; without one d2 is unobservable and stays nominal."""
    plant_d2 = 1.05 * VehicleParams().d2
    plant = VehicleParams(d2=plant_d2)  # the sensors sit on the real vehicle
    learned = Ekf(EstimatorConfig(), VehicleParams(), CommandHistory())
    truth = _drive(learned, _suite(True, plant=plant), 200, {"d2": plant_d2})
    assert learned.x is not None
    assert abs(learned.x[9] - plant_d2) < 0.3 * (plant_d2 - VehicleParams().d2)
    assert np.hypot(*(learned.x[:2] - truth[:2])) < 0.03  # the trailer axle where it really is
    held = Ekf(EstimatorConfig(estimate_d2=False), VehicleParams(), CommandHistory())
    _drive(held, _suite(True, plant=plant), 50, {"d2": plant_d2})
    assert held.x is not None and held.x[9] == pytest.approx(VehicleParams().d2, abs=1e-6)
