"""Symbolic pieces of one shooting interval: RK4 map and the stage Lagrangian's derivatives.

Stage k Lagrangian (casadi's sign convention, L = f + lam' g):
    (x_k - r_k)' Q (x_k - r_k) + u_k' R u_k + pi_k' F(x_k, u_k) + mu_k' h(x_k)
with pi_k the multipliers of the gap F(x_k, u_k) - x_{k+1} and mu_k those of the obstacle
constraints h(x_k) >= 0 (none by default).
"""

from __future__ import annotations

import casadi as ca

from controller.config import NmpcConfig
from controller.ocp import dims, model_function, obstacle_function, stage_cost, terminal_cost


def rk4(f: ca.Function, Ts: float, steps: int) -> ca.Function:
    """Explicit RK4 over one sample with `steps` substeps, input held constant."""
    x = ca.SX.sym("x", f.size1_in(0))
    u = ca.SX.sym("u", f.size1_in(1))
    return ca.Function("F", [x, u], [rk4_steps(f, x, u, Ts / steps, steps)], ["x", "u"], ["x_next"])


def rk4_steps(f: ca.Function, x: ca.SX, u: ca.SX, h: ca.SX | float, steps: int) -> ca.SX:
    """`steps` explicit RK4 steps of length h from x, input u held: the symbolic end state."""
    xk = x
    for _ in range(steps):
        k1 = f(xk, u)
        k2 = f(xk + h / 2 * k1, u)
        k3 = f(xk + h / 2 * k2, u)
        k4 = f(xk + h * k3, u)
        xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return xk


def obstacle_count(config: NmpcConfig) -> int:
    h = obstacle_function(config)
    return 0 if h is None else h.size1_out(0)


def convexified(H: ca.SX, floor: float) -> ca.SX:
    """Modified LDL' (Gill-Murray style): pivots d_j -> max(|d_j|, floor), then L D L'.

    A block whose pivots are all >= floor (positive definite) comes back unchanged; otherwise
    the negative curvature is mirrored. Symbolic, so it runs inside the compiled stage function.
    """
    n = H.size1()
    L = [[ca.SX(0) for _ in range(n)] for _ in range(n)]
    d = [ca.SX(0)] * n
    for j in range(n):
        dj = H[j, j] - sum((L[j][k] ** 2 * d[k] for k in range(j)), ca.SX(0))
        d[j] = ca.fmax(ca.fabs(dj), floor)
        L[j][j] = ca.SX(1)
        for i in range(j + 1, n):
            acc = H[i, j] - sum((L[i][k] * L[j][k] * d[k] for k in range(j)), ca.SX(0))
            L[i][j] = acc / d[j]
    Lm = ca.vertcat(*[ca.horzcat(*row) for row in L])
    return ca.mtimes([Lm, ca.diag(ca.vertcat(*d)), Lm.T])


def stage_function(config: NmpcConfig, rk4_steps: int, eig_floor: float) -> ca.Function:
    """(x, u, pi, mu, r) -> (A, B, F, Hess_wL, grad_x l, grad_u l, h, dh/dx) for one interval.

    Hess_wL is convexified (see `convexified`) so HPIPM's Riccati recursion is well posed.
    """
    F = rk4(model_function(config), config.Ts, rk4_steps)
    cost = stage_cost(config)
    nh = obstacle_count(config)
    nx, nu, nr = dims(config)
    x, u, r = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("r", nr)
    pi, mu = ca.SX.sym("pi", nx), ca.SX.sym("mu", nh)
    h = _obstacles(config, x)
    x_next = F(x, u)
    lagrangian = cost(x, r, u) + ca.dot(pi, x_next) + ca.dot(mu, h)
    w = ca.vertcat(x, u)
    return ca.Function(
        "stage",
        [x, u, pi, mu, r],
        [
            ca.jacobian(x_next, x),
            ca.jacobian(x_next, u),
            x_next,
            ca.densify(convexified(ca.hessian(lagrangian, w)[0], eig_floor)),
            ca.gradient(cost(x, r, u), x),
            ca.gradient(cost(x, r, u), u),
            h,
            ca.densify(ca.jacobian(h, x)),
        ],
    )


def terminal_function(config: NmpcConfig, eig_floor: float) -> ca.Function:
    """(x, mu, r) -> (Hess_x L_N, grad_x V, h, dh/dx) at the last node.

    With obstacles the Hessian is convexified like the stages': an active keep-out circle adds
    mu * (2/r^2) I with mu < 0, which outweighs P when the last node lies deep inside a pole
    that just entered the horizon, and the indefinite block made HPIPM fail (pole-field).
    """
    cost = terminal_cost(config)
    nh = obstacle_count(config)
    nx, _, nr = dims(config)
    x, r, mu = ca.SX.sym("x", nx), ca.SX.sym("r", nr), ca.SX.sym("mu", nh)
    h = _obstacles(config, x)
    hessian = ca.hessian(cost(x, r) + ca.dot(mu, h), x)[0]
    return ca.Function(
        "terminal",
        [x, mu, r],
        [
            ca.densify(convexified(hessian, eig_floor) if nh else hessian),
            ca.gradient(cost(x, r), x),
            h,
            ca.densify(ca.jacobian(h, x)),
        ],
    )


def _obstacles(config: NmpcConfig, x: ca.SX) -> ca.SX:
    h = obstacle_function(config)
    return ca.SX(0, 1) if h is None else h(x)
