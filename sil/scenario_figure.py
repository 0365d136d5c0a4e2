"""A scenario drawn: field outline, holes, worked area, rows, route and obstacles (one PNG)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from shapely.geometry import MultiPolygon

from controller.reference import TURN
from scenario import Scenario
from scenario.scenario import DEFAULT_TS


def draw_scenario(scenario: Scenario, png: Path) -> Path:
    reference = scenario.reference(DEFAULT_TS)
    fig, ax = plt.subplots(figsize=(9, 7))
    if scenario.field is not None:
        ax.fill(*scenario.field.exterior.xy, color="#e8f3df", label="field")
        ax.plot(*scenario.field.exterior.xy, color="#4d7a32", lw=1.2)
        for i, hole in enumerate(scenario.field.interiors):
            ax.fill(*hole.xy, color="#9cc3e6", label="hole" if i == 0 else None)
    if scenario.coverage is not None:
        area = scenario.coverage.area
        for i, poly in enumerate(area.geoms if isinstance(area, MultiPolygon) else [area]):
            ax.plot(
                *poly.exterior.xy,
                "--",
                color="#7a9a5a",
                lw=0.8,
                label="worked area" if i == 0 else None,
            )
    turn = reference.labels == TURN
    ax.plot(*reference.xy.T, color="0.6", lw=0.8)
    rows = np.where(turn, np.nan, 1.0)[:, None] * reference.xy
    ax.plot(*rows.T, color="#c2410c", lw=1.8, label="rows")
    ax.plot(
        *np.where(turn, 1.0, np.nan)[:, None].T * reference.xy.T,
        color="#2563eb",
        lw=1.2,
        label="turns",
    )
    ax.plot(*reference.xy[0], "go", label="start")
    ax.plot(*reference.xy[-1], "ks", label="end")
    for i, o in enumerate(scenario.spec.obstacles):
        ax.add_patch(
            plt.Circle((o.x, o.y), o.radius, color="k", label="obstacle" if i == 0 else None)
        )
    ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title=f"scenario {scenario.name}")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png
