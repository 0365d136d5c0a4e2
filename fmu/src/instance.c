/* Generic glue shared by the FMI 2 and FMI 3 front ends. */
#include "instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

void instance_init(Instance *inst, const char *name, int is_model_exchange) {
    memset(inst, 0, sizeof(*inst));
    snprintf(inst->name, sizeof(inst->name), "%s", name ? name : "");
    inst->is_model_exchange = is_model_exchange;
    instance_reset(inst);
}

void instance_reset(Instance *inst) {
    model_reset(&inst->model);
    model_update(&inst->model);
    inst->mode = MODE_INSTANTIATED;
    inst->time = 0.0;
}

/* Importers treat the message as a printf format: never pass a '%' through. */
static void sanitize(char *text) {
    for (char *c = text; *c; c++) {
        if (*c == '%') *c = '#';
    }
}

Status instance_error(Instance *inst, const char *format, ...) {
    char msg[512];
    va_list args;
    va_start(args, format);
    vsnprintf(msg, sizeof(msg), format, args);
    va_end(args);
    sanitize(msg);
    if (inst->log) inst->log(inst, STATUS_ERROR, "logStatusError", msg);
    return STATUS_ERROR;
}

void instance_trace(Instance *inst, const char *function) {
    if (inst->logging_on && inst->log) inst->log(inst, STATUS_OK, "logCalls", function);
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
    if (!isfinite(value))
        return instance_error(inst, "%s: %s must be finite (got %g), value rejected", function,
                              var->name, value);
    if (var->max_abs > 0 && fabs(value) > var->max_abs)
        return instance_error(inst, "%s: %s = %g is out of range [-%g, %g], value rejected",
                              function, var->name, value, var->max_abs, var->max_abs);
    return STATUS_OK;
}

Status instance_set_reals(Instance *inst, const char *function, const unsigned int *vr,
                          size_t n, const double *values) {
    if (!instance_allowed(inst, function, MODES_ANY & ~MODE_TERMINATED)) return STATUS_ERROR;
    if (n > 0 && (!vr || !values)) return instance_error(inst, "%s: null array", function);
    /* all or nothing: a rejected value leaves every variable as it was */
    for (size_t i = 0; i < n; i++) {
        if (check_settable(inst, function, vr[i], values[i]) != STATUS_OK) return STATUS_ERROR;
    }
    for (size_t i = 0; i < n; i++) inst->model.r[vr[i]] = values[i];
    if (inst->mode & (MODE_INSTANTIATED | MODE_INITIALIZATION)) model_initialize(&inst->model);
    else model_update(&inst->model);
    return STATUS_OK;
}

Status instance_enter_initialization(Instance *inst, double start_time) {
    if (!isfinite(start_time))
        return instance_error(inst, "start time must be finite (got %g)", start_time);
    inst->time = start_time;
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

Status instance_do_step(Instance *inst, double current_time, double h) {
    if (!isfinite(current_time) || !isfinite(h) || h <= 0)
        return instance_error(inst, "doStep: communication step must be finite and > 0 "
                                    "(t = %g, h = %g)", current_time, h);
    /* a bound on the work of one call: a huge step must not hang the importer */
    const double substep = model_substep(&inst->model);
    if (h / substep > 1e7)
        return instance_error(inst, "doStep: communication step %g s needs more than 1e7 "
                                    "RK4 sub-steps of %g s; use shorter steps", h, substep);
    if (fabs(current_time - inst->time) > 1e-9 * (1.0 + fabs(inst->time)))
        return instance_error(inst, "doStep: current communication point %.17g does not match "
                                    "the FMU time %.17g", current_time, inst->time);
    if (!model_do_step(&inst->model, h))
        return instance_error(inst, "doStep: state would become non-finite over [%g, %g]; "
                                    "step rejected, state kept", current_time, current_time + h);
    inst->time = current_time + h;
    return STATUS_OK;
}
