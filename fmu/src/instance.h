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

typedef enum { STATUS_OK = 0, STATUS_WARNING = 1, STATUS_DISCARD = 2, STATUS_ERROR = 3 } Status;

/* Log categories (LogCategories in the model descriptions), as bits of Instance.log_categories. */
typedef enum { LOG_CALLS = 1 << 0, LOG_ERROR = 1 << 1, LOG_DISCARD = 1 << 2 } LogCategory;
#define LOG_ALL (LOG_CALLS | LOG_ERROR | LOG_DISCARD)

#if defined(__GNUC__) || defined(__clang__)
#define PRINTF_FORMAT(fmt, args) __attribute__((format(printf, fmt, args)))
#else
#define PRINTF_FORMAT(fmt, args)
#endif

typedef struct Instance Instance;
typedef void (*LogFunction)(Instance *inst, Status status, const char *category, const char *msg);

struct Instance {
    ModelData model;
    Mode mode;
    int is_model_exchange;
    int is_fmi3; /* FMI 3: an error terminates the instance, a min/max violation is a discard */
    unsigned log_categories;
    char name[128];
    LogFunction log;
    void *env;       /* the importer's environment pointer */
    void *callbacks; /* the importer's callback struct (FMI 2) or logger (FMI 3) */
    double time;
    int stop_time_defined;
    double stop_time;
};

/* loggingOn of Instantiate switches the call log; errors and discards are logged by default. */
void instance_init(Instance *inst, const char *name, int is_model_exchange, int logging_on);

/* Logs an error (category logStatusError) and returns STATUS_ERROR; FMI 3: enters Terminated. */
Status instance_error(Instance *inst, const char *format, ...) PRINTF_FORMAT(2, 3);

/* Logs a discarded call (category logStatusDiscard) and returns STATUS_DISCARD. */
Status instance_discard(Instance *inst, const char *format, ...) PRINTF_FORMAT(2, 3);

/* SetDebugLogging: nCategories = 0 switches every category; otherwise loggingOn = true enables
 * exactly the listed ones and false disables them. Unknown names are refused, nothing changes. */
Status instance_set_debug_logging(Instance *inst, const char *function, int logging_on,
                                  size_t n, const char *const categories[]);

/* Logs a call when the category logCalls is on. */
void instance_trace(Instance *inst, const char *function);

/* Returns 1 if function may be called in the current mode, else logs why and returns 0. */
int instance_allowed(Instance *inst, const char *function, int modes);

Status instance_get_reals(Instance *inst, const char *function, const unsigned int *vr,
                          size_t n, double *values);
Status instance_set_reals(Instance *inst, const char *function, const unsigned int *vr,
                          size_t n, const double *values);

/* Start (and optional stop) time: SetupExperiment (FMI 2), EnterInitializationMode (FMI 3). */
Status instance_setup_experiment(Instance *inst, double start_time, int stop_time_defined,
                                 double stop_time);
/* Refuses a time beyond the stop time (the standard requires an error there). */
Status instance_check_stop_time(Instance *inst, const char *function, double time);
Status instance_enter_initialization(Instance *inst);
Status instance_exit_initialization(Instance *inst, Mode next_mode);
Status instance_do_step(Instance *inst, double current_time, double h);
void instance_reset(Instance *inst);

const char *mode_name(Mode mode);

#endif
