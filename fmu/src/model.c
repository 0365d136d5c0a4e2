/* Kinematic model of the articulated tractor-trailer (Murillo et al. 2022), state order
 * [x_t, y_t, theta_r, gamma, beta, phi], beta = theta_r - theta_t, inputs v_f, omega1, omega2,
 * plus three actuator states (commanded joint angles and actual speed) for the optional lags. */
#include "model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

enum { S_X_T, S_Y_T, S_THETA_R, S_GAMMA, S_BETA, S_PHI, S_GAMMA_CMD, S_PHI_CMD, S_V_ACT };

#define P(vr) (m->r[vr])

void model_reset(ModelData *m) {
    for (int vr = 0; vr < N_REALS; vr++) {
        m->r[vr] = VARIABLES[vr].start;
    }
}

static int all_parameters_finite(const ModelData *m, char *msg, size_t size) {
    for (int vr = 0; vr < N_REALS; vr++) {
        if (VARIABLES[vr].kind == KIND_PARAMETER && !isfinite(m->r[vr])) {
            snprintf(msg, size, "parameter %s is not finite", VARIABLES[vr].name);
            return 0;
        }
    }
    return 1;
}

static int fail(char *msg, size_t size, const char *text, double value) {
    snprintf(msg, size, "%s (got %g)", text, value);
    return 0;
}

int model_check_parameters(const ModelData *m, char *msg, size_t size) {
    const double pi = 3.14159265358979323846;
    if (!all_parameters_finite(m, msg, size)) return 0;
    if (P(VR_D2) <= 0) return fail(msg, size, "d2 must be > 0", P(VR_D2));
    if (P(VR_L_F) < 0) return fail(msg, size, "L_f must be >= 0", P(VR_L_F));
    if (P(VR_L_R) < 0) return fail(msg, size, "L_r must be >= 0", P(VR_L_R));
    if (P(VR_D1) < 0) return fail(msg, size, "d1 must be >= 0", P(VR_D1));
    if (P(VR_GAMMA_MAX) <= 0 || P(VR_GAMMA_MAX) >= pi)
        return fail(msg, size, "gamma_max must be in (0, pi)", P(VR_GAMMA_MAX));
    if (P(VR_PHI_MAX) <= 0 || P(VR_PHI_MAX) >= pi / 2)
        return fail(msg, size, "phi_max must be in (0, pi/2)", P(VR_PHI_MAX));
    /* theta_r' divides by L_r + L_f cos(gamma); gamma is confined to [-gamma_max, gamma_max] */
    if (P(VR_L_R) + P(VR_L_F) * cos(P(VR_GAMMA_MAX)) <= 0)
        return fail(msg, size, "L_r + L_f*cos(gamma_max) must be > 0 (singular joint reachable)",
                    P(VR_L_R) + P(VR_L_F) * cos(P(VR_GAMMA_MAX)));
    if (fabs(P(VR_GAMMA0)) > P(VR_GAMMA_MAX))
        return fail(msg, size, "|gamma0| must be <= gamma_max", P(VR_GAMMA0));
    if (fabs(P(VR_PHI0)) > P(VR_PHI_MAX))
        return fail(msg, size, "|phi0| must be <= phi_max", P(VR_PHI0));
    if (P(VR_TAU_GAMMA) < 0) return fail(msg, size, "tau_gamma must be >= 0", P(VR_TAU_GAMMA));
    if (P(VR_TAU_PHI) < 0) return fail(msg, size, "tau_phi must be >= 0", P(VR_TAU_PHI));
    if (P(VR_TAU_V) < 0) return fail(msg, size, "tau_v must be >= 0", P(VR_TAU_V));
    if (P(VR_H_MAX) <= 0) return fail(msg, size, "h_max must be > 0", P(VR_H_MAX));
    return 1;
}

void model_initialize(ModelData *m) {
    const double x0[N_STATES] = {P(VR_X_T0),   P(VR_Y_T0),  P(VR_THETA_R0),
                                 P(VR_GAMMA0), P(VR_BETA0), P(VR_PHI0),
                                 P(VR_GAMMA0), P(VR_PHI0),  P(VR_V_F0)};
    model_set_states(m, x0);
}

/* A joint at its limit stops: a rate that would drive it further out is zero. */
static double saturated_rate(double angle, double rate, double limit) {
    if ((angle >= limit && rate > 0) || (angle <= -limit && rate < 0)) return 0.0;
    return rate;
}

static double clamp(double value, double limit) {
    return value > limit ? limit : (value < -limit ? -limit : value);
}

/* Joint rate: the commanded rate, or with a lag tau the servo form
 * angle' = (angle_cmd - angle)/tau (the paper's -k1*angle + k2*u with k1 = k2 = 1/tau). */
static double joint_rate(double angle, double cmd, double rate_cmd, double tau, double limit) {
    const double rate = tau > 0 ? (cmd - angle) / tau : rate_cmd;
    return saturated_rate(angle, rate, limit);
}

static void rhs(const ModelData *m, const double *x, double *dx) {
    const double L_f = P(VR_L_F), L_r = P(VR_L_R), d1 = P(VR_D1), d2 = P(VR_D2);
    const double gmax = P(VR_GAMMA_MAX), pmax = P(VR_PHI_MAX), tau_v = P(VR_TAU_V);
    const double theta_r = x[S_THETA_R], gamma = x[S_GAMMA], beta = x[S_BETA], phi = x[S_PHI];

    dx[S_GAMMA_CMD] = saturated_rate(x[S_GAMMA_CMD], P(VR_OMEGA1), gmax);
    dx[S_PHI_CMD] = saturated_rate(x[S_PHI_CMD], P(VR_OMEGA2), pmax);
    dx[S_V_ACT] = tau_v > 0 ? (P(VR_V_F) - x[S_V_ACT]) / tau_v : 0.0;
    const double v_f = tau_v > 0 ? x[S_V_ACT] : P(VR_V_F);
    const double gamma_dot =
        joint_rate(gamma, x[S_GAMMA_CMD], P(VR_OMEGA1), P(VR_TAU_GAMMA), gmax);
    const double phi_dot = joint_rate(phi, x[S_PHI_CMD], P(VR_OMEGA2), P(VR_TAU_PHI), pmax);

    const double theta_t = theta_r - beta;
    const double theta_r_dot =
        (v_f * sin(gamma + phi) - L_f * cos(gamma) * gamma_dot) / (L_r + L_f * cos(gamma));
    const double v_r = v_f * cos(gamma + phi) + L_f * sin(gamma) * (theta_r_dot + gamma_dot);
    const double theta_t_dot = (v_r * sin(beta) - d1 * theta_r_dot * cos(beta)) / d2;

    dx[S_X_T] = v_r * cos(theta_r) + d1 * theta_r_dot * sin(theta_r) +
                d2 * theta_t_dot * sin(theta_t);
    dx[S_Y_T] = v_r * sin(theta_r) - d1 * theta_r_dot * cos(theta_r) -
                d2 * theta_t_dot * cos(theta_t);
    dx[S_THETA_R] = theta_r_dot;
    dx[S_GAMMA] = gamma_dot;
    dx[S_BETA] = theta_r_dot - theta_t_dot;
    dx[S_PHI] = phi_dot;
}

static void update_geometry(ModelData *m) {
    const double *x = &m->r[FIRST_STATE];
    const double theta_r = x[S_THETA_R], theta_t = theta_r - x[S_BETA];
    const double theta_f = theta_r + x[S_GAMMA];
    const double x_h = x[S_X_T] + P(VR_D2) * cos(theta_t);
    const double y_h = x[S_Y_T] + P(VR_D2) * sin(theta_t);
    const double x_r = x_h + P(VR_D1) * cos(theta_r), y_r = y_h + P(VR_D1) * sin(theta_r);
    const double x_j = x_r + P(VR_L_R) * cos(theta_r), y_j = y_r + P(VR_L_R) * sin(theta_r);
    m->r[VR_THETA_T] = theta_t;
    m->r[VR_THETA_F] = theta_f;
    m->r[VR_X_H] = x_h;
    m->r[VR_Y_H] = y_h;
    m->r[VR_X_R] = x_r;
    m->r[VR_Y_R] = y_r;
    m->r[VR_X_F] = x_j + P(VR_L_F) * cos(theta_f);
    m->r[VR_Y_F] = y_j + P(VR_L_F) * sin(theta_f);
}

void model_update(ModelData *m) {
    /* without a speed lag the actual speed is the commanded one (the state is then unused) */
    if (!(P(VR_TAU_V) > 0)) m->r[VR_V_ACT] = P(VR_V_F);
    rhs(m, &m->r[FIRST_STATE], &m->r[FIRST_DERIVATIVE]);
    update_geometry(m);
}

static void rk4(const ModelData *m, double *x, double h) {
    double k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], tmp[N_STATES];
    rhs(m, x, k1);
    for (int i = 0; i < N_STATES; i++) tmp[i] = x[i] + 0.5 * h * k1[i];
    rhs(m, tmp, k2);
    for (int i = 0; i < N_STATES; i++) tmp[i] = x[i] + 0.5 * h * k2[i];
    rhs(m, tmp, k3);
    for (int i = 0; i < N_STATES; i++) tmp[i] = x[i] + h * k3[i];
    rhs(m, tmp, k4);
    for (int i = 0; i < N_STATES; i++) x[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    /* RK4 can overshoot a joint limit within the sub-step that reaches it */
    x[S_GAMMA] = clamp(x[S_GAMMA], P(VR_GAMMA_MAX));
    x[S_GAMMA_CMD] = clamp(x[S_GAMMA_CMD], P(VR_GAMMA_MAX));
    x[S_PHI] = clamp(x[S_PHI], P(VR_PHI_MAX));
    x[S_PHI_CMD] = clamp(x[S_PHI_CMD], P(VR_PHI_MAX));
}

/* The sub-step: h_max, but at most half of the shortest lag time constant, far inside RK4's
 * stability limit (h/tau < 2.78) so a fast actuator cannot make the integration diverge. */
double model_substep(const ModelData *m) {
    double h = P(VR_H_MAX);
    const double taus[3] = {P(VR_TAU_GAMMA), P(VR_TAU_PHI), P(VR_TAU_V)};
    for (int i = 0; i < 3; i++) {
        if (taus[i] > 0 && 0.5 * taus[i] < h) h = 0.5 * taus[i];
    }
    return h;
}

int model_do_step(ModelData *m, double h) {
    const double h_max = model_substep(m);
    double x[N_STATES];
    model_get_states(m, x);
    double remaining = h;
    while (remaining > 0) {
        /* full sub-steps, then one shortened sub-step that lands exactly on the end */
        const double dt = remaining > h_max * (1 + 1e-9) ? h_max : remaining;
        rk4(m, x, dt);
        remaining = dt == remaining ? 0.0 : remaining - dt;
    }
    for (int i = 0; i < N_STATES; i++) {
        if (!isfinite(x[i])) return 0;
    }
    model_set_states(m, x);
    return 1;
}

void model_get_states(const ModelData *m, double x[N_STATES]) {
    memcpy(x, &m->r[FIRST_STATE], N_STATES * sizeof(double));
}

void model_set_states(ModelData *m, const double x[N_STATES]) {
    memcpy(&m->r[FIRST_STATE], x, N_STATES * sizeof(double));
    model_update(m);
}

void model_get_derivatives(ModelData *m, double dx[N_STATES]) {
    model_update(m);
    memcpy(dx, &m->r[FIRST_DERIVATIVE], N_STATES * sizeof(double));
}
