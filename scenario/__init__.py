"""Scenarios as files: field, path, vehicle, plant and controller of a run in one TOML file.

Depends on `contract` and on the controller's data types only; the controller never imports it.
`load_scenario(name_or_file)` gives a `Scenario` whose plain objects (reference path, NMPC
options, plant parameters) the runner and the commands hand down.
"""

from scenario.errors import ScenarioError
from scenario.scenario import BUILTIN_DIR, Scenario, builtin_names, load_scenario

__all__ = ["BUILTIN_DIR", "Scenario", "ScenarioError", "builtin_names", "load_scenario"]
