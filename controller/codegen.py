"""CasADi Functions compiled to C once and loaded with casadi.external.

CasADi's virtual machine evaluates an SX Function at several ns per instruction (the EKF's RK4
Jacobian: ~40 µs); the same expression compiled by the system C compiler runs in a few µs. The
shared library is built once into the cache directory, found by a key (the code that defines
the Functions, the compiler flags and the CasADi version; the generated source's own hash is
kept beside it and checked by the tests) (`make setup` does it; otherwise the first use,
a few seconds of compiler) and reused by every later process, never rebuilt while the source is
unchanged. Without a C compiler, or when compiling or loading fails, the Functions are returned
as they are (CasADi's virtual machine: the same numbers, slower) with one warning line."""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

import casadi as ca

log = logging.getLogger("tractor_sil.codegen")

# -O1: as fast here as -O2 at half the compile time; no FMA contraction: the numbers of CasADi's
# virtual machine, on every architecture.
FLAGS = ("-O1", "-ffp-contract=off", "-fPIC", "-shared")
COMPILE_TIMEOUT_S = 300
REPO = Path(__file__).resolve().parents[1]


def cache_directory() -> Path:
    """$TRACTOR_SIL_CODEGEN_DIR, else build/codegen of a source checkout, else the user cache."""
    configured = os.environ.get("TRACTOR_SIL_CODEGEN_DIR")
    if configured:
        return Path(configured)
    if (REPO / "pyproject.toml").is_file():
        return REPO / "build" / "codegen"
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "tractor-sil" / "codegen"


def compiler() -> str | None:
    """$CC, else cc or gcc on the PATH (None: none)."""
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def compiled(
    name: str, build: Callable[[], Sequence[ca.Function]], names: Sequence[str], key: str
) -> tuple[list[ca.Function], bool]:
    """The Functions `names` that build() makes, from the compiled C library `name` (True), or
    on any failure build()'s Functions themselves with one warning line (False). key: a text
    that changes whenever build()'s source could (the defining modules' code): a cached library
    is found by it without calling build(), which takes a second."""
    try:
        library = library_path(name, build, key)
        return [ca.external(n, str(library)) for n in names], True
    except (OSError, RuntimeError, subprocess.SubprocessError) as error:
        text = str(error).strip()
        reason = text.splitlines()[0] if text else type(error).__name__
        log.warning(
            "%s: not compiled to C (%s); CasADi's virtual machine evaluates it (same numbers, "
            "slower)",
            name,
            reason[:200],
        )
        return list(build()), False


def library_path(name: str, build: Callable[[], Sequence[ca.Function]], key: str) -> Path:
    """The shared library, built from build()'s source if it is not in the cache yet (or does
    not load). Beside it, `.source-sha256`: the hash of the source it was built from."""
    digest = hashlib.sha256("\n".join([key, *FLAGS, ca.__version__]).encode()).hexdigest()[:16]
    directory = cache_directory()
    library = directory / f"{name}_{digest}.so"
    if library.is_file() and _loads(library):
        return library
    directory.mkdir(parents=True, exist_ok=True)
    source = source_code(name, build())
    _build(source, library)
    return library


def source_hash(library: Path) -> str:
    """The hash of the source library was built from (as source_sha256 gives it)."""
    return library.with_suffix(".source-sha256").read_text().strip()


def source_sha256(source: str) -> str:
    return hashlib.sha256(source.encode()).hexdigest()


def source_code(name: str, functions: Sequence[ca.Function]) -> str:
    """The C source of functions (CasADi's code generator, with its external-call interface)."""
    generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    for f in functions:
        generator.add(f)
    return generator.dump()


def _loads(library: Path) -> bool:
    try:
        ca.Importer(str(library), "dll")
    except RuntimeError:
        log.warning("%s does not load: building it again", library)
        return False
    return True


def _build(source: str, library: Path) -> None:
    """Compile into a temporary file beside library, then rename it: a process compiling the same
    source at the same time, or one killed half-way, never leaves a half-written library."""
    cc = compiler()
    if cc is None:
        raise OSError("no C compiler (cc, gcc, or $CC)")
    with tempfile.TemporaryDirectory(dir=library.parent, prefix=".build-") as work:
        c_file, so_file = Path(work) / f"{library.stem}.c", Path(work) / library.name
        c_file.write_text(source)
        result = subprocess.run(
            [cc, *FLAGS, str(c_file), "-o", str(so_file), "-lm"],
            capture_output=True,
            text=True,
            timeout=COMPILE_TIMEOUT_S,
            check=False,
        )
        if result.returncode != 0:
            raise RuntimeError(f"{cc} failed: {(result.stderr or result.stdout).strip()}")
        hash_file = Path(work) / "source-sha256"
        hash_file.write_text(source_sha256(source) + "\n")
        os.replace(hash_file, library.with_suffix(".source-sha256"))
        os.replace(so_file, library)
    log.info("compiled %s", library)
