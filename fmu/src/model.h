/* The articulated tractor-trailer kinematics, independent of any FMI version. */
#ifndef MODEL_H
#define MODEL_H

#include <stddef.h>

#include "config.h"

typedef struct {
    double r[N_REALS]; /* every real variable, indexed by value reference */
} ModelData;

/* Sets every variable to its start value. */
void model_reset(ModelData *m);

/* Writes a message to msg and returns 0 when the parameters are unusable, else returns 1. */
int model_check_parameters(const ModelData *m, char *msg, size_t size);

/* Copies the initial pose parameters into the states and updates the calculated variables. */
void model_initialize(ModelData *m);

/* Recomputes derivatives and derived outputs from states and inputs. */
void model_update(ModelData *m);

/* The RK4 sub-step used: h_max, or less when a lag time constant needs it. */
double model_substep(const ModelData *m);

/* Integrates the states over h seconds with RK4 sub-steps of at most h_max.
 * Returns 0 (state unchanged) if the result would not be finite, else 1. */
int model_do_step(ModelData *m, double h);

/* Model Exchange: the continuous state vector lives at r[FIRST_STATE..FIRST_STATE+N_STATES). */
void model_get_states(const ModelData *m, double x[N_STATES]);
void model_set_states(ModelData *m, const double x[N_STATES]);
void model_get_derivatives(ModelData *m, double dx[N_STATES]);

#endif
