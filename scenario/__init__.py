"""Scenarios as files: field, path, vehicle, plant and controller of a run in one TOML file.

Depends on `contract` and on the controller's data types only; the controller never imports it.
`load_scenario(name_or_file)` gives a `Scenario` whose plain objects (reference path, NMPC
options, plant parameters) the runner and the commands hand down. Only the error type is loaded
eagerly: the rest (pydantic, shapely) loads on first use, so every command starts fast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from scenario.errors import ScenarioError

if TYPE_CHECKING:
    from scenario.scenario import BUILTIN_DIR, Scenario, builtin_names, load_scenario

__all__ = ["BUILTIN_DIR", "Scenario", "ScenarioError", "builtin_names", "load_scenario"]


def __getattr__(name: str) -> Any:
    if name in ("BUILTIN_DIR", "Scenario", "builtin_names", "load_scenario"):
        from scenario import scenario as module

        return getattr(module, name)
    raise AttributeError(f"module 'scenario' has no attribute {name!r}")
