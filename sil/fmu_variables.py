"""The plant's variables under the names a user's FMU gives them.

The loop speaks the project FMU's names (v_f, gamma, d2, x_t0, ...). An FMU exported by another
tool names them its own way; a scenario's `[plant] variables = {gamma = "artic_angle"}` maps ours
to theirs, and every name not mapped is looked up as it is. The mapping covers inputs, outputs
and parameters alike.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

INPUTS = ("v_f", "omega1", "omega2")
# outputs the loop reads (states and the front axle for the tractor-only metrics)
REQUIRED_OUTPUTS = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi", "x_f", "y_f")
OTHER_OUTPUTS = ("v_act", "theta_t", "x_r", "y_r", "theta_f", "x_h", "y_h")
# the start pose is set through these at every (re)initialisation
POSE_PARAMETERS = ("x_t0", "y_t0", "theta_r0", "gamma0", "beta0", "phi0")
OTHER_PARAMETERS = (
    *("L_f", "L_r", "d1", "d2", "gamma_max", "phi_max", "beta_max"),
    *("tau_gamma", "tau_phi", "tau_v", "h_max", "v_f0"),
)
KNOWN = (*INPUTS, *REQUIRED_OUTPUTS, *OTHER_OUTPUTS, *POSE_PARAMETERS, *OTHER_PARAMETERS)


@dataclass(frozen=True)
class VariableNames:
    """Our name -> the FMU's name, for the variables that an FMU names differently."""

    mapping: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.mapping) - set(KNOWN))
        if unknown:
            raise ValueError(
                f"plant.variables: {unknown[0]!r} is not a plant variable; known: {', '.join(KNOWN)}"
            )
        for ours, theirs in self.mapping.items():
            if not isinstance(theirs, str) or not theirs.strip():
                raise ValueError(f"plant.variables.{ours} must be a non-empty name, got {theirs!r}")
        targets = list(self.mapping.values())
        twice = sorted({t for t in targets if targets.count(t) > 1})
        if twice:
            raise ValueError(f"plant.variables: {twice[0]!r} is the target of two variables")

    def fmu_name(self, ours: str) -> str:
        return self.mapping.get(ours, ours)

    def ours(self, fmu_names: Iterable[str]) -> dict[str, str]:
        """FMU name -> our name for every FMU variable the loop can see. An FMU variable that
        carries the name of a mapped one of ours is hidden (the mapping points elsewhere)."""
        back = {theirs: ours for ours, theirs in self.mapping.items()}
        return {n: back.get(n, n) for n in fmu_names if n in back or n not in self.mapping}

    def describe(self, ours: str) -> str:
        """How a message names a variable: ours, and the FMU's name if mapped."""
        theirs = self.fmu_name(ours)
        return ours if theirs == ours else f"{ours} (mapped to {theirs!r})"
