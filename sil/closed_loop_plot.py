"""Figure of a closed-loop run: path, trailer and front axle traces, and the world-frame errors."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def plot_trajectory(npz: Path, png: Path, title: str = "") -> None:
    d = np.load(npz)
    fig, (ax, ax_e) = plt.subplots(1, 2, figsize=(13, 5.5), width_ratios=[1.1, 1])
    ax.plot(d["path_xy"][:, 0], d["path_xy"][:, 1], "k--", lw=1, label="reference path")
    ax.plot(d["state"][:, 0], d["state"][:, 1], lw=1.5, label="trailer axle")
    ax.plot(d["front_xy"][:, 0], d["front_xy"][:, 1], lw=1, alpha=0.8, label="front axle")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="center", fontsize=8)
    ax.set_title(title, fontsize=10)
    n = min(len(d["time"]), len(d["ref_xy"]))
    err = d["state"][:n, 0:2] - d["ref_xy"][:n]
    ax_e.plot(d["time"][:n], err[:, 0], lw=1, label="e_x (trailer)")
    ax_e.plot(d["time"][:n], err[:, 1], lw=1, label="e_y (trailer)")
    turn = d["ref_label"][:n] == "turn"
    lo, hi = ax_e.get_ylim()
    ax_e.fill_between(d["time"][:n], lo, hi, where=turn, color="0.9", label="turn")
    ax_e.set_ylim(lo, hi)
    ax_e.set_xlabel("t [s]")
    ax_e.set_ylabel("world-frame error [m]")
    ax_e.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
