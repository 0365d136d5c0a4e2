"""The structured QP of one SQP step: assembled by one CasADi function, solved by HPIPM.

Variables in HPIPM's stage order: z_k = (dx_k, dp_k), du_k for k < N, then z_N. p_k is the input
applied before stage k (p_0 = last applied command, p_{k+1} = u_k), carried as a state so the
rate limits |u_k - p_k| <= du are stage-wise. Rows per stage: the linearised gaps
(A_k dx_k + B_k du_k - dx_{k+1} = -gap_k; du_k - dp_{k+1} = 0), then the rate rows, then the
obstacle rows of node k (k >= 1). Node 0 is fixed in the feedback (measured state, last command).

The casadi HPIPM plugin returns no multipliers for the gap rows, so they are recovered from the
QP's stationarity (backward recursion over the state rows) - the exact Hessian needs them.
"""

from __future__ import annotations

import functools
import os
import tempfile
from dataclasses import dataclass

import casadi as ca
import numpy as np

from controller.config import NmpcConfig
from controller.fast_stage import obstacle_count, stage_function, terminal_function
from controller.ocp import dims, input_bounds, ocp_arrays

BIG_STEP = 1e4  # HPIPM boxes every variable; finite stand-in for "unbounded" (see _hpipm_options)


@dataclass
class QpSolution:
    dx: np.ndarray  # (N+1, NX)
    du: np.ndarray  # (N, NU)
    pi: np.ndarray  # (N, NX) gap multipliers
    mu: np.ndarray  # (N+1, NH) obstacle multipliers (row 0 unused)
    iterations: int


class StructuredQp:
    def __init__(
        self,
        config: NmpcConfig,
        rk4_steps: int,
        mode: str,
        iter_max: int,
        jit: bool,
        eig_floor: float,
    ) -> None:
        self.N = config.N
        self.nh = obstacle_count(config)
        # QP stage state z = (x, previous input); stage block (z, du); curvature only in (x, u)
        self.nx, self.nu, self.nr = dims(config)
        self.nz = self.nx + self.nu
        self.ns = self.nz + self.nu
        self.nv = self.N * self.ns + self.nz
        self._arrays = ocp_arrays(config)
        self._build_assembly(config, rk4_steps, jit, eig_floor)
        self._build_duals()
        self._solver = ca.conic(
            "rti_qp", "hpipm", {"h": self.h_sp, "a": self.a_sp}, self._hpipm_options(mode, iter_max)
        )
        self.status = ""
        self._unused_inputs = [ca.DM()] * (self._solver.n_in() - 7)  # x0, lam_x0, lam_a0, q, p
        assert self._solver.name_in()[:7] == ["h", "g", "a", "lba", "uba", "lbx", "ubx"]

    def _hpipm_options(self, mode: str, iter_max: int) -> dict:
        N, nh, NU = self.N, self.nh, self.nu
        return {
            "N": N,
            "nx": [self.nz] * (N + 1),
            "nu": [NU] * N + [0],
            "ng": [NU] + [NU + nh] * (N - 1) + [nh],
            # with the default 1e8 the duals of the fake boxes spoil HPIPM's termination test
            # (correct step, but iteration cap hit every time)
            "inf": BIG_STEP,
            "hpipm": {"mode": mode, "iter_max": iter_max},
            "error_on_fail": False,
        }

    # -- symbolic assembly ------------------------------------------------------------------

    def _build_assembly(
        self, config: NmpcConfig, rk4_steps: int, jit: bool, eig_floor: float
    ) -> None:
        """One call per sample: the (compiled) stage map, then pure data movement into the QP."""
        N, nh, a = self.N, self.nh, self._arrays
        NX, NU, NZ, NS = self.nx, self.nu, self.nz, self.ns
        NW = NX + NU
        stage = _compiled_stage(config, rk4_steps, eig_floor, jit).map(N, "serial")
        terminal = terminal_function(config, eig_floor)
        bounds = input_bounds(config)
        X, U = ca.SX.sym("X", NX, N + 1), ca.SX.sym("U", NU, N)
        REF, p0 = ca.SX.sym("REF", self.nr, N + 1), ca.SX.sym("p0", NU)
        MU = ca.SX.sym("MU", nh, N + 1)
        # stage outputs as placeholders: the SX part below only moves data
        Ak, Bk, Fk, Hk = (
            ca.SX.sym(n, *stage.sparsity_out(i).shape)
            for i, n in enumerate(("Ak", "Bk", "Fk", "Hk"))
        )
        gx, gu, hk, Jk = (
            ca.SX.sym(n, *stage.sparsity_out(i + 4).shape)
            for i, n in enumerate(("gx", "gu", "hk", "Jk"))
        )
        HN, gN, hN, JN = terminal(X[:, N], MU[:, N], REF[:, N])
        P = ca.horzcat(p0, U)  # p_k guess = u_{k-1}
        h_blocks, a_rows, g, lba, uba, lbx, ubx = [], [], [], [], [], [], []
        for k in range(N):
            A_k, B_k = Ak[:, k * NX : (k + 1) * NX], Bk[:, k * NU : (k + 1) * NU]
            h_blocks.append(_stage_hessian(Hk[:, k * NW : (k + 1) * NW], NX, NU))
            row = ca.SX(NZ + NU + (nh if k else 0), self.nv)
            c = k * NS
            row[:NX, c : c + NX] = A_k
            row[:NX, c + NZ : c + NS] = B_k
            row[NX:NZ, c + NZ : c + NS] = ca.DM.eye(NU)
            row[:NZ, c + NS : c + NS + NZ] = -ca.DM.eye(NZ)
            row[NZ : NZ + NU, c + NZ : c + NS] = ca.DM.eye(NU)
            row[NZ : NZ + NU, c + NX : c + NZ] = -ca.DM.eye(NU)
            slack = U[:, k] - P[:, k]
            lo_k = [-(Fk[:, k] - X[:, k + 1]), ca.DM.zeros(NU), -a.du_max - slack]
            hi_k = [-(Fk[:, k] - X[:, k + 1]), ca.DM.zeros(NU), a.du_max - slack]
            if k:
                row[NZ + NU :, c : c + NX] = Jk[:, k * NX : (k + 1) * NX]
                lo_k.append(-hk[:, k])
                hi_k.append(ca.DM.inf(nh))
            a_rows.append(row)
            lba += lo_k
            uba += hi_k
            g += [gx[:, k], ca.DM.zeros(NU), gu[:, k]]
            if k:
                lbx += [a.x_lb - X[:, k], -ca.DM.inf(NU)]
                ubx += [a.x_ub - X[:, k], ca.DM.inf(NU)]
            else:  # node 0 is fixed: the state in the feedback, p_0 = u_prev exactly
                lbx += [ca.DM.zeros(NZ)]
                ubx += [ca.DM.zeros(NZ)]
            u_lb, u_ub = bounds(REF[:, k])
            lbx.append(u_lb - U[:, k])
            ubx.append(u_ub - U[:, k])
        h_blocks.append(ca.diagcat(HN, ca.SX(NU, NU)))
        last = ca.SX(nh, self.nv)
        last[:, N * NS : N * NS + NX] = JN
        a_rows.append(last)
        lba.append(-hN)
        uba.append(ca.DM.inf(nh))
        g += [gN, ca.DM.zeros(NU)]
        lbx += [a.x_lb - X[:, N], -ca.DM.inf(NU)]
        ubx += [a.x_ub - X[:, N], ca.DM.inf(NU)]
        H = ca.diagcat(*[ca.densify(b) for b in h_blocks])
        A = ca.vertcat(*a_rows)
        self.h_sp, self.a_sp = H.sparsity(), A.sparsity()
        self.na = A.size1()
        movers = ca.Function(
            "rti_move",
            [X, U, MU, REF, p0, Ak, Bk, Fk, Hk, gx, gu, hk, Jk],
            [H, A, ca.vcat(g), ca.vcat(lba), ca.vcat(uba), ca.vcat(lbx), ca.vcat(ubx), JN],
        )
        mx = [
            ca.MX.sym(n, *e.shape)
            for n, e in (("X", X), ("U", U), ("MU", MU), ("REF", REF), ("p0", p0))
        ]
        mX, mU, mMU, mREF, mp0 = mx
        mPI = ca.MX.sym("PI", NX, N)
        st = stage(mX[:, :N], mU, mPI, mMU[:, :N], mREF[:, :N])
        moved = movers(mX, mU, mMU, mREF, mp0, *st)
        self._assemble = ca.Function(
            "rti_assemble",
            [mX, mU, mPI, mMU, mREF, mp0],
            [*moved[:7], st[3], st[0], st[7], moved[7]],
            ["X", "U", "PI", "MU", "REF", "p0"],
            ["h", "a", "g", "lba", "uba", "lbx", "ubx", "hess", "Ak", "Jk", "JN"],
        )

    def _build_duals(self) -> None:
        """Step and multipliers from the QP solution, in one call.

        Gap multipliers from the stationarity of the state rows, backwards:
        pi_{k-1} = (Hw + g + lam_x)_{x_k} + A_k' pi_k + J_k' mu_k, k = N .. 1.
        """
        N, nh, NX, NS, NZ = self.N, self.nh, self.nx, self.ns, self.nz
        H = ca.MX.sym("h", self.h_sp)
        g, w, lam_x = (ca.MX.sym(n, self.nv) for n in ("g", "w", "lam_x"))
        lam_a = ca.MX.sym("lam_a", self.na)
        Ak, Jk, JN = ca.MX.sym("A", NX, NX * N), ca.MX.sym("J", nh, NX * N), ca.MX.sym("JN", nh, NX)
        grad = ca.mtimes(H, w) + g + lam_x

        def x_of(v: ca.MX) -> ca.MX:  # (NX, N+1) view of the x rows
            return ca.horzcat(ca.reshape(v[: N * NS], NS, N)[:NX, :], v[N * NS : N * NS + NX])

        r = x_of(grad)
        mu = ca.MX(nh, N + 1)
        if nh:
            mu = ca.horzcat(ca.MX(nh, 1), ca.reshape(lam_a[self._obstacle_rows()], nh, N))
        pis = [None] * N
        pis[N - 1] = r[:, N] + ca.mtimes(JN.T, mu[:, N])
        for k in range(N - 1, 0, -1):
            A_k, J_k = Ak[:, k * NX : (k + 1) * NX], Jk[:, k * NX : (k + 1) * NX]
            pis[k - 1] = r[:, k] + ca.mtimes(A_k.T, pis[k]) + ca.mtimes(J_k.T, mu[:, k])
        du = ca.reshape(w[: N * NS], NS, N)[NZ:, :]
        self._post = ca.Function(
            "rti_post",
            [H, g, w, lam_x, lam_a, Ak, Jk, JN],
            [x_of(w), du, ca.hcat(pis), mu],
        )
        self._post = self._post.expand()

    # -- numeric, per sample ------------------------------------------------------------------

    def prepare(
        self,
        X: np.ndarray,
        U: np.ndarray,
        pi: np.ndarray,
        mu: np.ndarray,
        ref: np.ndarray,
        p0: np.ndarray,
    ) -> None:
        out = self._assemble(X=X.T, U=U.T, PI=pi.T, MU=mu.T, REF=ref.T, p0=p0)
        self._args = {k: out[k] for k in ("h", "a", "g", "lba", "uba")}
        self._lbx = np.asarray(out["lbx"]).reshape(-1)
        self._ubx = np.asarray(out["ubx"]).reshape(-1)
        self._jacobians = (out["Ak"], out["Jk"], out["JN"])

    def solve(self, dx0: np.ndarray) -> QpSolution | None:
        """Feedback: fix node 0 (state step dx0, previous input unchanged) and solve."""
        lbx, ubx = self._lbx.copy(), self._ubx.copy()
        lbx[: self.nx] = ubx[: self.nx] = dx0
        args = self._args
        # positional call: the keyword path costs ~0.2 ms of Python per solve
        sol = dict(
            zip(
                self._solver.name_out(),
                self._solver.call(
                    [
                        args["h"],
                        args["g"],
                        args["a"],
                        args["lba"],
                        args["uba"],
                        lbx,
                        ubx,
                        *self._unused_inputs,
                    ]
                ),
                strict=True,
            )
        )
        stats = self._solver.stats()
        self.status = f"hpipm:{stats.get('return_status', '?')}"
        iterations = int(stats.get("iter_count", -1))
        if not stats.get("success", False):
            return None
        dx, du, pi, mu = self._post(
            self._args["h"], self._args["g"], sol["x"], sol["lam_x"], sol["lam_a"], *self._jacobians
        )
        out = [np.asarray(v) for v in (dx, du, pi, mu)]
        if not all(np.all(np.isfinite(v)) for v in out):
            self.status = "non-finite QP solution"
            return None
        return QpSolution(out[0].T, out[1].T, out[2].T, out[3].T, iterations)

    def _obstacle_rows(self) -> np.ndarray:
        N, nh, NZ, NU = self.N, self.nh, self.nz, self.nu
        rows = []
        offset = NZ + NU  # stage 0: gaps + rate rows
        for _k in range(1, N):
            rows.append(offset + NZ + NU + np.arange(nh))
            offset += NZ + NU + nh
        rows.append(offset + np.arange(nh))
        return np.concatenate(rows)


@functools.lru_cache(maxsize=8)
def _compiled_stage(config: NmpcConfig, rk4_steps: int, eig_floor: float, jit: bool) -> ca.Function:
    """The stage map of one problem, compiled once per process: the C compiler takes seconds,
    and a new solver for the same problem (a restart, the next run, a test) needs the same code.
    """
    return _compiled(stage_function(config, rk4_steps, eig_floor), jit)


def _compiled(f: ca.Function, jit: bool) -> ca.Function:
    """f compiled to C by the system compiler (7x faster here), or f itself if jit is off."""
    if not jit:
        return f
    # The compiler's .c/.o/.so go to a temp dir, not the working directory (a controller killed
    # during start-up would leave them behind there).
    jit_options = {"flags": ["-O2"], "directory": _jit_directory()}
    opts = {"jit": True, "compiler": "shell", "jit_options": jit_options}
    return ca.Function(
        f.name() + "_c", f.sx_in(), f.call(f.sx_in()), f.name_in(), f.name_out(), opts
    )


@functools.cache
def _jit_directory() -> str:
    return tempfile.mkdtemp(prefix="tractor-sil-jit-") + os.sep


def _stage_hessian(h: ca.SX, nx: int, nu: int) -> ca.SX:
    """Place the (x, u) Lagrangian Hessian into the (x, p, u) stage block (p has no curvature)."""
    nz = nx + nu
    block = ca.SX(nz + nu, nz + nu)
    ix = list(range(nx)) + list(range(nz, nz + nu))
    for i, bi in enumerate(ix):
        for j, bj in enumerate(ix):
            block[bi, bj] = h[i, j]
    return block
