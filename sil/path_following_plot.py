"""Side-by-side figure of one case: time-indexed vs path-parametrised formulation.

    .venv/bin/python -m sil.path_following_plot OUT.png TITLE TIME_DIR PATH_DIR

Each *_DIR is a `tractor-sil closed-loop --out` directory (trajectory.npz, metrics.json).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def _panel(ax: plt.Axes, run: Path, label: str) -> None:
    d = np.load(run / "trajectory.npz")
    metrics = json.loads((run / "metrics.json").read_text())
    path = metrics["tracking"]["path"]
    ax.plot(d["path_xy"][:, 0], d["path_xy"][:, 1], "k--", lw=1, label="path")
    ax.plot(d["state"][:, 0], d["state"][:, 1], lw=1.4, label="trailer axle")
    stopped = d["mode"] == "stop"
    if np.any(stopped):
        first = int(np.argmax(stopped))
        ax.plot(*d["state"][first, :2], "rx", ms=10, mew=2, label="controlled stop")
    reverse = d["applied"][:, 0] < -1e-3
    if np.any(reverse):
        ax.plot(d["state"][reverse, 0], d["state"][reverse, 1], "r.", ms=2, label="reversing")
    ax.plot(*d["state"][0, :2], "go", ms=6, label="start")
    ax.set_aspect("equal")
    ax.set_title(
        f"{label}, {float(d['time'][-1]):.0f} s: missed {path['missed_m']:.1f} m, "
        f"completed {100 * path['completed']:.0f} %",
        fontsize=10,
    )
    ax.set_xlabel("x [m]")
    ax.legend(loc="center", fontsize=7)


def plot_case(png: Path, title: str, time_run: Path, path_run: Path) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5), sharex=True, sharey=True)
    _panel(axes[0], time_run, "time-indexed (reference = time)")
    _panel(axes[1], path_run, "path-parametrised (default)")
    axes[0].set_ylabel("y [m]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    out, title, t_dir, p_dir = sys.argv[1:5]
    plot_case(Path(out), title, Path(t_dir), Path(p_dir))
