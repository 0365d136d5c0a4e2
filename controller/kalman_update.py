"""The EKF's measurement update and its gate statistics as one CasADi Function per row set.

numpy's small linear algebra costs 20-50 µs per np.linalg.solve on this (loaded) machine, its
wrapper rather than the arithmetic: the update of a fix and three angles took ~120 µs in numpy
calls. As one Function per row set (built once per process and cached; the rows are a GNSS fix
[x, y, heading] whose Jacobian is an input, and unit rows of directly measured states), the gate
distances and the update are one buffered call."""

from __future__ import annotations

import functools

import casadi as ca

from controller.buffered import Buffered
from controller.delay import NXA

GNSS_ROWS = 3


@functools.cache
def update(gnss: bool, states: tuple[int, ...]) -> Buffered:
    """(x, P, H_gnss, nu, var) -> (x+, P+, distance2): the Kalman update by the stacked
    innovations nu of a GNSS fix (if gnss, first; H_gnss its 3 x NXA Jacobian, ignored
    otherwise) and readings of the states `states` (unit rows), each with its variance var; P+
    symmetrised; distance2 the squared Mahalanobis distance of each reading's innovation alone
    (the fix's 3 rows as one, then one per state), for the gate."""
    x, P = ca.SX.sym("x", NXA), ca.SX.sym("P", NXA, NXA)
    H_gnss = ca.SX.sym("H_gnss", GNSS_ROWS, NXA)
    g = GNSS_ROWS if gnss else 0
    nu, var = ca.SX.sym("nu", g + len(states)), ca.SX.sym("var", g + len(states))
    unit = ca.DM.eye(NXA)
    H = ca.vertcat(*([H_gnss] if gnss else []), *(unit[i, :] for i in states))
    PHt = ca.mtimes(P, H.T)
    S = ca.mtimes(H, PHt) + ca.diag(var)
    K = ca.solve(S, PHt.T).T
    P_next = P - ca.mtimes(K, PHt.T)
    fix = [ca.dot(nu[:g], ca.solve(S[:g, :g], nu[:g]))] if gnss else []
    distance2 = ca.vertcat(*fix, *(nu[j] ** 2 / S[j, j] for j in range(g, g + len(states))))
    outputs = [x + ca.mtimes(K, nu), 0.5 * (P_next + P_next.T), distance2]
    return Buffered(ca.Function("kalman_update", [x, P, H_gnss, nu, var], outputs))
