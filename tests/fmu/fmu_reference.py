"""An independent Python statement of the model (ARCHITECTURE.md section 3), for comparisons."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

PARAMS = {"L_f": 0.8, "L_r": 1.3, "d1": 0.5, "d2": 1.3}
Inputs = Callable[[float], tuple[float, float, float]]


def rhs(x: np.ndarray, u: tuple[float, float, float], p: dict[str, float] = PARAMS) -> np.ndarray:
    """d/dt [x_t, y_t, theta_r, gamma, beta, phi] for u = (v_f, omega1, omega2), no limits."""
    _, _, theta_r, gamma, beta, phi = x
    v_f, omega1, omega2 = u
    L_f, L_r, d1, d2 = p["L_f"], p["L_r"], p["d1"], p["d2"]
    theta_t = theta_r - beta
    theta_r_dot = (v_f * np.sin(gamma + phi) - L_f * np.cos(gamma) * omega1) / (
        L_r + L_f * np.cos(gamma)
    )
    v_r = v_f * np.cos(gamma + phi) + L_f * np.sin(gamma) * (theta_r_dot + omega1)
    theta_t_dot = (v_r * np.sin(beta) - d1 * theta_r_dot * np.cos(beta)) / d2
    return np.array(
        [
            v_r * np.cos(theta_r)
            + d1 * theta_r_dot * np.sin(theta_r)
            + d2 * theta_t_dot * np.sin(theta_t),
            v_r * np.sin(theta_r)
            - d1 * theta_r_dot * np.cos(theta_r)
            - d2 * theta_t_dot * np.cos(theta_t),
            theta_r_dot,
            omega1,
            theta_r_dot - theta_t_dot,
            omega2,
        ]
    )


def integrate(
    x0: np.ndarray, segments: list[tuple[float, tuple[float, float, float]]], p: dict = PARAMS
) -> list[np.ndarray]:
    """Piecewise-constant inputs (duration, u); returns the state at the end of each segment,
    integrated segment by segment with DOP853 at rtol = atol = 1e-12."""
    x = np.asarray(x0, dtype=float)
    out = []
    for duration, u in segments:
        sol = solve_ivp(
            lambda _t, y, u=u: rhs(y, u, p),
            (0.0, duration),
            x,
            method="DOP853",
            rtol=1e-12,
            atol=1e-12,
        )
        x = sol.y[:, -1]
        out.append(x)
    return out


def random_segments(
    rng: np.random.Generator, n: int, dt: float, omega_max: float = 0.26
) -> list[tuple[float, tuple[float, float, float]]]:
    """Random piecewise-constant inputs held for dt each, forward and backward speeds."""
    return [
        (dt, (float(rng.uniform(-2.0, 2.0)), *map(float, rng.uniform(-omega_max, omega_max, 2))))
        for _ in range(n)
    ]
