"""Where the built plant FMUs are: $TRACTOR_SIL_FMU_DIR first, then <repo>/build/fmu."""

from __future__ import annotations

import os
from pathlib import Path

ENV_VAR = "TRACTOR_SIL_FMU_DIR"
REPO_ROOT = Path(__file__).resolve().parents[1]
BUILD_DIR = REPO_ROOT / "build" / "fmu"
FMU_FILES = {2: "ArticulatedTractorTrailer.fmu", 3: "ArticulatedTractorTrailer3.fmu"}


def fmu_path(fmi_version: int = 2) -> Path:
    """Absolute path of the built FMU for FMI version 2 (CS + ME) or 3 (CS)."""
    if fmi_version not in FMU_FILES:
        raise ValueError(f"fmi_version must be one of {sorted(FMU_FILES)}, got {fmi_version!r}")
    name = FMU_FILES[fmi_version]
    candidates = [Path(os.environ[ENV_VAR]) / name] if os.environ.get(ENV_VAR) else []
    candidates.append(BUILD_DIR / name)
    for candidate in candidates:
        if candidate.is_file():
            return candidate.resolve()
    searched = ", ".join(str(c) for c in candidates)
    raise FileNotFoundError(
        f"{name} not found (searched {searched}); run `make fmu` in {REPO_ROOT} to build it"
    )
