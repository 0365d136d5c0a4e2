"""The EKF's measurement update and gate as CasADi Functions, one per set of reading rows.

numpy's small linear algebra costs 20-50 µs per np.linalg.solve on this machine (its wrapper, not
the arithmetic); the update of 6 rows took ~120 µs in numpy calls. As one Function per row set
(built once per process and cached: the rows are a GNSS fix [x, y, heading] whose Jacobian is an
input, and unit rows of directly measured states), an update is one buffered call."""

from __future__ import annotations

import functools

import casadi as ca

from controller.buffered import Buffered
from controller.delay import NXA

GNSS_ROWS = 3


@functools.cache
def update(gnss: bool, states: tuple[int, ...]) -> Buffered:
    """(x, P, H_gnss, nu, var) -> (x+, P+): the Kalman update by the stacked innovations nu of
    a GNSS fix (if gnss, first; H_gnss its 3 x NXA Jacobian, ignored otherwise) and readings of
    the states `states` (unit rows), each with its variance var; P+ symmetrised."""
    x, P = ca.SX.sym("x", NXA), ca.SX.sym("P", NXA, NXA)
    H_gnss = ca.SX.sym("H_gnss", GNSS_ROWS, NXA)
    m = (GNSS_ROWS if gnss else 0) + len(states)
    nu, var = ca.SX.sym("nu", m), ca.SX.sym("var", m)
    unit = ca.DM.eye(NXA)
    rows = ([H_gnss] if gnss else []) + [unit[i, :] for i in states]
    H = ca.vertcat(*rows)
    PHt = ca.mtimes(P, H.T)
    S = ca.mtimes(H, PHt) + ca.diag(var)
    K = ca.solve(S, PHt.T).T
    P_next = P - ca.mtimes(K, PHt.T)
    outputs = [x + ca.mtimes(K, nu), 0.5 * (P_next + P_next.T)]
    return Buffered(ca.Function("kalman_update", [x, P, H_gnss, nu, var], outputs))


@functools.cache
def gnss_gate() -> Buffered:
    """(P, H_gnss, nu, var) -> the squared Mahalanobis distance of a fix's innovation."""
    P, H = ca.SX.sym("P", NXA, NXA), ca.SX.sym("H_gnss", GNSS_ROWS, NXA)
    nu, var = ca.SX.sym("nu", GNSS_ROWS), ca.SX.sym("var", GNSS_ROWS)
    S = ca.mtimes(ca.mtimes(H, P), H.T) + ca.diag(var)
    return Buffered(ca.Function("gnss_gate", [P, H, nu, var], [ca.dot(nu, ca.solve(S, nu))]))
