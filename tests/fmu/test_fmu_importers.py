"""The FMUs as any FMI importer sees them: fmpy validation and simulation, ecospy, sources."""

from __future__ import annotations

import ctypes.util
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from fmu_reference import integrate

STATES = ["x_t", "y_t", "theta_r", "gamma", "beta", "phi"]
OUTPUTS = [*STATES, "v_act", "theta_t", "x_r", "y_r", "x_f", "y_f", "theta_f", "x_h", "y_h"]
INPUTS = ["v_f", "omega1", "omega2"]
PARAMETERS = [
    "L_f",
    "L_r",
    "d1",
    "d2",
    "gamma_max",
    "phi_max",
    "x_t0",
    "y_t0",
    "theta_r0",
    "gamma0",
    "beta0",
    "phi0",
    "v_f0",
    "tau_gamma",
    "tau_phi",
    "tau_v",
    "h_max",
    "beta_max",
    "drift_x",
    "drift_y",
]
# the schedule reverses with beta already large: the hitch passes 90 degrees (kinematics only,
# the jackknife limit is widened for these accuracy checks)
WIDE = {"beta_max": 3.1}
# piecewise-constant inputs: (start time, v_f, omega1, omega2)
SCHEDULE = [(0.0, 1.5, 0.10, 0.05), (4.0, 1.0, -0.15, 0.0), (8.0, -0.8, 0.05, -0.1)]
STOP = 12.0


def input_signal() -> np.ndarray:
    """fmpy input table with duplicated time points, so the inputs really are piecewise constant."""
    rows = []
    for i, (t, *u) in enumerate(SCHEDULE):
        if i:
            rows.append((t, *SCHEDULE[i - 1][1:]))
        rows.append((t, *u))
    rows.append((STOP, *SCHEDULE[-1][1:]))
    return np.array(rows, dtype=[("time", float)] + [(n, float) for n in INPUTS])


def reference_final_state() -> np.ndarray:
    times = [s[0] for s in SCHEDULE] + [STOP]
    segments = [(times[i + 1] - times[i], tuple(SCHEDULE[i][1:])) for i in range(len(SCHEDULE))]
    return integrate(np.zeros(6), segments)[-1]


def final_state(result: np.ndarray) -> np.ndarray:
    return np.array([result[n][-1] for n in STATES])


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_validation_passes(version: int, fmu2: Path, fmu3: Path) -> None:
    assert validate_fmu(str(fmu2 if version == 2 else fmu3)) == []


@pytest.mark.parametrize("version", [2, 3])
def test_declared_interface(version: int, fmu2: Path, fmu3: Path) -> None:
    md = read_model_description(str(fmu2 if version == 2 else fmu3))
    by_causality: dict[str, list[str]] = {}
    for v in md.modelVariables:
        by_causality.setdefault(v.causality, []).append(v.name)
    assert by_causality["output"] == OUTPUTS
    assert by_causality["input"] == INPUTS
    assert by_causality["parameter"] == PARAMETERS
    start = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    assert [start[n] for n in ("L_f", "L_r", "d1", "d2")] == [0.8, 1.3, 0.5, 1.3]
    assert start["gamma_max"] == pytest.approx(np.radians(60)) == start["phi_max"]
    assert start["tau_gamma"] == start["tau_phi"] == start["tau_v"] == 0.0  # lags off
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["v_f"] == "m/s" and units["omega1"] == units["omega2"] == "rad/s"
    assert units["x_t"] == "m" and units["gamma"] == "rad"
    if version == 2:
        assert md.coSimulation and md.modelExchange
        assert [d.variable.name for d in md.derivatives][:6] == [f"der({s})" for s in STATES]
    else:
        assert md.coSimulation and not md.modelExchange


@pytest.mark.parametrize(
    ("fmu_file", "fmi_type"),
    [("fmu2", "CoSimulation"), ("fmu2", "ModelExchange"), ("fmu3", "CoSimulation")],
)
def test_simulate_fmu_matches_reference(
    fmu_file: str, fmi_type: str, request: pytest.FixtureRequest
) -> None:
    path = request.getfixturevalue(fmu_file)
    result = simulate_fmu(
        str(path),
        fmi_type=fmi_type,
        stop_time=STOP,
        output_interval=0.05,
        input=input_signal(),
        output=OUTPUTS,
        relative_tolerance=1e-10,
        start_values=WIDE,
        # fmpy's CVode (normal mode) evaluates derivatives beyond the stop time, which the FMU
        # refuses as the standard requires: an ME run with fmpy must not declare the stop time
        set_stop_time=fmi_type == "CoSimulation",
    )
    assert result["time"][-1] == pytest.approx(STOP)
    for name in OUTPUTS:
        assert np.all(np.isfinite(result[name])), name
    tolerance = 1e-8 if fmi_type == "CoSimulation" else 1e-5  # ME: fmpy's CVode, rtol 1e-10
    np.testing.assert_allclose(final_state(result), reference_final_state(), atol=tolerance)


def test_fmi2_and_fmi3_co_simulation_agree_exactly(fmu2: Path, fmu3: Path) -> None:
    results = [
        simulate_fmu(
            str(p),
            stop_time=STOP,
            output_interval=0.1,
            input=input_signal(),
            output=OUTPUTS,
            start_values=WIDE,
        )
        for p in (fmu2, fmu3)
    ]
    for name in OUTPUTS:
        np.testing.assert_array_equal(results[0][name], results[1][name])


def ecospy_final_state(path: Path) -> np.ndarray:
    try:
        from ecospy import EcosSimulation, EcosSimulationStructure
    except (ImportError, OSError) as exc:  # the native library needs Debian's libtbb12
        pytest.skip(f"ecospy cannot be loaded here ({exc}); on Debian: apt-get install libtbb12")
    with EcosSimulationStructure() as structure:
        structure.add_model("plant", str(path))
        structure.add_parameter_set("wide", {f"plant::{k}": v for k, v in WIDE.items()})
        with EcosSimulation(structure=structure, step_size=0.1) as sim:
            sim.init(parameter_set="wide")
            times = [s[0] for s in SCHEDULE] + [STOP]
            for i, (_, *u) in enumerate(SCHEDULE):
                for name, value in zip(INPUTS, u, strict=True):
                    sim.set_real(f"plant::{name}", value)
                sim.step(round((times[i + 1] - times[i]) / 0.1))
            assert sim.get_time() == pytest.approx(STOP)
            return np.array([sim.get_real(f"plant::{n}") for n in STATES])


@pytest.mark.parametrize("version", [2, 3])
def test_ecospy_gives_the_same_result(version: int, fmu2: Path, fmu3: Path) -> None:
    if ctypes.util.find_library("tbb") is None:
        pytest.skip("ecospy needs libtbb.so.12 (Debian: apt-get install libtbb12); not installed")
    state = ecospy_final_state(fmu2 if version == 2 else fmu3)
    np.testing.assert_allclose(state, reference_final_state(), atol=1e-8)


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_compiles_from_its_sources(
    version: int, fmu2: Path, fmu3: Path, tmp_path: Path
) -> None:
    """What an importer on another platform does: build the binary from sources/ only."""
    from fmpy.build import build_platform_binary

    if shutil.which("cmake") is None:
        pytest.skip("cmake not on PATH")
    unzipped = tmp_path / "fmu"
    with zipfile.ZipFile(fmu2 if version == 2 else fmu3) as z:
        z.extractall(unzipped)
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(unzipped, tmp_path / "build")
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for f in unzipped.rglob("*"):
            z.write(f, f.relative_to(unzipped))
    result = simulate_fmu(
        str(rebuilt),
        stop_time=STOP,
        output_interval=0.1,
        input=input_signal(),
        output=STATES,
        start_values=WIDE,
    )
    np.testing.assert_allclose(final_state(result), reference_final_state(), atol=1e-8)
