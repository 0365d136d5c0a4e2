"""Is a user's plant FMU usable here? FMI 2.0 Co-Simulation with the built FMU's variables.

Checked before anything is written, so a wrong FMU is one clear line, not a failed run folder.
"""

from __future__ import annotations

import zipfile
from collections.abc import Iterable
from pathlib import Path

from fmpy import read_model_description

INPUTS = ("v_f", "omega1", "omega2")
OUTPUTS = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi", "x_f", "y_f")


class FmuCheckError(ValueError):
    """The FMU cannot be the plant (message names the file and the fault)."""


def check_plant_fmu(path: Path, parameters: Iterable[str] = ()) -> Path:
    """The FMU's absolute path, or FmuCheckError naming what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise FmuCheckError(f"plant FMU {path} not found")
    if not zipfile.is_zipfile(path):
        raise FmuCheckError(f"plant FMU {path} is not an FMU (not a zip archive)")
    try:
        md = read_model_description(str(path))
    except Exception as exc:  # fmpy raises several types for a broken modelDescription.xml
        raise FmuCheckError(f"plant FMU {path}: unreadable modelDescription.xml ({exc})") from exc
    if md.fmiVersion != "2.0":
        raise FmuCheckError(
            f"plant FMU {path} is FMI {md.fmiVersion}; the loop runs FMI 2.0 Co-Simulation FMUs"
        )
    if md.coSimulation is None:
        raise FmuCheckError(f"plant FMU {path} is Model Exchange only; it needs Co-Simulation")
    causality = {v.name: v.causality for v in md.modelVariables}
    missing = [n for n in INPUTS if causality.get(n) != "input"]
    missing += [n for n in OUTPUTS if causality.get(n) != "output"]
    if missing:
        raise FmuCheckError(f"plant FMU {path} lacks the variables {missing} (input/output)")
    unknown = [n for n in parameters if causality.get(n) != "parameter"]
    if unknown:
        raise FmuCheckError(f"plant FMU {path} has no parameters {unknown} (plant.parameters)")
    return path.resolve()
