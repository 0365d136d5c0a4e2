"""Draws docs/figures/geometry.png: the tractor-trailer geometry and sign conventions.

Run: .venv/bin/python docs/figures/make_geometry.py
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Arc, FancyArrowPatch

L_F, L_R, D1, D2 = 0.8, 1.3, 0.5, 1.3
THETA_R, GAMMA, BETA, PHI = math.radians(25), math.radians(30), math.radians(15), math.radians(20)


def e(theta: float) -> np.ndarray:
    return np.array([math.cos(theta), math.sin(theta)])


def axle(ax, centre: np.ndarray, heading: float, half: float = 0.35, color: str = "k") -> None:
    n = e(heading + math.pi / 2) * half
    ax.plot(*np.transpose([centre - n, centre + n]), color=color, lw=3, solid_capstyle="butt")


def wheel_direction(ax, centre: np.ndarray, heading: float, color: str) -> None:
    ax.add_patch(
        FancyArrowPatch(
            centre,
            centre + 0.55 * e(heading),
            arrowstyle="-|>",
            mutation_scale=12,
            color=color,
            lw=1.5,
        )
    )


def angle_arc(ax, centre, start: float, end: float, r: float, label: str, color: str) -> None:
    lo, hi = sorted((math.degrees(start), math.degrees(end)))
    ax.add_patch(Arc(centre, 2 * r, 2 * r, theta1=lo, theta2=hi, color=color, lw=1.2))
    mid = (start + end) / 2
    ax.annotate(
        label, centre + (r + 0.12) * e(mid), color=color, ha="center", va="center", fontsize=11
    )


def main() -> None:
    theta_t, theta_f = THETA_R - BETA, THETA_R + GAMMA
    trailer = np.array([0.0, 0.0])
    hitch = trailer + D2 * e(theta_t)
    rear = hitch + D1 * e(THETA_R)
    joint = rear + L_R * e(THETA_R)
    front = joint + L_F * e(theta_f)

    fig, ax = plt.subplots(figsize=(9, 6.2))
    ax.plot(*np.transpose([trailer, hitch]), color="tab:blue", lw=2, label="trailer: d2")
    ax.plot(
        *np.transpose([hitch, rear, joint]),
        color="tab:orange",
        lw=2,
        label="rear block: d1 (hitch behind rear axle), L_r",
    )
    ax.plot(*np.transpose([joint, front]), color="tab:green", lw=2, label="front block: L_f")
    for centre, heading, color in [
        (trailer, theta_t, "tab:blue"),
        (rear, THETA_R, "tab:orange"),
        (front, theta_f + PHI, "tab:green"),
    ]:
        axle(ax, centre, heading, color=color)
        wheel_direction(ax, centre, heading, color)
    for p, name in [
        (trailer, "T = (x_t, y_t)"),
        (hitch, "H = (x_h, y_h)"),
        (rear, "R = (x_r, y_r)"),
        (joint, "J (articulation)"),
        (front, "F = (x_f, y_f)"),
    ]:
        ax.plot(*p, "ko", ms=4)
        ax.annotate(name, p + np.array([0.08, -0.28]), fontsize=9)
    # angles, all counter-clockwise positive
    for base, theta, color, label in [
        (trailer, theta_t, "tab:blue", "θ_t"),
        (rear, THETA_R, "tab:orange", "θ_r"),
    ]:
        ax.plot(*np.transpose([base, base + np.array([0.9, 0.0])]), "k:", lw=0.8)
        angle_arc(ax, base, 0.0, theta, 0.7, label, color)
    ax.plot(*np.transpose([joint, joint + 0.9 * e(THETA_R)]), ":", color="tab:orange", lw=0.8)
    angle_arc(ax, joint, THETA_R, theta_f, 0.6, "γ", "tab:green")
    ax.plot(*np.transpose([front, front + 0.8 * e(theta_f)]), ":", color="tab:green", lw=0.8)
    angle_arc(ax, front, theta_f, theta_f + PHI, 0.55, "φ", "tab:red")
    ax.plot(*np.transpose([hitch, hitch + 0.9 * e(theta_t)]), ":", color="tab:blue", lw=0.8)
    angle_arc(ax, hitch, theta_t, THETA_R, 0.45, "β", "tab:purple")
    ax.add_patch(FancyArrowPatch((-0.6, -0.9), (0.2, -0.9), arrowstyle="-|>", mutation_scale=12))
    ax.add_patch(FancyArrowPatch((-0.6, -0.9), (-0.6, -0.1), arrowstyle="-|>", mutation_scale=12))
    ax.annotate("x", (0.25, -0.95))
    ax.annotate("y", (-0.65, -0.02))
    ax.set_title(
        "Articulated tractor-trailer: state x = [x_t, y_t, θ_r, γ, β, φ], β = θ_r − θ_t\n"
        "all angles counter-clockwise (left) positive; arrows: no-slip directions"
    )
    ax.text(
        0.02,
        0.02,
        "R = T + d2·e(θ_t) + d1·e(θ_r)    F = R + L_r·e(θ_r) + L_f·e(θ_r+γ)\n"
        "no lateral slip at T (θ_t), R (θ_r), F (θ_r+γ+φ); v_f = speed of F",
        transform=ax.transAxes,
        fontsize=9,
        family="monospace",
    )
    ax.set_aspect("equal")
    ax.legend(loc="upper left", fontsize=9)
    ax.set_xlim(-1.0, 4.6)
    ax.set_ylim(-1.3, 3.6)
    ax.axis("off")
    out = Path(__file__).with_name("geometry.png")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
