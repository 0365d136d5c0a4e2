"""The model at its edges, through fmpy's low-level API: joint saturation inside a step (CS) and
as state events (ME), v_act as a real Model Exchange state, near-singular geometry, fast motion of
a short trailer, the jackknife limit when reversing, restoring states with unusable parameters."""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, fmi2EventInfo
from raw_fmu import Fmi2, Fmi3, status_of

from sil.fmu_locator import fmu_path
from sil.fmu_plant import FmuError, FmuPlant

LIMIT = math.radians(60)
SPIN = {"beta_max": 100.0}  # this manoeuvre spins the trailer round: kinematics only
# the manoeuvre: both joints run into their limits, then back out
MANOEUVRE = [(6.0, (1.5, 0.3, 0.4)), (3.0, (1.5, -0.3, -0.4))]


def drive(params: dict[str, float], dt: float = 0.1) -> dict[str, float]:
    with FmuPlant(params={**SPIN, **params}) as plant:
        for duration, u in MANOEUVRE:
            plant.set_inputs(*u)
            for _ in range(round(duration / dt)):
                plant.do_step(dt)
        return plant.outputs()


# ------------------------------------------------------------------ saturation, Co-Simulation


def test_saturation_inside_a_step_keeps_the_default_substep_within_1e_6_m() -> None:
    reference = drive({"h_max": 1e-5})
    default = drive({})
    error = math.hypot(default["x_t"] - reference["x_t"], default["y_t"] - reference["y_t"])
    assert error < 1e-6
    halved = drive({"h_max": 0.01})
    error_half = math.hypot(halved["x_t"] - reference["x_t"], halved["y_t"] - reference["y_t"])
    assert error_half < error / 8  # fourth order through the saturation, not first


def test_a_joint_stops_exactly_on_its_limit_inside_a_step() -> None:
    with FmuPlant() as plant:
        plant.set_inputs(1.0, 0.3, -0.4)
        plant.do_step(3.7)  # gamma reaches 60 deg at 3.49 s, phi at 2.62 s: mid sub-step
        assert plant.get(["gamma", "phi", "gamma_cmd", "phi_cmd"]) == [LIMIT, -LIMIT] * 2
        assert plant.get(["der(gamma)", "der(phi)"]) == [0.0, 0.0]


# ------------------------------------------------------------------ saturation, Model Exchange


def test_model_exchange_joints_never_pass_their_limits() -> None:
    first, second = MANOEUVRE[0][1], MANOEUVRE[1][1]
    u = np.array(
        [(0.0, *first), (6.0, *first), (6.0, *second), (9.0, *second)],
        dtype=[("time", float), ("v_f", float), ("omega1", float), ("omega2", float)],
    )
    result = simulate_fmu(
        str(fmu_path(2)),
        fmi_type="ModelExchange",
        stop_time=9.0,
        input=u,
        output_interval=0.01,
        relative_tolerance=1e-5,
        output=["x_t", "y_t", "gamma", "phi"],
        start_values=SPIN,
        set_stop_time=False,  # fmpy's CVode evaluates derivatives beyond the stop time
    )
    assert np.abs(result["gamma"]).max() <= LIMIT
    assert np.abs(result["phi"]).max() <= LIMIT
    at_limit = (result["time"] > 4.0) & (result["time"] < 6.0)
    assert np.all(result["gamma"][at_limit] == LIMIT)  # held exactly, not approximately
    reference = drive({"h_max": 1e-4})
    assert abs(result["x_t"][-1] - reference["x_t"]) < 1e-3  # CVode at rtol 1e-5


def test_a_state_event_puts_the_joint_on_its_limit() -> None:
    me = Fmi2(fmu_path(2), FMU2Model)
    try:
        me.init()
        me.fmu.enterContinuousTimeMode()
        me.set(omega1=0.3)
        x = (ctypes.c_double * 9)(*([0.0] * 3 + [LIMIT + 1e-12, 0, 0, LIMIT + 1e-12, 0, 0]))
        me.fmu.fmi2SetContinuousStates(me.fmu.component, x, 9)  # the integrator overshot
        z = (ctypes.c_double * 5)()
        me.fmu.fmi2GetEventIndicators(me.fmu.component, z, 5)
        assert z[0] < 0 and z[2] < 0  # the crossing the importer detects
        me.fmu.enterEventMode()
        info = fmi2EventInfo()
        me.fmu.fmi2NewDiscreteStates(me.fmu.component, ctypes.byref(info))
        assert info.valuesOfContinuousStatesChanged
        assert me.get("gamma", "gamma_cmd", "der(gamma)") == [LIMIT, LIMIT, 0.0]
    finally:
        me.close()


# ------------------------------------------------------------------ v_act in Model Exchange


def test_model_exchange_v_act_is_the_state_the_importer_set() -> None:
    me = Fmi2(fmu_path(2), FMU2Model)
    try:
        me.init()
        me.fmu.enterContinuousTimeMode()
        me.set(v_f=1.5)
        x = (ctypes.c_double * 9)(*([0.0] * 8 + [0.25]))
        me.fmu.fmi2SetContinuousStates(me.fmu.component, x, 9)
        got = (ctypes.c_double * 9)()
        me.fmu.fmi2GetContinuousStates(me.fmu.component, got, 9)
        assert got[8] == 0.25
        dx = (ctypes.c_double * 9)()
        me.fmu.fmi2GetDerivatives(me.fmu.component, dx, 9)
        assert dx[8] == 0.0 and dx[0] == 1.5  # the kinematics use v_f itself (no lag)
        me.set(v_f=1.0)  # an input change in continuous time leaves the state alone
        me.fmu.fmi2GetContinuousStates(me.fmu.component, got, 9)
        assert got[8] == 0.25
        me.fmu.enterEventMode()  # at an event v_act takes the value of v_f
        info = fmi2EventInfo()
        me.fmu.fmi2NewDiscreteStates(me.fmu.component, ctypes.byref(info))
        assert info.valuesOfContinuousStatesChanged
        assert me.get("v_act") == [1.0]
    finally:
        me.close()


def test_co_simulation_v_act_follows_v_f_at_once_without_lag() -> None:
    with FmuPlant() as plant:
        plant.set_inputs(1.7, 0.0, 0.0)
        assert plant.get(["v_act"]) == [1.7]


# ------------------------------------------------------------------ geometry


def test_near_singular_geometry_is_refused_within_the_documented_margin() -> None:
    """L_f = 2, L_r = 1: singular at 120 deg; refused where L_r + L_f cos < 0.1 (L_r + L_f)."""
    at_margin = math.acos((0.1 * 3.0 - 1.0) / 2.0)
    for gamma_max in (math.radians(120) - 1e-15, math.radians(120) - 1e-6, at_margin + 1e-9):
        with pytest.raises(FmuError, match=r"must be >= 0.1\*\(L_r \+ L_f\)"):
            FmuPlant(params={"L_f": 2.0, "L_r": 1.0, "gamma_max": gamma_max})
    finals = []
    for h_max in (0.02, 1e-3):
        params = {"L_f": 2.0, "L_r": 1.0, "gamma_max": at_margin - 1e-9, "h_max": h_max}
        with FmuPlant(params=params, initial={"gamma": at_margin - 1e-9}) as plant:
            plant.set_inputs(3.0, 0.0, 0.5)
            for _ in range(10):
                plant.do_step(0.01)
            finals.append(plant.state())
    # accepted means accurate (the issue saw 2300 m against -1489 m here, both with OK)
    np.testing.assert_allclose(finals[0], finals[1], atol=1e-5)


def test_a_short_trailer_at_high_speed_stays_accurate() -> None:
    """theta_t' ~ v/d2: the sub-step shrinks with the speed so RK4 stays stable."""
    finals = []
    for h_max in (0.1, 1e-4):
        params = {"d2": 0.05, "h_max": h_max, **SPIN}
        with FmuPlant(params=params, initial={"beta": 0.3}) as plant:
            plant.set_inputs(30.0, 0.0, 0.1)
            plant.do_step(1.0)
            finals.append(plant.state())
    assert np.all(np.isfinite(finals[0]))
    np.testing.assert_allclose(finals[0], finals[1], atol=1e-6)


# ------------------------------------------------------------------ reversing and jackknife


def test_reversing_grows_the_hitch_angle_until_the_jackknife_limit_refuses_the_step() -> None:
    with FmuPlant(initial={"beta": 0.05}) as plant:
        plant.set_inputs(-1.0, 0.0, 0.0)
        with pytest.raises(FmuError, match="jackknife: \\|beta\\| would pass beta_max"):
            for _ in range(100):
                plant.do_step(0.1)
        t, beta = plant.time, plant.outputs()["beta"]
        # the unstable mode: beta ~ 0.05 e^(t |v| / d2) until it nears 90 degrees
        assert 0.5 < abs(beta) <= math.pi / 2
        assert 3.5 < t < 5.0
        plant.set_inputs(1.0, 0.0, 0.0)  # pulling forward straightens the trailer again
        for _ in range(100):
            plant.do_step(0.1)
        assert abs(plant.outputs()["beta"]) < 0.1


def test_jackknife_refusal_keeps_the_state_at_the_start_of_the_step() -> None:
    fmu = Fmi2(fmu_path(2))
    try:
        fmu.init(beta0=0.05, beta_max=0.5)
        fmu.set(v_f=-1.0)
        t = 0.0
        while status_of(lambda t=t: fmu.fmu.doStep(t, 0.5)) == 0:
            t += 0.5
        before = fmu.get("x_t", "beta")
        assert "jackknife" in fmu.log.last() and fmu.log.last().startswith("3:")
        assert abs(before[1]) <= 0.5
        assert status_of(lambda t=t: fmu.fmu.doStep(t, 0.5)) == 3  # the same step: refused
        assert fmu.get("x_t", "beta") == before
    finally:
        fmu.close()


def test_model_exchange_jackknife_is_an_event_that_ends_the_run() -> None:
    with pytest.raises(FMICallException, match="fmi2NewDiscreteStates"):
        simulate_fmu(
            str(fmu_path(2)),
            fmi_type="ModelExchange",
            stop_time=10.0,
            start_values={"beta0": 0.05, "v_f0": -1.0},
            input=np.array([(0.0, -1.0), (10.0, -1.0)], dtype=[("time", float), ("v_f", float)]),
            set_stop_time=False,
        )


def test_reversing_retraces_the_forward_path() -> None:
    with FmuPlant(initial={"beta": 0.1, "gamma": 0.1}) as plant:
        start = plant.state()
        plant.set_inputs(1.2, 0.05, -0.03)
        for _ in range(30):
            plant.do_step(0.1)
        plant.set_inputs(-1.2, -0.05, 0.03)
        for _ in range(30):
            plant.do_step(0.1)
        np.testing.assert_allclose(plant.state(), start, atol=1e-8)


# ------------------------------------------------------------------ restoring states


def test_set_fmu_state_applies_the_parameter_checks() -> None:
    fmu = Fmi2(fmu_path(2))
    try:
        fmu.set(gamma0=1.5, gamma_max=1.0)  # before initialisation: not checked yet
        unusable = fmu.fmu.getFMUstate()
        fmu.set(gamma0=0.0)
        fmu.fmu.setupExperiment(startTime=0.0)
        fmu.fmu.enterInitializationMode()
        fmu.fmu.exitInitializationMode()
        fmu.set(omega1=0.2)
        fmu.fmu.doStep(0.0, 1.0)
        before = fmu.get("gamma", "gamma0")
        fmu.expect_error(
            lambda: fmu.fmu.setFMUstate(unusable), "invalid state", "|gamma0| must be <= gamma_max"
        )
        assert fmu.get("gamma", "gamma0") == before
        fmu.fmu.doStep(1.0, 1.0)  # the instance carries on where it was
        assert fmu.get("gamma") == [pytest.approx(0.4)]
        fmu.fmu.freeFMUstate(unusable)
    finally:
        fmu.close()


def test_fmi3_a_saved_state_restarts_an_instance_an_error_terminated() -> None:
    fmu3 = Fmi3()
    try:
        fmu, vr = fmu3.fmu, fmu3.vr
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.setFloat64([vr["v_f"]], [1.0])
        fmu.doStep(0.0, 1.0)
        saved = fmu.getFMUState()
        assert status_of(lambda: fmu.doStep(5.0, 1.0)) == 3  # wrong time: error, terminated
        assert status_of(lambda: fmu.doStep(1.0, 1.0)) == 3
        fmu.setFMUState(saved)  # FMI 3: restart from a state saved before the error
        fmu.doStep(1.0, 1.0)
        assert fmu.getFloat64([vr["x_t"]]) == [pytest.approx(2.0)]
        fmu.freeFMUState(saved)
    finally:
        fmu3.close()


def test_a_co_simulation_state_is_refused_by_model_exchange(me: Fmi2) -> None:
    cs = Fmi2(fmu_path(2))
    try:
        cs.init()
        data = cs.fmu.serializeFMUstate(cs.fmu.getFMUstate())
    finally:
        cs.close()
    me.init()
    me.expect_error(lambda: me.fmu.deSerializeFMUstate(data), "life-cycle mode")
