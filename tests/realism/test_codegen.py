"""CasADi Functions compiled to C once (controller.codegen): cached by their source, rebuilt when
the cached library is broken, and without a C compiler the Functions themselves with one warning.
Small Functions here (a compile takes a fraction of a second); the EKF's library is checked in
test_estimator_replay.py."""

from __future__ import annotations

import logging
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from controller import codegen


def _functions(scale: float = 2.0) -> list[ca.Function]:
    x, y = ca.SX.sym("x", 3), ca.SX.sym("y")
    return [
        ca.Function("cg_test_f", [x, y], [scale * ca.sin(x) * y]),
        ca.Function("cg_test_g", [x], [ca.dot(x, x)]),
    ]


NAMES = ("cg_test_f", "cg_test_g")


def _compiled(scale: float = 2.0) -> tuple[list[ca.Function], bool]:
    return codegen.compiled("cg_test", lambda: _functions(scale), NAMES, key=f"scale {scale}")


def _evaluate(functions: list[ca.Function]) -> list[float]:
    f, g = functions
    x = np.array([0.1, -0.7, 2.0])
    return [*f(x, 1.5).full().ravel(), float(g(x).full()[0, 0])]


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("TRACTOR_SIL_CODEGEN_DIR", str(tmp_path))
    return tmp_path


def test_compiled_functions_give_the_same_numbers_and_are_cached(cache: Path) -> None:
    compiled, ok = _compiled()
    assert ok and [f.name() for f in compiled] == list(NAMES)
    assert _evaluate(compiled) == _evaluate(_functions())  # to the last bit
    (library,) = cache.glob("cg_test_*.so")
    source = codegen.source_code("cg_test", _functions())
    assert codegen.source_hash(library) == codegen.source_sha256(source)
    built = library.stat().st_mtime_ns
    calls: list[int] = []

    def build() -> list[ca.Function]:
        calls.append(1)
        return _functions()

    again, ok = codegen.compiled("cg_test", build, NAMES, key="scale 2.0")  # cached: not built
    assert ok and not calls and _evaluate(again) == _evaluate(_functions())
    assert library.stat().st_mtime_ns == built and list(cache.glob("cg_test_*.so")) == [library]
    changed, ok = _compiled(scale=3.0)  # another key: its own library
    assert ok and len(list(cache.glob("cg_test_*.so"))) == 2
    assert _evaluate(changed) == _evaluate(_functions(scale=3.0))
    assert not list(cache.glob(".build-*"))  # no temporary files left behind


def test_a_broken_cached_library_is_built_again(cache: Path) -> None:
    _compiled()
    (library,) = cache.glob("cg_test_*.so")
    library.write_bytes(b"not a shared library")
    compiled, ok = _compiled()
    assert ok and _evaluate(compiled) == _evaluate(_functions())
    assert library.read_bytes()[:4] == b"\x7fELF"


@pytest.mark.parametrize("compiler", ["/nonexistent/cc", "false"])
def test_without_a_working_compiler_the_functions_run_as_they_are_with_one_warning(
    cache: Path,
    monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
    compiler: str,
) -> None:
    monkeypatch.setenv("CC", compiler)  # missing, or one that fails
    with caplog.at_level(logging.WARNING, logger="tractor_sil.codegen"):
        result, ok = _compiled()
    assert not ok and _evaluate(result) == _evaluate(_functions())
    warnings = [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert len(warnings) == 1 and "not compiled to C" in warnings[0].getMessage()
    assert "\n" not in warnings[0].getMessage()
    assert not list(cache.glob("*.so")) and not list(cache.glob(".build-*"))


def test_an_unwritable_cache_directory_falls_back_too(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache directory should be")
    monkeypatch.setenv("TRACTOR_SIL_CODEGEN_DIR", str(blocker / "codegen"))
    with caplog.at_level(logging.WARNING, logger="tractor_sil.codegen"):
        _, ok = _compiled()
    assert not ok
    assert sum(r.levelno >= logging.WARNING for r in caplog.records) == 1


def test_the_ekf_library_in_the_cache_is_the_source_generated_now() -> None:
    """Its key is the defining modules' code: were one missing from DEFINING_MODULES, a change
    there would load a library of other expressions."""
    from controller import ekf_library

    assert ekf_library.library().compiled
    library = codegen.library_path(ekf_library.NAME, ekf_library.symbolic, ekf_library.key())
    source = codegen.source_code(ekf_library.NAME, ekf_library.symbolic())
    assert codegen.source_hash(library) == codegen.source_sha256(source)
