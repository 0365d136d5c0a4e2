"""The paper's figures of a run, from its trajectory.npz: the path over the field with tractor and
trailer, e_x and e_y, the joint angles gamma and phi, and the inputs v_f, omega1, omega2."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

DEG = 180.0 / np.pi


def write_figures(out: Path, title: str) -> list[Path]:
    d = np.load(out / "trajectory.npz")
    paths = [
        _trajectory(d, out / "trajectory.png", title),
        _errors(d, out / "errors.png"),
        _angles(d, out / "angles.png"),
        _inputs(d, out / "inputs.png"),
    ]
    plt.close("all")
    return paths


def _shade_turns(ax: plt.Axes, d: np.lib.npyio.NpzFile) -> None:
    turn = d["ref_label"] == "turn"
    t = d["time"][: len(turn)]
    ax.fill_between(
        t, 0, 1, where=turn[: len(t)], color="0.9", transform=ax.get_xaxis_transform(), label="turn"
    )


def _trajectory(d: np.lib.npyio.NpzFile, png: Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=(8, 7))
    ax.plot(d["path_xy"][:, 0], d["path_xy"][:, 1], "k--", lw=1, label="reference")
    ax.plot(d["state"][:, 0], d["state"][:, 1], lw=1.6, label="trailer axle")
    ax.plot(d["front_xy"][:, 0], d["front_xy"][:, 1], lw=1, alpha=0.8, label="tractor front axle")
    ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title=title)
    ax.legend(loc="center", fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    return png


def _errors(d: np.lib.npyio.NpzFile, png: Path) -> Path:
    n = min(len(d["time"]), len(d["ref_xy"]))
    e = d["state"][:n, 0:2] - d["ref_xy"][:n]
    fig, axes = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    for ax, col, name in zip(axes, (0, 1), ("e_x", "e_y"), strict=True):
        _shade_turns(ax, d)
        ax.plot(d["time"][:n], 100 * e[:, col], lw=1)
        ax.set_ylabel(f"{name} trailer [cm]")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title("trailer position error against the time-indexed reference (turns shaded)")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    return png


def _angles(d: np.lib.npyio.NpzFile, png: Path) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    for ax, col, name in zip(axes, (3, 5), ("articulation γ", "steering φ"), strict=True):
        ax.plot(d["time"], DEG * d["state"][:, col], lw=1)
        ax.set(xlabel="t [s]", ylabel=f"{name} [deg]")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    return png


def _inputs(d: np.lib.npyio.NpzFile, png: Path) -> Path:
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.6))
    labels = ("v_f [m/s]", "ω1 articulation rate [deg/s]", "ω2 steering rate [deg/s]")
    for i, (ax, label) in enumerate(zip(axes, labels, strict=True)):
        scale = 1.0 if i == 0 else DEG
        ax.plot(d["time"], scale * d["u"][:, i], lw=0.8)
        ax.set(xlabel="t [s]", ylabel=label)
        ax.grid(alpha=0.3)
    fig.suptitle("inputs applied by the tractor ECU (after CAN quantisation)")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    return png
