"""The EKF's and the delay prediction's Functions, compiled to C as one library.

- step(x, u, h, p) -> x after one RK4 piece of length h (the delay prediction);
- piece(x, P, u, h, q, dt, p) -> (x', J P J' + diag(q dt)): one RK4 piece and the covariance
  carried by its Jacobian J, plus the process noise of dt (the segment's duration after its last
  piece, 0 after the others);
- fuse(x, P, q, p, [u, h, dt, z, var, mask]) -> (x+, P+, distance2): piece, then the Kalman
  update by the readings mask selects and their gate distances (controller.kalman_update), in
  one call.

p is extended_model.parameters(...): one library serves every configuration. fuse calls piece's
and the update's code (an MX composition), it does not repeat it: the C library stays small
enough to stay in the caches between two steps of the NMPC. Built once per process; the C
library once per source (controller.codegen; `make setup` builds it: `python -m
controller.ekf_library`)."""

from __future__ import annotations

import functools
import inspect
import sys
from pathlib import Path
from typing import NamedTuple

import casadi as ca

from controller import codegen, extended_model, kalman_update, model
from controller.extended_model import NP, NXA, RK4_SUBSTEPS, rk4_substep
from controller.model import NU

NAME = "tractor_sil_ekf"


class Library(NamedTuple):
    step: ca.Function
    piece: ca.Function
    fuse: ca.Function
    compiled: bool  # False: CasADi's virtual machine (no C compiler here)


NAMES = ("ekf_step", "ekf_piece", "ekf_fuse")
_ROWS, _READINGS = kalman_update.ROWS, len(kalman_update.READINGS)
# fuse's last input w: (name, start, end) of each part
FUSE_INPUTS = (
    ("u", 0, NU),
    ("h", NU, NU + 1),
    ("dt", NU + 1, NU + 2),
    ("z", NU + 2, NU + 2 + _ROWS),
    ("var", NU + 2 + _ROWS, NU + 2 + 2 * _ROWS),
    ("mask", NU + 2 + 2 * _ROWS, NU + 2 + 2 * _ROWS + _READINGS),
)
# The modules whose code shapes the generated source: their text keys the cached library (a
# test checks the cached library against the source generated now).
DEFINING_MODULES = (codegen, extended_model, kalman_update, model, sys.modules[__name__])


@functools.cache
def library() -> Library:
    (step, piece, fuse), compiled = codegen.compiled(NAME, symbolic, NAMES, key())
    return Library(step, piece, fuse, compiled)


def key() -> str:
    return "\n".join(Path(inspect.getfile(m)).read_text() for m in DEFINING_MODULES)


def symbolic() -> list[ca.Function]:
    """step, piece and fuse as CasADi Functions: MX compositions calling small SX Functions (one
    RK4 substep, with or without its Jacobian; the innovations), the products and the update as
    sparse or dense loops, so the code of each is there once."""
    x = ca.SX.sym("x", NXA)
    u, s, p = ca.SX.sym("u", NU), ca.SX.sym("s"), ca.SX.sym("p", NP)
    z, var, mask = ca.SX.sym("z", _ROWS), ca.SX.sym("var", _ROWS), ca.SX.sym("mask", _READINGS)
    xs = rk4_substep(x, u, s, p)
    substep = _function("ekf_substep", [x, u, s, p], [xs])
    innovation = _function(
        "ekf_innovation",
        [x, z, var, mask, p],
        list(kalman_update.innovation(x, z, var, mask, p)),
        dense=(True, False, True),  # H keeps its zeros: the update's products skip them
    )
    step, piece = _step(substep), _piece(_substep_chain(x, u, s, p, xs))
    return [step, piece, _fuse(piece, innovation)]


def _substep_chain(x: ca.SX, u: ca.SX, s: ca.SX, p: ca.SX, xs: ca.SX) -> ca.Function:
    """(x, u, s, p, M) -> (x after one substep, Phi M), Phi the substep's Jacobian. M and Phi M
    have the Jacobian's sparsity: a substep already couples every state a whole piece couples
    (checked), so the chained product stays in it and costs its nonzeros only."""
    Phi = _jacobian(xs, x)
    M = ca.SX.sym("M", Phi.sparsity())
    chained = Phi @ M
    assert chained.sparsity().is_subset(Phi.sparsity()), "a substep's coupling is not closed"
    return _function(
        "ekf_substep_chain",
        [x, u, s, p, M],
        [xs, ca.project(chained, Phi.sparsity())],
        dense=(True, False),
    )


def _step(substep: ca.Function) -> ca.Function:
    x, u, h, p = _mx_inputs(substep)
    xk = x
    for _ in range(RK4_SUBSTEPS):
        xk = substep(xk, u, h / RK4_SUBSTEPS, p)
    return ca.Function(NAMES[0], [x, u, h, p], [xk])


def _piece(chain: ca.Function) -> ca.Function:
    """One RK4 piece (RK4_SUBSTEPS substeps over h) and the covariance its chained Jacobian J
    carries, plus the process noise of dt (J sparse: the products cost its nonzeros)."""
    x, u, h, p, _ = _mx_inputs(chain)
    P, q, dt = ca.MX.sym("P", NXA, NXA), ca.MX.sym("q", NXA), ca.MX.sym("dt")
    sparsity = chain.sparsity_in(4)
    identity = ca.DM(sparsity, 0.0)
    for i in range(NXA):
        identity[i, i] = 1.0
    xk, J = x, ca.MX(identity)
    for _ in range(RK4_SUBSTEPS):
        xk, J = chain(xk, u, h / RK4_SUBSTEPS, p, J)
    Pn = J @ P @ J.T + ca.diag(q * dt)
    return ca.Function(NAMES[1], [x, P, u, h, q, dt, p], [xk, ca.densify(Pn)])


def _mx_inputs(f: ca.Function) -> list[ca.MX]:
    return [ca.MX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]


def _fuse(piece: ca.Function, innovation: ca.Function) -> ca.Function:
    """piece, then the update by innovation's rows, as an MX Function calling both. The inputs
    that change with every call but x and P come as one vector (FUSE_INPUTS: one copy in)."""
    x, P, _, _, q, _, p = _mx_inputs(piece)
    w = ca.MX.sym("w", FUSE_INPUTS[-1][2])
    u, h, dt, z, var, mask = (w[a:b] for _, a, b in FUSE_INPUTS)
    xn, Pn = piece(x, P, u, h, q, dt, p)
    nu, H, r = innovation(xn, z, var, mask, p)
    updated = kalman_update.update(xn, Pn, nu, H, r)
    return ca.Function(NAMES[2], [x, P, q, p, w], list(updated))


def _jacobian(xn: ca.SX, x: ca.SX) -> ca.SX:
    """d xn / d x by reverse sweeps, rows of disjoint columns sharing one (a quarter fewer
    instructions than ca.jacobian's choice here); the same sparsity as ca.jacobian."""
    sparsity = ca.jacobian(xn, x).sparsity()
    columns = [
        set(sparsity.get_col()[k] for k in _row_nonzeros(sparsity, r)) for r in range(xn.numel())
    ]
    sweeps: list[tuple[list[int], set[int]]] = []  # rows, their columns
    for r, cols in enumerate(columns):
        free = next((s for s in sweeps if not s[1] & cols), None)
        if free is None:
            sweeps.append(([r], set(cols)))
        else:
            free[0].append(r)
            free[1].update(cols)
    seeds = ca.DM.zeros(xn.numel(), len(sweeps))
    for j, (rows, _) in enumerate(sweeps):
        for r in rows:
            seeds[r, j] = 1.0
    swept = ca.jtimes(xn, x, seeds, True)  # column j: J' seeds[:, j]
    J = ca.SX(sparsity)
    for j, (rows, _) in enumerate(sweeps):
        for r in rows:
            for c in columns[r]:
                J[r, c] = swept[c, j]
    return J


def _row_nonzeros(sparsity: ca.Sparsity, row: int) -> list[int]:
    return [k for k, r in enumerate(sparsity.row()) if r == row]


def _function(
    name: str, inputs: list[ca.SX], outputs: list[ca.SX], dense: tuple[bool, ...] | None = None
) -> ca.Function:
    """An SX Function, its outputs densified where `dense` says (all by default: the buffers of
    controller.buffered are plain arrays); cse: shared subexpressions evaluated once."""
    dense = dense or (True,) * len(outputs)
    outputs = [ca.densify(o) if d else o for o, d in zip(outputs, dense, strict=True)]
    return ca.Function(name, inputs, outputs, {"cse": True})


if __name__ == "__main__":
    import logging

    logging.basicConfig(level=logging.INFO, format="%(message)s")
    built = library()
    where = codegen.library_path(NAME, symbolic, key()) if built.compiled else "not compiled"
    print(f"EKF library: {where}")
