"""The EKF's measurement model and update, symbolic: the GNSS antenna map and the Kalman update
by any subset of one time stamp's readings, with each reading's gate statistic.

The readings of one time stamp are at most a GNSS fix [x, y, heading] and the three joint
encoders; READINGS fixes their order and a mask says which are there, so one expression serves
every subset (controller.ekf_library compiles it to C once). A masked reading's rows are zero in
H and its innovation, and its block of S is the identity: it changes nothing, exactly."""

from __future__ import annotations

import math

import casadi as ca

from controller.extended_model import D2, NP, NXA

READINGS: tuple[str, ...] = ("gnss", "gamma", "phi", "beta")
ANGLE_STATES = {"gamma": 3, "phi": 5, "beta": 4}  # the state each encoder measures directly
GNSS_ROWS = 3  # x, y, heading
ROWS = GNSS_ROWS + len(ANGLE_STATES)  # z: [x, y, heading, gamma, phi, beta]


def antenna(x: ca.SX, p: ca.SX) -> ca.SX:
    """[x, y, heading] of the antenna (x a symbol or an expression): p[6] = 1 on the front body (heading theta_r + gamma,
    lever arm p[7] ahead of the joint), 0 on the rear (theta_r, p[7] behind the joint)."""
    theta_r, gamma, beta = x[2], x[3], x[4]
    L_r, d1, front, lever = p[1], p[2], p[6], p[7]

    def e(a: ca.SX) -> ca.SX:
        return ca.vertcat(ca.cos(a), ca.sin(a))

    joint = x[0:2] + x[D2] * e(theta_r - beta) + (d1 + L_r) * e(theta_r)
    heading = ca.if_else(front, theta_r + gamma, theta_r)
    return ca.vertcat(joint + ca.if_else(front, lever, -lever) * e(heading), heading)


def innovation(x: ca.SX, z: ca.SX, var: ca.SX, mask: ca.SX, p: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(nu, H, r) of the readings z (ROWS, variances var) that mask (one 0/1 per READINGS entry)
    says are there: innovation, measurement Jacobian and noise variances; a masked reading's
    rows are 0 in nu and H, and 1 in r."""
    h, H_gnss = _antenna_map()(x, p)
    states = list(ANGLE_STATES.values())
    heading = z[2] - h[2]
    nu = ca.vertcat(
        z[0:2] - h[0:2], _wrapped(heading), *(z[3 + j] - x[i] for j, i in enumerate(states))
    )
    unit = ca.DM.eye(NXA)
    H = ca.vertcat(H_gnss, *(unit[i, :] for i in states))
    m = ca.vertcat(mask[0], mask[0], mask[0], mask[1:])  # one per row
    return m * nu, ca.diag(m) @ H, m * var + (1 - m)


def update(x: ca.MX, P: ca.MX, nu: ca.MX, H: ca.MX, r: ca.MX) -> tuple[ca.MX, ca.MX, ca.MX]:
    """(x+, P+ symmetrised, distance2) of the Kalman update by (nu, H, r) (innovation's
    output); distance2 per READINGS entry: the squared Mahalanobis distance of that reading's
    innovation alone (the fix's 3 rows as one), for the gate; 0 for a masked one. Dense matrix
    algebra and an LDL' solve (S is symmetric positive definite): loops in the generated C."""
    PHt = P @ H.T
    S = H @ PHt + ca.diag(r)
    K = ca.solve(S, PHt.T, "ldl").T
    P_next = P - K @ PHt.T
    g = GNSS_ROWS
    fix = ca.dot(nu[:g], ca.solve(S[:g, :g], nu[:g], "ldl"))
    distance2 = ca.vertcat(fix, *(nu[j] ** 2 / S[j, j] for j in range(g, ROWS)))
    return x + K @ nu, 0.5 * (P_next + P_next.T), distance2


def _antenna_map() -> ca.Function:
    """(x, p) -> the antenna's [x, y, heading] and its Jacobian (x may then be an expression)."""
    x, p = ca.SX.sym("x", NXA), ca.SX.sym("p", NP)
    h = antenna(x, p)
    return ca.Function("antenna", [x, p], [h, ca.jacobian(h, x)])


def _wrapped(a: ca.SX) -> ca.SX:
    """a in [-pi, pi), as Python's (a + pi) % (2 pi) - pi (headings arrive wrapped)."""
    r = ca.fmod(a + math.pi, 2 * math.pi)
    return ca.if_else(r < 0, r + 2 * math.pi, r) - math.pi
