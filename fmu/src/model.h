/* The articulated tractor-trailer kinematics, independent of any FMI version. */
#ifndef MODEL_H
#define MODEL_H

#include <stddef.h>

#include "config.h"

typedef struct {
    double r[N_REALS]; /* every real variable, indexed by value reference */
} ModelData;

/* Model Exchange event indicators: limit - |angle| for gamma, phi, gamma_cmd, phi_cmd (joint
 * saturation) and beta_max - |beta| (jackknife). */
#define N_EVENT_INDICATORS 5

/* The geometry must keep L_r + L_f cos(gamma) >= SINGULAR_MARGIN * (L_r + L_f) for every
 * reachable gamma: theta_r' = .../(L_r + L_f cos gamma) is then at most 1/SINGULAR_MARGIN times
 * its straight-ahead value. */
#define SINGULAR_MARGIN 0.1

typedef enum { STEP_DONE, STEP_NOT_FINITE, STEP_JACKKNIFE } StepResult;

/* Sets every variable to its start value. */
void model_reset(ModelData *m);

/* Writes a message to msg and returns 0 when the parameters are unusable, else returns 1. */
int model_check_parameters(const ModelData *m, char *msg, size_t size);

/* Copies the initial pose parameters into the states and updates the calculated variables. */
void model_initialize(ModelData *m);

/* Recomputes derivatives and derived outputs from states and inputs. */
void model_update(ModelData *m);

/* Without a speed lag v_act takes the value of v_f (Co-Simulation: when v_f is set; Model
 * Exchange: at events). Returns 1 if v_act changed. */
int model_follow_inputs(ModelData *m);

/* The RK4 sub-step used: h_max, or less when a lag time constant or the speed needs it. */
double model_substep(const ModelData *m);

/* Integrates the states over h seconds with RK4 sub-steps of at most model_substep(m), each
 * split at the instant a joint reaches its limit. On STEP_NOT_FINITE or STEP_JACKKNIFE (|beta|
 * would pass beta_max) the state is unchanged and *t_stop says after how many seconds. */
StepResult model_do_step(ModelData *m, double h, double *t_stop);

/* |beta| has reached beta_max. */
int model_jackknifed(const ModelData *m);

/* Model Exchange: the continuous state vector lives at r[FIRST_STATE..FIRST_STATE+N_STATES). */
void model_get_states(const ModelData *m, double x[N_STATES]);
void model_set_states(ModelData *m, const double x[N_STATES]);
void model_get_derivatives(ModelData *m, double dx[N_STATES]);
void model_get_event_indicators(const ModelData *m, double z[N_EVENT_INDICATORS]);

/* Model Exchange event: puts a joint that reached (or, by the integrator's tolerance, passed)
 * its limit exactly on it, and lets v_act follow v_f. Returns 1 if a state changed. */
int model_event_update(ModelData *m);

#endif
