"""A scenario file for a rectangular field of straight rows (tests and benchmarks/path_cases.py)."""

from __future__ import annotations

from typing import Any

import tomli_w


def rectangle_field(name: str, length: float, rows: int, working_width: float, **path: Any) -> str:
    """`rows` rows of `length` m along x, `working_width` apart, the first on y = 0; no headland.
    `path` adds keys of the [path] table (turn, v_straight, ...); `description` goes on top."""
    description = path.pop("description", None)
    low, high = -working_width / 2, round((rows - 0.5) * working_width, 9)
    scenario: dict[str, Any] = {"name": name}
    if description is not None:
        scenario["description"] = description
    scenario["field"] = {
        "polygon": [[0.0, low], [length, low], [length, high], [0.0, high]],
        "crs": "local",
        "headland_width": 0.0,
    }
    scenario["path"] = {"working_width": working_width, "row_angle_deg": 0.0, **path}
    return tomli_w.dumps(scenario)
