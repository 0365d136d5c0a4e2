/* Kinematic model of the articulated tractor-trailer (Murillo et al. 2022), state order
 * [x_t, y_t, theta_r, gamma, beta, phi], beta = theta_r - theta_t, inputs v_f, omega1, omega2,
 * plus three actuator states (commanded joint angles and actual speed) for the optional lags. */
#include "model.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "real_text.h"

enum { S_X_T, S_Y_T, S_THETA_R, S_GAMMA, S_BETA, S_PHI, S_GAMMA_CMD, S_PHI_CMD, S_V_ACT };

#define P(vr) (m->r[vr])

void model_reset(ModelData *m) {
    for (int vr = 0; vr < N_REALS; vr++) {
        m->r[vr] = VARIABLES[vr].start;
    }
}

static int fail(char *msg, size_t size, const char *format, ...) {
    va_list args;
    va_start(args, format);
    vsnprintf(msg, size, format, args);
    va_end(args);
    return 0;
}

/* Every parameter finite and inside the min/max its model description declares. */
static int parameters_in_range(const ModelData *m, char *msg, size_t size) {
    char v[REAL_TEXT_SIZE], lo[REAL_TEXT_SIZE], hi[REAL_TEXT_SIZE];
    for (int vr = 0; vr < N_REALS; vr++) {
        const VariableInfo *var = &VARIABLES[vr];
        if (var->kind != KIND_PARAMETER) continue;
        if (!isfinite(m->r[vr])) return fail(msg, size, "parameter %s is not finite", var->name);
        if (m->r[vr] < var->min || m->r[vr] > var->max)
            return fail(msg, size, "%s = %s is outside its range [%s, %s]", var->name,
                        real_text(m->r[vr], v), real_text(var->min, lo), real_text(var->max, hi));
    }
    return 1;
}

static int within(const ModelData *m, int vr, int limit_vr, char *msg, size_t size) {
    char v[REAL_TEXT_SIZE];
    if (fabs(P(vr)) <= P(limit_vr)) return 1;
    return fail(msg, size, "|%s| must be <= %s (got %s)", VARIABLES[vr].name,
                VARIABLES[limit_vr].name, real_text(P(vr), v));
}

int model_check_parameters(const ModelData *m, char *msg, size_t size) {
    char v[REAL_TEXT_SIZE];
    if (!parameters_in_range(m, msg, size)) return 0;
    const double wheelbase = P(VR_L_R) + P(VR_L_F);
    if (!(wheelbase > 0)) return fail(msg, size, "L_r + L_f must be > 0 (got 0)");
    /* theta_r' divides by L_r + L_f cos(gamma); gamma is confined to [-gamma_max, gamma_max] */
    const double denominator = P(VR_L_R) + P(VR_L_F) * cos(P(VR_GAMMA_MAX));
    if (denominator < SINGULAR_MARGIN * wheelbase)
        return fail(msg, size,
                    "L_r + L_f*cos(gamma_max) must be >= 0.1*(L_r + L_f) (got %s): gamma_max "
                    "is too close to the singular articulation angle",
                    real_text(denominator, v));
    if (!within(m, VR_GAMMA0, VR_GAMMA_MAX, msg, size)) return 0;
    if (!within(m, VR_PHI0, VR_PHI_MAX, msg, size)) return 0;
    if (!within(m, VR_BETA0, VR_BETA_MAX, msg, size)) return 0;
    return 1;
}

void model_initialize(ModelData *m) {
    const double v0 = P(VR_TAU_V) > 0 ? P(VR_V_F0) : P(VR_V_F);
    const double x0[N_STATES] = {P(VR_X_T0),   P(VR_Y_T0),  P(VR_THETA_R0),
                                 P(VR_GAMMA0), P(VR_BETA0), P(VR_PHI0),
                                 P(VR_GAMMA0), P(VR_PHI0),  v0};
    model_set_states(m, x0);
}

int model_follow_inputs(ModelData *m) {
    if (P(VR_TAU_V) > 0 || P(VR_V_ACT) == P(VR_V_F)) return 0;
    P(VR_V_ACT) = P(VR_V_F);
    model_update(m);
    return 1;
}

/* Which angles are held at their limit: a rate that would drive them further out is zero. */
typedef struct {
    int gamma, phi, gamma_cmd, phi_cmd;
} Stops;

static int stopped(double angle, double rate, double limit) {
    return (angle >= limit && rate > 0) || (angle <= -limit && rate < 0);
}

/* Joint rate: the commanded rate, or with a lag tau the servo form
 * angle' = (angle_cmd - angle)/tau (the paper's -k1*angle + k2*u with k1 = k2 = 1/tau). */
static double free_rate(double angle, double cmd, double rate_cmd, double tau) {
    return tau > 0 ? (cmd - angle) / tau : rate_cmd;
}

static Stops stops_at(const ModelData *m, const double *x) {
    const double gmax = P(VR_GAMMA_MAX), pmax = P(VR_PHI_MAX);
    Stops s;
    s.gamma_cmd = stopped(x[S_GAMMA_CMD], P(VR_OMEGA1), gmax);
    s.phi_cmd = stopped(x[S_PHI_CMD], P(VR_OMEGA2), pmax);
    s.gamma = stopped(x[S_GAMMA],
                      free_rate(x[S_GAMMA], x[S_GAMMA_CMD], P(VR_OMEGA1), P(VR_TAU_GAMMA)), gmax);
    s.phi = stopped(x[S_PHI], free_rate(x[S_PHI], x[S_PHI_CMD], P(VR_OMEGA2), P(VR_TAU_PHI)),
                    pmax);
    return s;
}

static void rhs(const ModelData *m, const double *x, const Stops *stops, double *dx) {
    const double L_f = P(VR_L_F), L_r = P(VR_L_R), d1 = P(VR_D1), d2 = P(VR_D2);
    const double tau_v = P(VR_TAU_V);
    const double theta_r = x[S_THETA_R], gamma = x[S_GAMMA], beta = x[S_BETA], phi = x[S_PHI];

    dx[S_GAMMA_CMD] = stops->gamma_cmd ? 0.0 : P(VR_OMEGA1);
    dx[S_PHI_CMD] = stops->phi_cmd ? 0.0 : P(VR_OMEGA2);
    dx[S_V_ACT] = tau_v > 0 ? (P(VR_V_F) - x[S_V_ACT]) / tau_v : 0.0;
    const double v_f = tau_v > 0 ? x[S_V_ACT] : P(VR_V_F);
    const double gamma_dot =
        stops->gamma ? 0.0 : free_rate(gamma, x[S_GAMMA_CMD], P(VR_OMEGA1), P(VR_TAU_GAMMA));
    const double phi_dot =
        stops->phi ? 0.0 : free_rate(phi, x[S_PHI_CMD], P(VR_OMEGA2), P(VR_TAU_PHI));

    const double theta_t = theta_r - beta;
    const double theta_r_dot =
        (v_f * sin(gamma + phi) - L_f * cos(gamma) * gamma_dot) / (L_r + L_f * cos(gamma));
    const double v_r = v_f * cos(gamma + phi) + L_f * sin(gamma) * (theta_r_dot + gamma_dot);
    const double theta_t_dot = (v_r * sin(beta) - d1 * theta_r_dot * cos(beta)) / d2;

    dx[S_X_T] = v_r * cos(theta_r) + d1 * theta_r_dot * sin(theta_r) +
                d2 * theta_t_dot * sin(theta_t);
    dx[S_Y_T] = v_r * sin(theta_r) - d1 * theta_r_dot * cos(theta_r) -
                d2 * theta_t_dot * cos(theta_t);
    /* A side slope: the whole vehicle slides at a constant world-frame velocity while it moves
     * (full from 0.1 m/s; a parked vehicle does not slide). */
    const double moving = fmin(1.0, fabs(v_f) / 0.1);
    dx[S_X_T] += moving * P(VR_DRIFT_X);
    dx[S_Y_T] += moving * P(VR_DRIFT_Y);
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
    const double *x = &m->r[FIRST_STATE];
    const Stops stops = stops_at(m, x);
    rhs(m, x, &stops, &m->r[FIRST_DERIVATIVE]);
    update_geometry(m);
}

static double clamp(double value, double limit) {
    return value > limit ? limit : (value < -limit ? -limit : value);
}

/* One RK4 step with the joint stops fixed at their state at the start of the step. */
static void rk4(const ModelData *m, double *x, double h) {
    double k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], tmp[N_STATES];
    const Stops stops = stops_at(m, x);
    rhs(m, x, &stops, k1);
    for (int i = 0; i < N_STATES; i++) tmp[i] = x[i] + 0.5 * h * k1[i];
    rhs(m, tmp, &stops, k2);
    for (int i = 0; i < N_STATES; i++) tmp[i] = x[i] + 0.5 * h * k2[i];
    rhs(m, tmp, &stops, k3);
    for (int i = 0; i < N_STATES; i++) tmp[i] = x[i] + h * k3[i];
    rhs(m, tmp, &stops, k4);
    for (int i = 0; i < N_STATES; i++) x[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    /* defensive: a lagged joint approaches its command from inside and never needs this */
    x[S_GAMMA] = clamp(x[S_GAMMA], P(VR_GAMMA_MAX));
    x[S_GAMMA_CMD] = clamp(x[S_GAMMA_CMD], P(VR_GAMMA_MAX));
    x[S_PHI] = clamp(x[S_PHI], P(VR_PHI_MAX));
    x[S_PHI_CMD] = clamp(x[S_PHI_CMD], P(VR_PHI_MAX));
}

/* An angle moving at a constant commanded rate until it reaches its limit. */
typedef struct {
    int state;
    double rate, limit;
} Saturable;

/* The servo commands always move at the commanded rate; a joint without lag does too. */
static int saturables(const ModelData *m, Saturable s[4]) {
    int n = 0;
    s[n++] = (Saturable){S_GAMMA_CMD, P(VR_OMEGA1), P(VR_GAMMA_MAX)};
    s[n++] = (Saturable){S_PHI_CMD, P(VR_OMEGA2), P(VR_PHI_MAX)};
    if (!(P(VR_TAU_GAMMA) > 0)) s[n++] = (Saturable){S_GAMMA, P(VR_OMEGA1), P(VR_GAMMA_MAX)};
    if (!(P(VR_TAU_PHI) > 0)) s[n++] = (Saturable){S_PHI, P(VR_OMEGA2), P(VR_PHI_MAX)};
    return n;
}

static double time_to_limit(double angle, double rate, double limit) {
    if (rate > 0 && angle < limit) return (limit - angle) / rate;
    if (rate < 0 && angle > -limit) return (-limit - angle) / rate;
    return INFINITY;
}

/* Integrates dt seconds, split at each instant an angle reaches its limit: every RK4 piece sees
 * a smooth right-hand side (4th order kept) and the angle lands exactly on the limit. */
static void advance(const ModelData *m, double *x, double dt) {
    Saturable s[4];
    const int n = saturables(m, s);
    while (dt > 0) {
        double t[4], piece = dt;
        for (int i = 0; i < n; i++) {
            t[i] = time_to_limit(x[s[i].state], s[i].rate, s[i].limit);
            if (t[i] < piece) piece = t[i];
        }
        rk4(m, x, piece);
        for (int i = 0; i < n; i++) {
            if (t[i] <= piece + 1e-12 * dt) x[s[i].state] = s[i].rate > 0 ? s[i].limit : -s[i].limit;
        }
        dt = piece == dt ? 0.0 : dt - piece;
    }
}

/* The sub-step: h_max, but at most half of the shortest lag time constant and the time the
 * vehicle needs for half its shortest characteristic length (d2, L_r + L_f cos(gamma_max)), far
 * inside RK4's stability limit (h*rate < 2.78): fast actuators, short trailers or high speeds
 * cannot make the integration diverge. The paper's vehicle below 30 m/s keeps h_max. */
double model_substep(const ModelData *m) {
    double h = P(VR_H_MAX);
    const double taus[3] = {P(VR_TAU_GAMMA), P(VR_TAU_PHI), P(VR_TAU_V)};
    for (int i = 0; i < 3; i++) {
        if (taus[i] > 0 && 0.5 * taus[i] < h) h = 0.5 * taus[i];
    }
    const double speed = fmax(fabs(P(VR_V_F)), fabs(P(VR_V_ACT)));
    const double length =
        fmin(P(VR_D2), P(VR_L_R) + P(VR_L_F) * cos(P(VR_GAMMA_MAX)));
    if (speed > 0 && length > 0 && 0.5 * length / speed < h) h = 0.5 * length / speed;
    return h;
}

int model_jackknifed(const ModelData *m) { return fabs(P(VR_BETA)) >= P(VR_BETA_MAX); }

StepResult model_do_step(ModelData *m, double h, double *t_stop) {
    const double h_max = model_substep(m);
    double x[N_STATES];
    model_get_states(m, x);
    double remaining = h;
    while (remaining > 0) {
        /* full sub-steps, then one shortened sub-step that lands exactly on the end */
        const double dt = remaining > h_max * (1 + 1e-9) ? h_max : remaining;
        advance(m, x, dt);
        remaining = dt == remaining ? 0.0 : remaining - dt;
        if (t_stop) *t_stop = h - remaining;
        for (int i = 0; i < N_STATES; i++) {
            if (!isfinite(x[i])) return STEP_NOT_FINITE;
        }
        if (fabs(x[S_BETA]) > P(VR_BETA_MAX)) return STEP_JACKKNIFE;
    }
    model_set_states(m, x);
    return STEP_DONE;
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

void model_get_event_indicators(const ModelData *m, double z[N_EVENT_INDICATORS]) {
    z[0] = P(VR_GAMMA_MAX) - fabs(P(VR_GAMMA));
    z[1] = P(VR_PHI_MAX) - fabs(P(VR_PHI));
    z[2] = P(VR_GAMMA_MAX) - fabs(P(VR_GAMMA_CMD));
    z[3] = P(VR_PHI_MAX) - fabs(P(VR_PHI_CMD));
    z[4] = P(VR_BETA_MAX) - fabs(P(VR_BETA));
}

/* Puts the angle on its limit if it is there within the integrator's event location. */
static int snap(double *angle, double limit) {
    if (fabs(*angle) < limit * (1 - 1e-9) || fabs(*angle) == limit) return 0;
    *angle = *angle > 0 ? limit : -limit;
    return 1;
}

int model_event_update(ModelData *m) {
    int changed = snap(&P(VR_GAMMA), P(VR_GAMMA_MAX));
    changed |= snap(&P(VR_PHI), P(VR_PHI_MAX));
    changed |= snap(&P(VR_GAMMA_CMD), P(VR_GAMMA_MAX));
    changed |= snap(&P(VR_PHI_CMD), P(VR_PHI_MAX));
    changed |= model_follow_inputs(m);
    model_update(m);
    return changed;
}
