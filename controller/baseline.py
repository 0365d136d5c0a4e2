"""The paper's NMPC as published: 3-point Gauss-Legendre collocation, IPOPT (MUMPS), shifted warm start.

Decision variables are ordered stage-wise, w = [x_0, u_0, xc_0, x_1, u_1, xc_1, ..., x_N], with
xc_k the three collocation states of interval k; u is constant over each interval. Node 0 is fixed
to the measurement through its bounds (and left without the gamma/phi bounds, NOTES.md).
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from controller.config import NmpcConfig
from controller.model import NX as NX_VEHICLE
from controller.ocp import (
    GAMMA,
    PHI,
    PROGRESS,
    dims,
    input_bounds,
    lag_index,
    model_function,
    obstacle_function,
    ocp_arrays,
    stage_cost,
    terminal_cost,
)
from controller.solver_api import SolveResult

DEGREE = 3  # collocation points per interval


def collocation_matrices(degree: int = DEGREE) -> tuple[np.ndarray, np.ndarray]:
    """C[j, r]: derivative of Lagrange basis j at point r; D[j]: its value at the interval end."""
    tau = np.array([0.0, *ca.collocation_points(degree, "legendre")])
    C = np.zeros((degree + 1, degree + 1))
    D = np.zeros(degree + 1)
    for j in range(degree + 1):
        basis = np.poly1d([1.0])
        for r in range(degree + 1):
            if r != j:
                basis *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = basis(1.0)
        deriv = np.polyder(basis)
        C[j] = [deriv(t) for t in tau]
    return C, D


class BaselineSolver:
    """NmpcSolver for the published formulation (either controller model)."""

    def __init__(self, config: NmpcConfig) -> None:
        self.config = config
        self.nx, self.nu, self.nr = dims(config)
        self.stage = self.nx + self.nu + DEGREE * self.nx  # variables per interval
        self._u_bounds = input_bounds(config)
        self._arrays = ocp_arrays(config)
        self._build()
        self.reset()

    # -- problem construction -------------------------------------------------------------
    def _build(self) -> None:
        cfg, a = self.config, self._arrays
        N, h = cfg.N, cfg.Ts
        NX, NU, STAGE = self.nx, self.nu, self.stage
        f, l_cost, v_cost = model_function(cfg), stage_cost(cfg), terminal_cost(cfg)
        obstacles = obstacle_function(cfg)
        C, D = collocation_matrices()
        w = ca.SX.sym("w", N * STAGE + NX)
        x_ref = ca.SX.sym("x_ref", self.nr, N + 1)
        u_prev = ca.SX.sym("u_prev", NU)
        cost, g, lbg, ubg = 0, [], [], []
        u_last = u_prev
        for k in range(N):
            xk, uk, xc = self._unpack_stage(w, k)
            x_next = self._node(w, k + 1)
            nodes = [xk, *xc]
            for r in range(1, DEGREE + 1):
                slope = sum(C[j, r] * nodes[j] for j in range(DEGREE + 1))
                g.append(slope - h * f(nodes[r], uk))
            g.append(x_next - sum(D[j] * nodes[j] for j in range(DEGREE + 1)))
            lbg += [0.0] * (NX * (DEGREE + 1))
            g.append(uk - u_last)
            lbg += list(-a.du_max)
            if obstacles is not None:
                h_k = obstacles(x_next)
                g.append(h_k)
                lbg += [0.0] * h_k.numel()
            cost += l_cost(xk, x_ref[:, k], uk)
            u_last = uk
        cost += v_cost(self._node(w, N), x_ref[:, N])
        g_all = ca.vertcat(*g)
        ubg = self._upper_bounds(lbg, a.du_max, obstacles)
        params = ca.vertcat(ca.vec(x_ref), u_prev)
        options = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": cfg.max_iter,
            "ipopt.linear_solver": "mumps",
        }
        self._solver = ca.nlpsol(
            "nmpc", "ipopt", {"x": w, "f": cost, "g": g_all, "p": params}, options
        )
        self._lbg, self._ubg = np.array(lbg), ubg
        self._lbw, self._ubw = self._variable_bounds()

    def _upper_bounds(
        self, lbg: list[float], du_max: np.ndarray, obstacles: ca.Function | None
    ) -> np.ndarray:
        # Equalities have ub = lb = 0, rate limits are symmetric, obstacle levels have no upper bound.
        ub = -np.array(lbg)
        NX, NU = self.nx, self.nu
        per_stage = NX * (DEGREE + 1) + NU + (obstacles.size1_out(0) if obstacles else 0)
        for k in range(self.config.N):
            start = k * per_stage + NX * (DEGREE + 1) + NU
            ub[start : k * per_stage + per_stage] = np.inf
        return np.where(ub == -0.0, 0.0, ub)

    def _variable_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        a, N = self._arrays, self.config.N
        NX, NU, STAGE = self.nx, self.nu, self.stage
        lb = np.full(N * STAGE + NX, -np.inf)
        ub = np.full(N * STAGE + NX, np.inf)
        for k in range(N + 1):
            s = k * STAGE
            if k > 0:  # node 0 is set to the measurement at every solve
                lb[s : s + NX], ub[s : s + NX] = a.x_lb, a.x_ub
            if k < N:
                lb[s + NX : s + NX + NU], ub[s + NX : s + NX + NU] = a.u_lb, a.u_ub
        return lb, ub

    def _node(self, w: ca.SX, k: int) -> ca.SX:
        return w[k * self.stage : k * self.stage + self.nx]

    def _unpack_stage(self, w: ca.SX, k: int) -> tuple[ca.SX, ca.SX, list[ca.SX]]:
        NX, NU, STAGE = self.nx, self.nu, self.stage
        s = k * STAGE
        xc = [w[s + NX + NU + j * NX : s + NX + NU + (j + 1) * NX] for j in range(DEGREE)]
        return w[s : s + NX], w[s + NX : s + NX + NU], xc

    # -- solving -----------------------------------------------------------------------------
    def reset(self) -> None:
        self._w_guess: np.ndarray | None = None

    def solve(self, x0: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        N, NX, NU = self.config.N, self.nx, self.nu
        x0 = np.asarray(x0, dtype=float).reshape(NX)
        x_ref = np.asarray(x_ref, dtype=float)
        u_prev = np.asarray(u_prev, dtype=float).reshape(NU)
        if x_ref.shape != (N + 1, self.nr):
            raise ValueError(f"x_ref must have shape {(N + 1, self.nr)}, got {x_ref.shape}")
        lbw, ubw = self._lbw.copy(), self._ubw.copy()
        lbw[:NX] = ubw[:NX] = x0
        if self.config.reference == "path":  # the speed cap by position, per node
            for k in range(N):
                s = k * self.stage + NX
                lo, hi = self._u_bounds(x_ref[k])
                lbw[s : s + NU], ubw[s : s + NU] = lo.full().ravel(), hi.full().ravel()
        guess = self._initial_guess(x0, x_ref, u_prev)
        start = time.perf_counter()
        sol = self._solver(
            x0=guess,
            p=np.concatenate([x_ref.ravel(), u_prev]),
            lbx=lbw,
            ubx=ubw,
            lbg=self._lbg,
            ubg=self._ubg,
        )
        solve_ms = (time.perf_counter() - start) * 1e3
        stats = self._solver.stats()
        w = np.asarray(sol["x"]).ravel()
        ok = bool(stats["success"]) and bool(np.all(np.isfinite(w)))
        x_plan, u_plan = self._split(w)
        if ok:
            self._w_guess = w
        return SolveResult(
            ok=ok,
            u=u_plan[0].copy(),
            x_plan=x_plan,
            u_plan=u_plan,
            status=str(stats["return_status"]),
            solve_ms=solve_ms,
            iterations=int(stats.get("iter_count", -1)),
        )

    def _initial_guess(self, x0: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        N, NX, STAGE = self.config.N, self.nx, self.stage
        if self._w_guess is None:
            return self._cold_guess(x0, x_ref)
        old = self._w_guess
        stages = old[: N * STAGE].reshape(N, STAGE)
        shifted = np.concatenate([stages[1:], stages[-1:]], axis=0)
        shifted[-1, :NX] = old[N * STAGE :]
        guess = np.concatenate([shifted.ravel(), old[N * STAGE :]])
        guess[:NX] = x0
        return guess

    def _cold_guess(self, x0: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
        """States on the reference and the reference speed: a cold start from rest at x0 with
        zero speed makes the KKT matrix nearly singular and costs IPOPT seconds of regularisation.
        """
        N, a, NX, NU, STAGE = self.config.N, self._arrays, self.nx, self.nu, self.stage
        nodes = np.zeros((N + 1, NX))
        if self.config.reference == "path":  # x, y, yaw and s_bar of the path window
            nodes[:, :3], nodes[:, PROGRESS] = x_ref[:, :3], x_ref[:, 4]
        else:  # the vehicle states (a speed feedforward's v_ref column is no state)
            nodes[:, :NX_VEHICLE] = x_ref[:, :NX_VEHICLE]
        if self.config.lagged:  # the servos at rest on the reference angles
            lag = lag_index(self.config)
            nodes[:, lag], nodes[:, lag + 1] = nodes[:, GAMMA], nodes[:, PHI]
        nodes[0] = x0
        speed = np.linalg.norm(np.diff(x_ref[:, :2], axis=0), axis=1) / self.config.Ts
        speed = np.clip(speed, a.u_lb[0], a.u_ub[0])
        stages = np.zeros((N, STAGE))
        stages[:, :NX] = nodes[:-1]
        stages[:, NX] = speed
        if self.config.reference == "path":
            stages[:, NX + self.nu - 1] = np.clip(speed, 0.0, x_ref[:-1, 5])
        stages[:, NX + NU :] = np.tile(0.5 * (nodes[:-1] + nodes[1:]), DEGREE)
        return np.concatenate([stages.ravel(), nodes[-1]])

    def _split(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        N, NX, NU, STAGE = self.config.N, self.nx, self.nu, self.stage
        stages = w[: N * STAGE].reshape(N, STAGE)
        x_plan = np.vstack([stages[:, :NX], w[N * STAGE :][None, :]])
        return x_plan, stages[:, NX : NX + NU].copy()
