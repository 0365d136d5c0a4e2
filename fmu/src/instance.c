/* Generic glue shared by the FMI 2 and FMI 3 front ends. */
#include "instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "real_text.h"

static const struct {
    const char *name;
    LogCategory bit;
} CATEGORIES[] = {
    {"logCalls", LOG_CALLS},
    {"logStatusError", LOG_ERROR},
    {"logStatusDiscard", LOG_DISCARD},
};
#define N_CATEGORIES (sizeof(CATEGORIES) / sizeof(CATEGORIES[0]))

void instance_init(Instance *inst, const char *name, int is_model_exchange, int logging_on) {
    memset(inst, 0, sizeof(*inst));
    snprintf(inst->name, sizeof(inst->name), "%s", name ? name : "");
    inst->is_model_exchange = is_model_exchange;
    inst->log_categories = LOG_ERROR | LOG_DISCARD | (logging_on ? LOG_CALLS : 0u);
    instance_reset(inst);
}

void instance_reset(Instance *inst) {
    model_reset(&inst->model);
    model_update(&inst->model);
    inst->mode = MODE_INSTANTIATED;
    inst->time = 0.0;
    inst->stop_time_defined = 0;
    inst->stop_time = 0.0;
}

static void emit(Instance *inst, Status status, LogCategory category, const char *format,
                 va_list args) {
    if (!inst->log || !(inst->log_categories & category)) return;
    char msg[512];
    vsnprintf(msg, sizeof(msg), format, args);
    for (size_t i = 0; i < N_CATEGORIES; i++) {
        if (CATEGORIES[i].bit == category) inst->log(inst, status, CATEGORIES[i].name, msg);
    }
}

Status instance_error(Instance *inst, const char *format, ...) {
    va_list args;
    va_start(args, format);
    emit(inst, STATUS_ERROR, LOG_ERROR, format, args);
    va_end(args);
    /* FMI 3 (state machine): a function returning fmi3Error puts the instance in Terminated */
    if (inst->is_fmi3) inst->mode = MODE_TERMINATED;
    return STATUS_ERROR;
}

Status instance_discard(Instance *inst, const char *format, ...) {
    va_list args;
    va_start(args, format);
    emit(inst, STATUS_DISCARD, LOG_DISCARD, format, args);
    va_end(args);
    return STATUS_DISCARD;
}

static int category_bit(const char *name) {
    for (size_t i = 0; name && i < N_CATEGORIES; i++) {
        if (strcmp(name, CATEGORIES[i].name) == 0) return (int)CATEGORIES[i].bit;
    }
    return 0;
}

Status instance_set_debug_logging(Instance *inst, const char *function, int logging_on,
                                  size_t n, const char *const categories[]) {
    if (n == 0) {
        inst->log_categories = logging_on ? LOG_ALL : 0u;
        return STATUS_OK;
    }
    if (!categories) return instance_error(inst, "%s: null category array", function);
    unsigned listed = 0;
    for (size_t i = 0; i < n; i++) {
        const int bit = category_bit(categories[i]);
        if (!bit)
            return instance_error(inst, "%s: unknown log category '%s' (known: logCalls, "
                                        "logStatusError, logStatusDiscard); nothing changed",
                                  function, categories[i] ? categories[i] : "(null)");
        listed |= (unsigned)bit;
    }
    inst->log_categories = logging_on ? listed : inst->log_categories & ~listed;
    return STATUS_OK;
}

void instance_trace(Instance *inst, const char *function) {
    if (inst->log && (inst->log_categories & LOG_CALLS))
        inst->log(inst, STATUS_OK, "logCalls", function);
}

const char *mode_name(Mode mode) {
    switch (mode) {
        case MODE_INSTANTIATED: return "instantiated";
        case MODE_INITIALIZATION: return "initialization mode";
        case MODE_STEP: return "step mode";
        case MODE_EVENT: return "event mode";
        case MODE_CONTINUOUS: return "continuous-time mode";
        case MODE_TERMINATED: return "terminated";
    }
    return "unknown";
}

int instance_allowed(Instance *inst, const char *function, int modes) {
    instance_trace(inst, function);
    if (inst->mode & modes) return 1;
    instance_error(inst, "%s must not be called in %s", function, mode_name(inst->mode));
    return 0;
}

Status instance_get_reals(Instance *inst, const char *function, const unsigned int *vr,
                          size_t n, double *values) {
    if (!instance_allowed(inst, function, MODES_ANY)) return STATUS_ERROR;
    if (n > 0 && (!vr || !values)) return instance_error(inst, "%s: null array", function);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REALS)
            return instance_error(inst, "%s: unknown value reference %u", function, vr[i]);
    }
    inst->model.r[VR_TIME] = inst->time;
    for (size_t i = 0; i < n; i++) values[i] = inst->model.r[vr[i]];
    return STATUS_OK;
}

/* A value outside its declared min/max (or not finite): FMI 3 names fmi3Discard for it. */
static Status out_of_range(Instance *inst, const char *function, const VariableInfo *var,
                           double value) {
    char v[REAL_TEXT_SIZE], lo[REAL_TEXT_SIZE], hi[REAL_TEXT_SIZE], why[160];
    real_text(value, v);
    if (isfinite(value))
        snprintf(why, sizeof(why), "%s = %s is out of range [%s, %s]", var->name, v,
                 real_text(var->min, lo), real_text(var->max, hi));
    else
        snprintf(why, sizeof(why), "%s must be finite (got %s)", var->name, v);
    if (inst->is_fmi3) return instance_discard(inst, "%s: %s, value rejected", function, why);
    return instance_error(inst, "%s: %s, value rejected", function, why);
}

static Status check_settable(Instance *inst, const char *function, unsigned int vr,
                             double value) {
    if (vr >= N_REALS)
        return instance_error(inst, "%s: unknown value reference %u", function, vr);
    const VariableInfo *var = &VARIABLES[vr];
    const int before_init = inst->mode & (MODE_INSTANTIATED | MODE_INITIALIZATION);
    if (var->kind == KIND_PARAMETER && !before_init)
        return instance_error(inst, "%s: parameter %s can only be set before initialization ends",
                              function, var->name);
    if (var->kind != KIND_PARAMETER && var->kind != KIND_INPUT)
        return instance_error(inst, "%s: %s is not settable", function, var->name);
    if (!isfinite(value) || value < var->min || value > var->max)
        return out_of_range(inst, function, var, value);
    return STATUS_OK;
}

Status instance_set_reals(Instance *inst, const char *function, const unsigned int *vr,
                          size_t n, const double *values) {
    if (!instance_allowed(inst, function, MODES_ANY & ~MODE_TERMINATED)) return STATUS_ERROR;
    if (n > 0 && (!vr || !values)) return instance_error(inst, "%s: null array", function);
    /* all or nothing: a rejected value leaves every variable as it was */
    for (size_t i = 0; i < n; i++) {
        const Status status = check_settable(inst, function, vr[i], values[i]);
        if (status != STATUS_OK) return status;
    }
    for (size_t i = 0; i < n; i++) inst->model.r[vr[i]] = values[i];
    if (inst->mode & (MODE_INSTANTIATED | MODE_INITIALIZATION)) model_initialize(&inst->model);
    else if (inst->mode == MODE_STEP) model_follow_inputs(&inst->model);
    /* Model Exchange: v_act is a state; it follows v_f at the next event, not here */
    model_update(&inst->model);
    return STATUS_OK;
}

Status instance_setup_experiment(Instance *inst, double start_time, int stop_time_defined,
                                 double stop_time) {
    char a[REAL_TEXT_SIZE], b[REAL_TEXT_SIZE];
    if (!isfinite(start_time))
        return instance_error(inst, "start time must be finite (got %s)", real_text(start_time, a));
    if (stop_time_defined && !(isfinite(stop_time) && stop_time >= start_time))
        return instance_error(inst, "stop time %s must be finite and >= the start time %s",
                              real_text(stop_time, a), real_text(start_time, b));
    inst->time = start_time;
    inst->stop_time_defined = stop_time_defined != 0;
    inst->stop_time = stop_time;
    return STATUS_OK;
}

Status instance_check_stop_time(Instance *inst, const char *function, double time) {
    char a[REAL_TEXT_SIZE], b[REAL_TEXT_SIZE];
    /* a relative slack of 1e-9 absorbs the rounding of communication points summed by steps */
    if (!inst->stop_time_defined ||
        time <= inst->stop_time + 1e-9 * fmax(1.0, fabs(inst->stop_time)))
        return STATUS_OK;
    return instance_error(inst, "%s: time %s is beyond the stop time %s of the experiment",
                          function, real_text(time, a), real_text(inst->stop_time, b));
}

Status instance_enter_initialization(Instance *inst) {
    inst->mode = MODE_INITIALIZATION;
    model_initialize(&inst->model);
    return STATUS_OK;
}

Status instance_exit_initialization(Instance *inst, Mode next_mode) {
    char msg[256];
    if (!model_check_parameters(&inst->model, msg, sizeof(msg)))
        return instance_error(inst, "invalid parameters: %s", msg);
    model_initialize(&inst->model);
    inst->mode = next_mode;
    return STATUS_OK;
}

static Status step_refused(Instance *inst, StepResult result, double t0, double h, double t) {
    char a[REAL_TEXT_SIZE], b[REAL_TEXT_SIZE], c[REAL_TEXT_SIZE];
    if (result == STEP_JACKKNIFE)
        return instance_error(inst, "doStep: jackknife: |beta| would pass beta_max = %s rad "
                                    "(%.1f deg) before t = %s; step rejected, state kept at t = %s",
                              real_text(inst->model.r[VR_BETA_MAX], a),
                              inst->model.r[VR_BETA_MAX] / DEG, real_text(t0 + t, b),
                              real_text(t0, c));
    return instance_error(inst, "doStep: state would become non-finite over [%s, %s]; "
                                "step rejected, state kept", real_text(t0, a),
                          real_text(t0 + h, b));
}

Status instance_do_step(Instance *inst, double current_time, double h) {
    char a[REAL_TEXT_SIZE], b[REAL_TEXT_SIZE];
    if (!isfinite(current_time) || !isfinite(h) || h <= 0)
        return instance_error(inst, "doStep: communication step must be finite and > 0 "
                                    "(t = %s, h = %s)", real_text(current_time, a),
                              real_text(h, b));
    /* a bound on the work of one call: a huge step must not hang the importer */
    const double substep = model_substep(&inst->model);
    if (h / substep > 1e7)
        return instance_error(inst, "doStep: communication step %s s needs more than 1e7 "
                                    "RK4 sub-steps of %s s; use shorter steps", real_text(h, a),
                              real_text(substep, b));
    if (fabs(current_time - inst->time) > 1e-9 * (1.0 + fabs(inst->time)))
        return instance_error(inst, "doStep: current communication point %.17g does not match "
                                    "the FMU time %.17g", current_time, inst->time);
    if (instance_check_stop_time(inst, "doStep", current_time + h) != STATUS_OK)
        return STATUS_ERROR;
    double t_stop = 0.0;
    const StepResult result = model_do_step(&inst->model, h, &t_stop);
    if (result != STEP_DONE) return step_refused(inst, result, current_time, h, t_stop);
    inst->time = current_time + h;
    return STATUS_OK;
}
