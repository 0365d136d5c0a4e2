"""Writing small scenario files for the tests."""

from __future__ import annotations

from pathlib import Path

import tomli_w

from scenario import Scenario


def write_toml(folder: Path, data: dict, name: str = "s.toml") -> Path:
    path = folder / name
    path.write_text(tomli_w.dumps(data))
    return path


def field_scenario(folder: Path, polygon: list, holes: list | None = None, **path: object) -> Path:
    data = {
        "name": "test-field",
        "field": {"polygon": polygon, "holes": holes or [], "crs": "local"},
        "path": {"working_width": 10.0, **path},
    }
    return write_toml(folder, data)


def load(path: Path) -> Scenario:
    return Scenario.from_file(path)
