"""The FMUs against the letter of FMI 2.0 / 3.0, through fmpy's low-level API: stop time, status
requests, log categories and text, model description (dependencies, units, ranges, version,
documentation entry point), the build (libm, platform names)."""

from __future__ import annotations

import ctypes
import datetime
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2EventInfo
from raw_fmu import Fmi2, Fmi3, Logged, fmi2_callbacks, status_of

from sil.fmu_locator import fmu_path

REPO = Path(__file__).resolve().parents[2]
FMI2_ERROR, FMI2_DISCARD = 3, 2


# ------------------------------------------------------------------ stop time


def test_fmi2_co_simulation_refuses_to_step_past_the_stop_time(cs: Fmi2) -> None:
    cs.init(stop_time=1.0)
    cs.set(v_f=1.0)
    for k in range(10):  # ten steps of 0.1 land on the stop time despite rounding
        cs.fmu.doStep(k * 0.1, 0.1)
    x_t = cs.get("x_t")
    assert status_of(lambda: cs.fmu.doStep(1.0, 0.5)) == FMI2_ERROR
    assert "beyond the stop time 1" in cs.log.last()
    assert cs.get("x_t") == x_t  # nothing computed


def test_fmi2_co_simulation_stop_time_is_checked_for_the_end_of_the_step(cs: Fmi2) -> None:
    cs.init(stop_time=1.0)
    cs.fmu.doStep(0.0, 0.5)
    assert status_of(lambda: cs.fmu.doStep(0.5, 10.0)) == FMI2_ERROR
    assert "time 10.5 is beyond the stop time 1" in cs.log.last()


def test_without_a_stop_time_any_end_is_fine(cs: Fmi2) -> None:
    cs.init()
    cs.fmu.doStep(0.0, 0.5)
    cs.fmu.doStep(0.5, 10.0)


@pytest.mark.parametrize(("start", "stop"), [(0.0, -1.0), (2.0, 1.0), (0.0, float("nan"))])
def test_a_stop_time_before_the_start_is_refused(cs: Fmi2, start: float, stop: float) -> None:
    assert status_of(lambda: cs.fmu.setupExperiment(startTime=start, stopTime=stop)) == 3
    assert "stop time" in cs.log.last()


def test_fmi2_model_exchange_refuses_a_time_past_the_stop_time(me: Fmi2) -> None:
    me.init(stop_time=1.0)
    me.fmu.enterContinuousTimeMode()
    me.fmu.setTime(1.0)
    assert status_of(lambda: me.fmu.setTime(2.0)) == FMI2_ERROR
    assert "fmi2SetTime: time 2 is beyond the stop time 1" in me.log.last()


def test_fmi3_refuses_to_step_past_the_stop_time() -> None:
    fmu3 = Fmi3()
    try:
        fmu3.fmu.enterInitializationMode(stopTime=1.0)
        fmu3.fmu.exitInitializationMode()
        fmu3.fmu.doStep(0.0, 1.0)
        assert status_of(lambda: fmu3.fmu.doStep(1.0, 0.5)) == 3
        assert "beyond the stop time 1" in fmu3.log.last()
    finally:
        fmu3.close()


# ------------------------------------------------------------------ status requests


@pytest.mark.parametrize(
    ("function", "value_type"),
    [
        ("fmi2GetStatus", ctypes.c_int),
        ("fmi2GetRealStatus", ctypes.c_double),
        ("fmi2GetIntegerStatus", ctypes.c_int),
        ("fmi2GetBooleanStatus", ctypes.c_int),
        ("fmi2GetStringStatus", ctypes.c_char_p),
    ],
)
def test_status_requests_are_discarded_not_errors(cs: Fmi2, function: str, value_type) -> None:
    cs.init()
    cs.fmu.doStep(0.0, 0.1)
    raw = getattr(cs.fmu.dll, function)
    raw.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(value_type)]
    raw.restype = ctypes.c_int
    value = value_type()
    assert raw(cs.fmu.component, 2, ctypes.byref(value)) == FMI2_DISCARD  # fmi2LastSuccessfulTime
    assert cs.log.last().startswith("2:") and function in cs.log.last()
    cs.fmu.doStep(0.1, 0.1)  # a discard changes nothing


# ------------------------------------------------------------------ log categories


def test_fmi2_only_the_enabled_categories_are_logged() -> None:
    fmu = Fmi2(fmu_path(2), logging_on=True)
    try:
        fmu.fmu.setupExperiment(startTime=0.0)
        assert "logCalls" in fmu.log.categories  # loggingOn at instantiation: calls logged
        fmu.fmu.setDebugLogging(True, ["logStatusError"])
        fmu.log.clear(), fmu.log.categories.clear()
        fmu.fmu.enterInitializationMode()
        fmu.fmu.exitInitializationMode()
        assert fmu.log == []  # no call log any more
        assert status_of(lambda: fmu.fmu.setReal([fmu.vr["v_f"]], [99.0])) == FMI2_ERROR
        assert fmu.log.categories == ["logStatusError"]
        fmu.fmu.setDebugLogging(False, ["logStatusError"])
        assert status_of(lambda: fmu.fmu.setReal([fmu.vr["v_f"]], [99.0])) == FMI2_ERROR
        assert len(fmu.log) == 1  # the importer switched errors off too
        fmu.fmu.setDebugLogging(True, [])  # no list: every category
        fmu.fmu.doStep(0.0, 0.1)
        assert fmu.log.categories[-1] == "logCalls"
    finally:
        fmu.close()


def test_fmi2_an_unknown_category_is_refused_and_nothing_changes(cs: Fmi2) -> None:
    with pytest.raises(FMICallException):
        cs.fmu.setDebugLogging(True, ["logCalls", "logEverything"])
    assert "unknown log category 'logEverything'" in cs.log.last()
    cs.fmu.setupExperiment(startTime=0.0)
    assert "logCalls" not in cs.log.categories  # the known one in the list was not enabled


def test_fmi3_categories_are_honoured_and_unknown_ones_refused() -> None:
    fmu3 = Fmi3(logging_on=True)
    try:
        fmu3.fmu.setDebugLogging(True, ["logStatusDiscard"])
        fmu3.log.clear(), fmu3.log.categories.clear()
        fmu3.fmu.enterInitializationMode()
        assert fmu3.log == []
        assert status_of(lambda: fmu3.fmu.setFloat64([fmu3.vr["d2"]], [0.0])) == 2
        assert fmu3.log.categories == ["logStatusDiscard"]
        assert status_of(lambda: fmu3.fmu.setDebugLogging(True, ["verbose"])) == 3
        assert fmu3.log.categories == ["logStatusDiscard"]  # errors were not enabled
    finally:
        fmu3.close()


def test_declared_log_categories_are_the_known_ones() -> None:
    for version in (2, 3):
        md = read_model_description(str(fmu_path(version)))
        names = {c.name for c in md.logCategories}
        assert names == {"logCalls", "logStatusError", "logStatusDiscard"}


# ------------------------------------------------------------------ log text


def as_an_fmi2_importer_shows_it(message: str, names: dict[int, str]) -> str:
    """FMI 2.0.4 2.1.5: printf format, '#r<vr>#' is the variable's name, '##' a literal '#'."""
    text = message.replace("%%", "\0")
    assert "%" not in text, "an unescaped % reaches the importer's printf"
    text = re.sub(r"##|#r(\d+)#", lambda m: names[int(m[1])] if m[1] else "#", text)
    return text.replace("\0", "%")


@pytest.mark.parametrize("guid", ["{50%r27%}", "{#r27#}", "{100%d#}"])
def test_log_text_reaches_the_importer_as_written(guid: str) -> None:
    path = fmu_path(2)
    md = read_model_description(str(path))
    names = {v.valueReference: v.name for v in md.modelVariables}
    unzipped = extract(str(path))
    try:
        fmu = FMU2Slave(
            guid=guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier
        )
        log = Logged()
        with pytest.raises(Exception, match="instantiate"):
            fmu.instantiate(callbacks=fmi2_callbacks(log))
        shown = as_an_fmi2_importer_shows_it(log.last()[2:], names)
        assert f"GUID {guid} does not match" in shown
        assert "v_f" not in shown
        fmu.freeLibrary()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)


# ------------------------------------------------------------------ model description


def declared_dependencies(version: int) -> dict[str, set[str]]:
    md = read_model_description(str(fmu_path(version)))
    return {
        u.variable.name: {d.name for d in u.dependencies}
        for u in md.outputs + (md.derivatives if version == 2 else [])
    }


def test_every_output_and_derivative_declares_its_dependencies() -> None:
    for version in (2, 3):
        md = read_model_description(str(fmu_path(version)))
        for unknown in md.outputs + md.derivatives:
            assert unknown.dependencies is not None, unknown.variable.name
    fmi3 = declared_dependencies(3)
    assert fmi3["v_act"] == {"v_f"}
    assert all(not deps for name, deps in fmi3.items() if name != "v_act")  # no feedthrough


def test_co_simulation_outputs_react_to_inputs_only_as_declared(cs: Fmi2) -> None:
    """Direct feedthrough measured: setting an input before a step changes exactly the outputs
    whose dependencies name it."""
    cs.init(gamma0=0.2, phi0=0.1, beta0=0.05)
    md = read_model_description(str(fmu_path(3)))
    names = [u.variable.name for u in md.outputs]
    declared = declared_dependencies(3)
    for value, name in ((1.0, "v_f"), (0.2, "omega1"), (-0.3, "omega2")):
        before = cs.get(*names)
        cs.set(**{name: value})
        changed = {n for n, a, b in zip(names, before, cs.get(*names), strict=True) if a != b}
        assert changed == {n for n in names if name in declared[n]}, name


def test_model_exchange_derivatives_depend_only_on_what_they_declare(me: Fmi2) -> None:
    """Each state and input perturbed in turn: a derivative that changes must name it."""
    me.init(tau_gamma=0.3, tau_phi=0.4, tau_v=0.5, gamma0=0.2, phi0=0.1, beta0=0.1, v_f0=1.0)
    me.fmu.enterContinuousTimeMode()
    me.set(v_f=1.2, omega1=0.1, omega2=-0.2)
    md = read_model_description(str(fmu_path(2)))
    states = [d.variable.derivative.name for d in md.derivatives]
    ders = [d.variable.name for d in md.derivatives]
    declared = declared_dependencies(2)
    x0 = np.array([0.3, -0.2, 0.4, 0.2, 0.1, 0.1, 0.25, 0.15, 1.0])

    def derivatives(x: np.ndarray) -> np.ndarray:
        me.fmu.fmi2SetContinuousStates(me.fmu.component, (ctypes.c_double * 9)(*x), 9)
        out = (ctypes.c_double * 9)()
        me.fmu.fmi2GetDerivatives(me.fmu.component, out, 9)
        return np.array(out)

    base = derivatives(x0)
    seen: set[tuple[str, str]] = set()
    for i, state in enumerate(states):
        x = x0.copy()
        x[i] += 1e-3
        for der, a, b in zip(ders, base, derivatives(x), strict=True):
            if a != b:
                seen.add((der, state))
    derivatives(x0)
    for name, value in (("v_f", 1.3), ("omega1", 0.2), ("omega2", -0.1)):
        old = me.get(name)[0]
        me.set(**{name: value})
        for der, a, b in zip(ders, base, derivatives(x0), strict=True):
            if a != b:
                seen.add((der, name))
        me.set(**{name: old})
    for der, known in seen:
        assert known in declared[der], (der, known)
    assert len(seen) >= 25  # the perturbations really moved the derivatives


def test_units_version_and_generation_time_are_declared() -> None:
    for version in (2, 3):
        md = read_model_description(str(fmu_path(version)))
        assert re.fullmatch(r"\d+\.\d+\.\d+", md.version)
        stamp = datetime.datetime.fromisoformat(md.generationDateAndTime.replace("Z", "+00:00"))
        assert stamp.tzinfo is not None
        for v in md.modelVariables:
            if v.type == "Float64" or v.type == "Real":
                assert v.unit, v.name
    md2 = read_model_description(str(fmu_path(2)))
    units = {v.name: v.unit for v in md2.modelVariables}
    assert units["der(x_t)"] == "m/s" and units["der(gamma)"] == "rad/s"
    assert units["der(v_act)"] == "m/s2"
    md3 = read_model_description(str(fmu_path(3)))
    assert {v.name: v.unit for v in md3.modelVariables}["time"] == "s"


C_ROW = re.compile(
    r'\[VR_\w+\] = \{"(?P<name>[^"]+)", KIND_(?P<kind>\w+), (?P<start>[^,]+), (?P<range>[^}]+)\}'
)
KIND = {"INDEPENDENT": "independent", "STATE": None, "CALCULATED": None}


def c_table() -> list[dict[str, object]]:
    """The variable table of fmu/src/config.h, as written."""
    text = (REPO / "fmu" / "src" / "config.h").read_text()
    rows = []
    for m in C_ROW.finditer(text):
        start = eval(m["start"].replace("DEG", "(3.14159265358979323846 / 180)"))
        bounds = m["range"].strip()
        if bounds == "ANY":
            lo, hi = None, None
        elif bounds.startswith("AT_LEAST"):
            lo, hi = float(bounds[9:-1]), None
        else:
            lo, hi = (float(b) for b in bounds.split(","))
        rows.append({"name": m["name"], "kind": m["kind"], "start": start, "min": lo, "max": hi})
    return rows


@pytest.mark.parametrize("version", [2, 3])
def test_model_description_matches_the_c_variable_table(version: int) -> None:
    rows = c_table()
    md = read_model_description(str(fmu_path(version)))
    by_vr = {v.valueReference: v for v in md.modelVariables}
    for vr, row in enumerate(rows):
        if vr not in by_vr:  # FMI 2 has no time variable; FMI 3 CS no derivatives
            assert (version, row["kind"]) in {(2, "INDEPENDENT"), (3, "CALCULATED")}, row
            continue
        v = by_vr[vr]
        assert v.name == row["name"]
        if row["kind"] in ("INPUT", "PARAMETER"):
            assert v.causality == row["kind"].lower()
            assert float(v.start) == pytest.approx(row["start"], rel=1e-15)
            assert (None if v.min is None else float(v.min)) == row["min"], v.name
            assert (None if v.max is None else float(v.max)) == row["max"], v.name
        else:
            assert v.causality in ("output", "local", "independent") and v.min is None
    assert len(rows) == max(by_vr) + 1


def test_documentation_entry_points() -> None:
    with zipfile.ZipFile(fmu_path(2)) as z:
        assert "documentation/_main.html" in z.namelist()
        assert "<html" in z.read("documentation/_main.html").decode()
    with zipfile.ZipFile(fmu_path(3)) as z:
        assert "documentation/index.html" in z.namelist()
        assert not any(n.endswith(".md") for n in z.namelist() if n.startswith("documentation/"))


def test_model_exchange_declares_and_gives_its_event_indicators(me: Fmi2) -> None:
    md = read_model_description(str(fmu_path(2)))
    assert md.numberOfEventIndicators == 5
    me.init(gamma0=0.5, phi0=-0.25, beta0=0.1)
    z = (ctypes.c_double * 5)()
    me.fmu.fmi2GetEventIndicators(me.fmu.component, z, 5)
    limit = np.radians(60)
    expected = [limit - 0.5, limit - 0.25, limit - 0.5, limit - 0.25, np.pi / 2 - 0.1]
    np.testing.assert_allclose(list(z), expected, rtol=1e-15)
    me.expect_error(lambda: me.fmu.fmi2GetEventIndicators(me.fmu.component, z, 4), "expected 5")
    info = fmi2EventInfo()
    me.fmu.fmi2NewDiscreteStates(me.fmu.component, ctypes.byref(info))
    assert not info.valuesOfContinuousStatesChanged


# ------------------------------------------------------------------ build and portability


def test_the_format_attribute_is_guarded_for_other_compilers() -> None:
    for header in (REPO / "fmu" / "src").glob("*.h"):
        lines = header.read_text().splitlines()
        for i, line in enumerate(lines):
            if "__attribute__" in line:
                assert lines[i - 1].startswith("#if defined(__GNUC__)"), f"{header.name}:{i + 1}"


def test_build_description_and_readme_name_libm() -> None:
    with zipfile.ZipFile(fmu_path(3)) as z:
        build = z.read("sources/buildDescription.xml").decode()
        readme = z.read("sources/README.md").decode()
    assert '<Library name="m"' in build
    assert "-lm" in readme


HOST = r"""
#include <dlfcn.h>
#include <stdio.h>
int main(int argc, char **argv) {
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);  /* every symbol resolved now */
    if (!lib) { printf("%s\n", dlerror()); return 1; }
    const char *(*version)(void) = (const char *(*)(void))dlsym(lib, "fmi2GetVersion");
    printf("%s\n", version ? version() : "no fmi2GetVersion");
    return version ? 0 : 1;
}
"""


def test_the_readme_build_command_gives_a_library_a_c_host_can_load(tmp_path: Path) -> None:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    import fmpy

    headers = Path(fmpy.__file__).parent / "c-code"
    with zipfile.ZipFile(fmu_path(2)) as z:
        z.extractall(tmp_path / "fmu")
    sources = sorted(str(p) for p in (tmp_path / "fmu" / "sources").glob("*.c"))
    library = tmp_path / "ArticulatedTractorTrailer.so"
    compile_ = [cc, "-std=c99", "-O2", "-shared", "-fPIC", f"-I{headers}", *sources]
    subprocess.run([*compile_, "-o", str(library), "-lm"], check=True)
    (tmp_path / "host.c").write_text(HOST)
    host = tmp_path / "host"
    subprocess.run([cc, str(tmp_path / "host.c"), "-o", str(host), "-ldl"], check=True)
    out = subprocess.run([str(host), str(library)], capture_output=True, text=True)
    assert (out.returncode, out.stdout.strip()) == (0, "2.0")


@pytest.mark.parametrize(
    ("system", "cpu", "fmi2", "fmi3"),
    [
        ("Linux", "x86_64", "linux64", "x86_64-linux"),
        ("Linux", "aarch64", "aarch64-linux", "aarch64-linux"),
        ("Linux", "i686", "linux32", "x86-linux"),
        ("Darwin", "arm64", "aarch64-darwin", "aarch64-darwin"),
        ("Darwin", "x86_64", "darwin64", "x86_64-darwin"),
        ("Windows", "AMD64", "win64", "x86_64-windows"),
    ],
)
def test_cmake_platform_folders_follow_the_cpu(system: str, cpu: str, fmi2: str, fmi3: str) -> None:
    if shutil.which("cmake") is None:
        pytest.skip("cmake not on PATH")
    script = REPO / "fmu" / "cmake" / "fmi_platform.cmake"
    out = subprocess.run(
        ["cmake", f"-DSYSTEM={system}", f"-DPROCESSOR={cpu}", "-P", str(script)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stderr.split() == [fmi2, fmi3]


def test_cmake_refuses_a_cpu_it_cannot_name() -> None:
    if shutil.which("cmake") is None:
        pytest.skip("cmake not on PATH")
    script = REPO / "fmu" / "cmake" / "fmi_platform.cmake"
    out = subprocess.run(
        ["cmake", "-DSYSTEM=Linux", "-DPROCESSOR=sparc", "-P", str(script)],
        capture_output=True,
        text=True,
    )
    assert out.returncode != 0 and "sparc" in out.stderr
