"""Every bad-input path through the FMI API: an FMI error, a logged message, nothing lost."""

from __future__ import annotations

import ctypes
import math
import shutil
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2EventInfo,
)
from raw_fmu import Fmi2, Fmi3, Logged, fmi2_callbacks, status_of

from sil.fmu_locator import fmu_path
from sil.fmu_plant import FmuError, FmuPlant

NAN, INF = math.nan, math.inf


# ------------------------------------------------------------------ call sequence


def test_do_step_before_initialization(cs: Fmi2) -> None:
    cs.expect_error(lambda: cs.fmu.doStep(0.0, 0.1), "fmi2DoStep", "instantiated")


def test_exit_initialization_without_enter(cs: Fmi2) -> None:
    cs.expect_error(cs.fmu.exitInitializationMode, "fmi2ExitInitializationMode")


def test_enter_initialization_twice(cs: Fmi2) -> None:
    cs.fmu.enterInitializationMode()
    cs.expect_error(cs.fmu.enterInitializationMode, "initialization mode")


def test_parameter_after_initialization(cs: Fmi2) -> None:
    cs.init()
    cs.expect_error(lambda: cs.set(d2=2.0), "d2", "before initialization")
    assert cs.get("d2") == [1.3]


def test_set_an_output(cs: Fmi2) -> None:
    cs.init()
    cs.expect_error(lambda: cs.set(x_t=5.0), "x_t is not settable")


def test_unknown_value_reference(cs: Fmi2) -> None:
    cs.init()
    cs.expect_error(lambda: cs.fmu.getReal([999]), "unknown value reference 999")
    cs.expect_error(lambda: cs.fmu.setReal([999], [1.0]), "unknown value reference 999")
    cs.expect_error(lambda: cs.fmu.getInteger([1]), "unknown value reference")


def test_after_terminate(cs: Fmi2) -> None:
    cs.init()
    cs.fmu.terminate()
    cs.expect_error(lambda: cs.fmu.doStep(0.0, 0.1), "terminated")
    cs.expect_error(lambda: cs.set(v_f=1.0), "terminated")
    cs.expect_error(cs.fmu.terminate, "terminated")


def test_do_step_at_the_wrong_time(cs: Fmi2) -> None:
    cs.init()
    cs.expect_error(lambda: cs.fmu.doStep(5.0, 0.1), "does not match")


@pytest.mark.parametrize("h", [0.0, -0.1, NAN, INF])
def test_bad_step_size(cs: Fmi2, h: float) -> None:
    cs.init()
    cs.expect_error(lambda: cs.fmu.doStep(0.0, h), "communication step")
    cs.fmu.doStep(0.0, 0.1)  # the instance carries on


def test_model_exchange_calls_in_co_simulation_are_refused(cs: Fmi2) -> None:
    cs.init()
    state = (ctypes.c_double * 9)()
    set_states = cs.fmu.dll.fmi2SetContinuousStates
    set_states.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_size_t]
    assert set_states(cs.fmu.component, state, 9) == 3  # fmi2Error
    assert "fmi2SetContinuousStates must not be called in step mode" in cs.log.last()


def test_wrong_guid_is_refused() -> None:
    path = fmu_path(2)
    md = read_model_description(str(path))
    unzipped = extract(str(path))
    try:
        fmu = FMU2Slave(
            guid="{00000000-0000-0000-0000-000000000000}",
            unzipDirectory=unzipped,
            modelIdentifier=md.coSimulation.modelIdentifier,
        )
        log = Logged()
        with pytest.raises(Exception, match="instantiate"):
            fmu.instantiate(callbacks=fmi2_callbacks(log))
        assert "GUID" in log.last()
        fmu.freeLibrary()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)


# ------------------------------------------------------------------ invalid parameters

# outside the declared min/max: refused when set, the value is kept
OUT_OF_RANGE_PARAMETERS = [
    ({"d2": 0.0}, "d2 = 0 is out of range [0.01, inf]"),
    ({"d2": -1.3}, "d2 = -1.3 is out of range"),
    ({"gamma_max": 0.0}, "gamma_max = 0 is out of range [0.001, 3.1]"),
    ({"phi_max": 2.0}, "phi_max = 2 is out of range [0.001, 1.5]"),
    ({"L_f": -0.1}, "L_f = -0.1 is out of range [0, inf]"),
    ({"d1": -0.5}, "d1 = -0.5"),
    ({"tau_v": -1.0}, "tau_v = -1"),
    ({"h_max": 0.0}, "h_max = 0 is out of range [1e-06, 0.1]"),
    ({"h_max": 100.0}, "h_max = 100 is out of range"),
    ({"beta_max": 0.0}, "beta_max = 0 is out of range [0.001, inf]"),
    ({"drift_y": 1.5}, "drift_y = 1.5 is out of range [-1, 1]"),
]
# each value in range, together unusable: refused by ExitInitializationMode
BAD_PARAMETERS = [
    ({"L_r": 0.2, "L_f": 0.8, "gamma_max": 2.0}, "L_r + L_f*cos(gamma_max)"),
    ({"L_r": 0.0, "gamma_max": math.pi / 2 + 0.01}, "L_r + L_f*cos(gamma_max)"),
    ({"L_r": 0.0, "L_f": 0.0}, "L_r + L_f must be > 0"),
    ({"gamma0": 1.2}, "|gamma0| must be <= gamma_max"),
    ({"phi0": -1.1}, "|phi0| must be <= phi_max"),
    ({"beta0": 0.5, "beta_max": 0.4}, "|beta0| must be <= beta_max"),
]


@pytest.mark.parametrize(("params", "fragment"), OUT_OF_RANGE_PARAMETERS)
def test_parameters_outside_their_declared_range_are_refused_when_set(
    cs: Fmi2, params: dict, fragment: str
) -> None:
    cs.fmu.setupExperiment(startTime=0.0)
    cs.fmu.enterInitializationMode()
    defaults = cs.get(*params)
    cs.expect_error(lambda: cs.set(**params), fragment, "value rejected")
    assert cs.get(*params) == defaults
    cs.fmu.exitInitializationMode()  # the defaults are still usable


@pytest.mark.parametrize(("params", "fragment"), BAD_PARAMETERS)
def test_invalid_parameters_fail_initialization(cs: Fmi2, params: dict, fragment: str) -> None:
    cs.fmu.setupExperiment(startTime=0.0)
    cs.fmu.enterInitializationMode()
    cs.set(**params)
    cs.expect_error(cs.fmu.exitInitializationMode, "invalid parameters", fragment)
    cs.expect_error(lambda: cs.fmu.doStep(0.0, 0.1), "initialization mode")  # never steps
    defaults = {n: float(v) for n, v in zip(params, cs.get(*params), strict=True)}
    assert defaults == params


def test_declared_ranges_are_the_enforced_ones(cs: Fmi2) -> None:
    """Every declared min and max is accepted exactly at the bound and refused just beyond."""
    md = read_model_description(str(fmu_path(2)))
    cs.fmu.enterInitializationMode()
    bounded = [v for v in md.modelVariables if v.causality in ("parameter", "input")]
    assert {v.name for v in bounded if v.min is not None} >= {"d2", "h_max", "tau_v", "L_f"}
    for v in bounded:
        for bound, outside in ((v.min, -1), (v.max, 1)):
            if bound is None:
                continue
            bound = float(bound)
            cs.fmu.setReal([v.valueReference], [bound])
            beyond = bound + outside * max(abs(bound), 1.0) * 1e-9
            cs.expect_error(
                lambda v=v, beyond=beyond: cs.fmu.setReal([v.valueReference], [beyond]), v.name
            )
            assert cs.get(v.name) == [bound]
        cs.fmu.setReal([v.valueReference], [float(v.start)])


@pytest.mark.parametrize("value", [NAN, INF, -INF])
def test_non_finite_parameter_is_rejected_when_set(cs: Fmi2, value: float) -> None:
    cs.fmu.enterInitializationMode()
    cs.expect_error(lambda: cs.set(L_f=value), "L_f must be finite")
    assert cs.get("L_f") == [0.8]


# ------------------------------------------------------------------ non-finite inputs


@pytest.mark.parametrize("value", [NAN, INF, -INF])
@pytest.mark.parametrize("name", ["v_f", "omega1", "omega2"])
def test_non_finite_input_is_rejected_and_nothing_is_lost(
    cs: Fmi2, name: str, value: float
) -> None:
    cs.init()
    cs.set(v_f=1.0, omega1=0.1, omega2=-0.1)
    cs.expect_error(
        lambda: cs.fmu.setReal([cs.vr["v_f"], cs.vr[name]], [2.0, value]), name, "must be finite"
    )
    assert cs.get("v_f", "omega1", "omega2") == [1.0, 0.1, -0.1]  # all or nothing
    cs.fmu.doStep(0.0, 1.0)
    outputs = cs.get("x_t", "y_t", "theta_r", "gamma", "beta", "phi", "x_f", "y_f")
    assert np.all(np.isfinite(outputs))
    assert outputs[3] == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("name", "value", "text"),
    [
        ("v_f", 30.5, "v_f = 30.5 is out of range [-30, 30]"),
        ("v_f", 30.0000001, "v_f = 30.0000001 is out of range [-30, 30]"),  # the value, exactly
        ("omega1", -10.5, "omega1 = -10.5 is out of range [-10, 10]"),
        ("omega2", 1e300, "omega2 = 1e+300 is out of range"),
    ],
)
def test_out_of_range_input_is_rejected(cs: Fmi2, name: str, value: float, text: str) -> None:
    cs.init()
    cs.expect_error(lambda: cs.set(**{name: value}), text)
    assert cs.get(name) == [0.0]


def test_a_step_too_long_to_compute_is_rejected(cs: Fmi2) -> None:
    cs.init()
    cs.set(v_f=1.0)
    cs.expect_error(lambda: cs.fmu.doStep(0.0, 1e9), "sub-steps")
    cs.fmu.doStep(0.0, 1.0)
    assert cs.get("x_t") == [pytest.approx(1.0)]


def test_model_exchange_rejects_non_finite_states_and_wrong_sizes(me: Fmi2) -> None:
    me.init()
    me.fmu.enterContinuousTimeMode()
    good = (ctypes.c_double * 9)(*([0.0] * 9))
    bad = (ctypes.c_double * 9)(*([0.0] * 8 + [NAN]))
    me.expect_error(lambda: me.fmu.fmi2SetContinuousStates(me.fmu.component, bad, 9), "not finite")
    me.expect_error(
        lambda: me.fmu.fmi2SetContinuousStates(me.fmu.component, good, 6), "expected 9 states"
    )
    me.expect_error(lambda: me.fmu.fmi2SetTime(me.fmu.component, NAN), "finite")
    derivatives = (ctypes.c_double * 9)()
    me.fmu.fmi2GetDerivatives(me.fmu.component, derivatives, 9)
    assert np.all(np.isfinite(list(derivatives)))
    info = fmi2EventInfo()
    me.expect_error(
        lambda: me.fmu.fmi2NewDiscreteStates(me.fmu.component, ctypes.byref(info)),
        "continuous-time mode",
    )


# ------------------------------------------------------------------ FMI 3


@pytest.fixture
def cs3() -> Iterator[Fmi3]:
    fmu = Fmi3()
    yield fmu
    fmu.close()


def test_fmi3_an_error_terminates_the_instance_until_reset(cs3: Fmi3) -> None:
    fmu, vr = cs3.fmu, cs3.vr
    assert status_of(lambda: fmu.doStep(0.0, 0.1)) == 3
    assert "fmi3DoStep must not be called in instantiated" in cs3.log[-1]
    # FMI 3 state machine: after fmi3Error the instance is in Terminated
    assert status_of(fmu.enterInitializationMode) == 3
    assert "must not be called in terminated" in cs3.log[-1]
    fmu.reset()
    fmu.enterInitializationMode()
    fmu.setFloat64([vr["d2"]], [1.3])
    fmu.exitInitializationMode()
    fmu.setFloat64([vr["v_f"]], [1.0])
    fmu.doStep(0.0, 1.0)
    assert fmu.getFloat64([vr["x_t"]]) == [pytest.approx(1.0)]
    assert status_of(lambda: fmu.getInt32([vr["x_t"]])) == 3
    assert "not supported" in cs3.log[-1]
    assert status_of(lambda: fmu.doStep(1.0, 0.1)) == 3  # terminated by that error
    assert fmu.getFloat64([vr["x_t"]]) == [pytest.approx(1.0)]  # the values stay readable


@pytest.mark.parametrize(
    ("name", "value", "text"),
    [
        ("omega1", NAN, "omega1 must be finite"),
        ("v_f", 30.0000001, "v_f = 30.0000001 is out of range [-30, 30]"),
        ("d2", 0.0, "d2 = 0 is out of range [0.01, inf]"),
    ],
)
def test_fmi3_min_max_violations_are_discarded_and_the_instance_carries_on(
    cs3: Fmi3, name: str, value: float, text: str
) -> None:
    fmu, vr = cs3.fmu, cs3.vr
    fmu.enterInitializationMode()
    if name == "d2":
        assert status_of(lambda: fmu.setFloat64([vr[name]], [value])) == 2  # fmi3Discard
        assert text in cs3.log[-1] and cs3.log[-1].startswith("2:")
        assert fmu.getFloat64([vr[name]]) == [1.3]
    fmu.exitInitializationMode()
    fmu.setFloat64([vr["v_f"]], [1.0])
    if name != "d2":
        assert status_of(lambda: fmu.setFloat64([vr["v_f"], vr[name]], [2.0, value])) == 2
        assert text in cs3.log[-1] and cs3.log[-1].startswith("2:")
    assert fmu.getFloat64([vr["v_f"]]) == [1.0]  # all or nothing
    fmu.doStep(0.0, 1.0)  # not terminated
    assert fmu.getFloat64([vr["x_t"]]) == [pytest.approx(1.0)]


# ------------------------------------------------------------------ the Python wrapper


def test_fmu_plant_reports_the_fmu_message() -> None:
    with pytest.raises(FmuError, match=r"d2 = 0 is out of range \[0.01, inf\]"):
        FmuPlant(params={"d2": 0.0})
    with FmuPlant() as plant:
        plant.set_inputs(1.0, 0.0, 0.0)
        with pytest.raises(FmuError, match="omega2 must be finite"):
            plant.set_inputs(1.0, 0.0, NAN)
        with pytest.raises(FmuError, match="communication step"):
            plant.do_step(-1.0)
        plant.do_step(1.0)  # the last good inputs were kept
        assert plant.time == 1.0
        assert plant.state()[0] == pytest.approx(1.0)
        with pytest.raises(ValueError, match="unknown FMU parameter"):
            plant.reset(params={"wheelbase": 2.0})
        with pytest.raises(ValueError, match="unknown initial state"):
            plant.reset(initial={"theta_t": 2.0})
    with pytest.raises(FmuError, match="closed"):
        plant.do_step(0.1)


def test_fmu_path_says_how_to_build(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import sil.fmu_locator as locator

    monkeypatch.setenv(locator.ENV_VAR, str(tmp_path))
    monkeypatch.setattr(locator, "BUILD_DIR", tmp_path / "nothing")
    with pytest.raises(FileNotFoundError, match="make fmu"):
        locator.fmu_path(2)
    with pytest.raises(ValueError, match="fmi_version"):
        locator.fmu_path(1)
