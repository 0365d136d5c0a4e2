/* FMI-version-neutral instance: life-cycle state machine, logging, real variable access. */
#ifndef INSTANCE_H
#define INSTANCE_H

#include "model.h"

typedef enum {
    MODE_INSTANTIATED = 1 << 0,
    MODE_INITIALIZATION = 1 << 1,
    MODE_STEP = 1 << 2, /* Co-Simulation: step complete / step mode */
    MODE_EVENT = 1 << 3,
    MODE_CONTINUOUS = 1 << 4,
    MODE_TERMINATED = 1 << 5
} Mode;

#define MODES_ANY 0x3F
#define MODES_RUNNING (MODE_STEP | MODE_EVENT | MODE_CONTINUOUS)

typedef enum { STATUS_OK = 0, STATUS_WARNING = 1, STATUS_ERROR = 3 } Status;

typedef struct Instance Instance;
typedef void (*LogFunction)(Instance *inst, Status status, const char *category, const char *msg);

struct Instance {
    ModelData model;
    Mode mode;
    int is_model_exchange;
    int logging_on;
    char name[128];
    LogFunction log;
    void *env;       /* the importer's environment pointer */
    void *callbacks; /* the importer's callback struct (FMI 2) or logger (FMI 3) */
    double time;
};

void instance_init(Instance *inst, const char *name, int is_model_exchange);

/* Logs an error (always) and returns STATUS_ERROR. */
Status instance_error(Instance *inst, const char *format, ...)
    __attribute__((format(printf, 2, 3)));

/* Logs a call when debug logging is on. */
void instance_trace(Instance *inst, const char *function);

/* Returns 1 if function may be called in the current mode, else logs why and returns 0. */
int instance_allowed(Instance *inst, const char *function, int modes);

Status instance_get_reals(Instance *inst, const char *function, const unsigned int *vr,
                          size_t n, double *values);
Status instance_set_reals(Instance *inst, const char *function, const unsigned int *vr,
                          size_t n, const double *values);

Status instance_enter_initialization(Instance *inst, double start_time);
Status instance_exit_initialization(Instance *inst, Mode next_mode);
Status instance_do_step(Instance *inst, double current_time, double h);
void instance_reset(Instance *inst);

const char *mode_name(Mode mode);

#endif
