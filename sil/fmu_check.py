"""Is a user's plant FMU usable here? FMI 2.0 Co-Simulation with the loop's variables, under the
project FMU's names or mapped to the FMU's own ([plant] variables, sil.fmu_variables).

Checked before anything is written, so a wrong FMU is one clear line, not a failed run folder.
"""

from __future__ import annotations

import zipfile
from collections.abc import Iterable
from pathlib import Path

from fmpy import read_model_description
from fmpy.model_description import ModelDescription

from sil.fmu_variables import INPUTS, KNOWN, POSE_PARAMETERS, REQUIRED_OUTPUTS, VariableNames


class FmuCheckError(ValueError):
    """The FMU cannot be the plant (message names the file and the fault)."""


def check_plant_fmu(
    path: Path, parameters: Iterable[str] = (), names: VariableNames | None = None
) -> Path:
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
    check_interface(md, path, parameters, names or VariableNames())
    return path.resolve()


def check_interface(
    md: ModelDescription, path: Path, parameters: Iterable[str], names: VariableNames
) -> None:
    """FMI 2.0 Co-Simulation, every input, output and pose parameter the loop uses, and the
    `parameters` it sets: the first one missing is named (with its mapped FMU name)."""
    if md.fmiVersion != "2.0":
        raise FmuCheckError(
            f"plant FMU {path} is FMI {md.fmiVersion}; the loop runs FMI 2.0 Co-Simulation FMUs"
        )
    if md.coSimulation is None:
        raise FmuCheckError(f"plant FMU {path} is Model Exchange only; it needs Co-Simulation")
    declared = {v.name for v in md.modelVariables}
    for ours, theirs in names.mapping.items():
        if theirs not in declared:
            raise FmuCheckError(
                f"plant FMU {path}: plant.variables.{ours} = {theirs!r} is not a variable of "
                "its modelDescription.xml"
            )
    visible = names.ours(declared)
    causality = {visible[v.name]: v.causality for v in md.modelVariables if v.name in visible}
    wanted = [(n, "input", "") for n in INPUTS] + [(n, "output", "") for n in REQUIRED_OUTPUTS]
    wanted += [(n, "parameter", " (start pose)") for n in POSE_PARAMETERS]
    wanted += [(n, "parameter", " (plant.parameters)") for n in parameters]
    for ours, kind, role in wanted:
        found = causality.get(ours)
        if found != kind:
            why = "is missing" if found is None else f"has causality {found!r}, not {kind!r}"
            mappable = ours in KNOWN and ours not in names.mapping
            hint = f'; map it: [plant] variables = {{{ours} = "..."}}' if mappable else ""
            raise FmuCheckError(
                f"plant FMU {path}: {kind} {names.describe(ours)}{role} {why}{hint}"
            )
