/* FMI 2.0 front end (Co-Simulation and Model Exchange) over the generic instance. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "instance.h"
#include "snapshot.h"

#define INST ((Instance *)c)

#define BEGIN(function, modes)                                               \
    if (!c) return fmi2Error;                                                \
    if (!instance_allowed(INST, function, modes)) return fmi2Error

/* FMI 2 loggers treat the message as a printf format in which #<type><vr># names a variable:
 * a literal '%' is written "%%" and a literal '#' "##" (FMI 2.0.4, section 2.1.5). */
static void escape_fmi2(const char *msg, char *out, size_t size) {
    size_t n = 0;
    for (const char *c = msg; *c && n + 2 < size; c++) {
        if (*c == '%' || *c == '#') out[n++] = *c;
        out[n++] = *c;
    }
    out[n] = '\0';
}

static void log_fmi2(Instance *inst, Status status, const char *category, const char *msg) {
    const fmi2CallbackFunctions *cb = (const fmi2CallbackFunctions *)inst->callbacks;
    char escaped[1024];
    escape_fmi2(msg, escaped, sizeof(escaped));
    if (cb && cb->logger)
        cb->logger(inst->env, inst->name, (fmi2Status)status, category, escaped);
}

static fmi2Status unsupported(fmi2Component c, const char *function) {
    if (!c) return fmi2Error;
    return (fmi2Status)instance_error(INST, "%s is not supported by this FMU", function);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    BEGIN("fmi2SetDebugLogging", MODES_ANY);
    return (fmi2Status)instance_set_debug_logging(INST, "fmi2SetDebugLogging", loggingOn,
                                                  nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    Instance tmp;
    instance_init(&tmp, instanceName, fmuType == fmi2ModelExchange, loggingOn);
    tmp.log = log_fmi2;
    tmp.callbacks = (void *)functions;
    tmp.env = functions ? functions->componentEnvironment : NULL;
    if (!functions || !functions->logger) return NULL;
    if (!fmuGUID || strcmp(fmuGUID, FMI2_GUID) != 0) {
        instance_error(&tmp, "fmi2Instantiate: GUID %s does not match %s",
                       fmuGUID ? fmuGUID : "(null)", FMI2_GUID);
        return NULL;
    }
    Instance *inst = calloc(1, sizeof(Instance));
    if (!inst) {
        instance_error(&tmp, "fmi2Instantiate: out of memory");
        return NULL;
    }
    *inst = tmp;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    BEGIN("fmi2SetupExperiment", MODE_INSTANTIATED);
    return (fmi2Status)instance_setup_experiment(INST, startTime, stopTimeDefined, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    BEGIN("fmi2EnterInitializationMode", MODE_INSTANTIATED);
    return (fmi2Status)instance_enter_initialization(INST);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    BEGIN("fmi2ExitInitializationMode", MODE_INITIALIZATION);
    return (fmi2Status)instance_exit_initialization(
        INST, INST->is_model_exchange ? MODE_EVENT : MODE_STEP);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    BEGIN("fmi2Terminate", MODES_RUNNING);
    INST->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    BEGIN("fmi2Reset", MODES_ANY);
    instance_reset(INST);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    if (!c) return fmi2Error;
    return (fmi2Status)instance_get_reals(INST, "fmi2GetReal", vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    if (!c) return fmi2Error;
    return (fmi2Status)instance_set_reals(INST, "fmi2SetReal", vr, nvr, value);
}

/* There are no integer, boolean or string variables: any value reference is unknown. */
#define NO_VARIABLES(function, type, qualifier)                                              \
    fmi2Status function(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,          \
                        qualifier type value[]) {                                            \
        (void)vr;                                                                            \
        (void)value;                                                                         \
        BEGIN(#function, MODES_ANY);                                                         \
        if (nvr == 0) return fmi2OK;                                                         \
        return (fmi2Status)instance_error(INST, #function ": unknown value reference %u",    \
                                          vr ? vr[0] : 0u);                                  \
    }

NO_VARIABLES(fmi2GetInteger, fmi2Integer, )
NO_VARIABLES(fmi2GetBoolean, fmi2Boolean, )
NO_VARIABLES(fmi2GetString, fmi2String, )
NO_VARIABLES(fmi2SetInteger, fmi2Integer, const)
NO_VARIABLES(fmi2SetBoolean, fmi2Boolean, const)
NO_VARIABLES(fmi2SetString, fmi2String, const)

#define STATE(p) ((Snapshot **)(p))

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    if (!c) return fmi2Error;
    return (fmi2Status)snapshot_get(INST, "fmi2GetFMUstate", STATE(FMUstate));
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    if (!c) return fmi2Error;
    return (fmi2Status)snapshot_set(INST, "fmi2SetFMUstate", (const Snapshot *)FMUstate);
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    if (!c) return fmi2Error;
    return (fmi2Status)snapshot_free(INST, "fmi2FreeFMUstate", STATE(FMUstate));
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    if (!c) return fmi2Error;
    return (fmi2Status)snapshot_size(INST, "fmi2SerializedFMUstateSize",
                                     (const Snapshot *)FMUstate, size);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serialized[],
                                 size_t size) {
    if (!c) return fmi2Error;
    return (fmi2Status)snapshot_serialize(INST, "fmi2SerializeFMUstate",
                                          (const Snapshot *)FMUstate,
                                          (unsigned char *)serialized, size);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serialized[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    if (!c) return fmi2Error;
    return (fmi2Status)snapshot_deserialize(INST, "fmi2DeSerializeFMUstate",
                                            (const unsigned char *)serialized, size,
                                            STATE(FMUstate));
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[],
                                        size_t nUnknown, const fmi2ValueReference vKnown[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown;
    (void)nUnknown;
    (void)vKnown;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* ---------------------------------------------------------------- Model Exchange */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    BEGIN("fmi2EnterEventMode", MODE_EVENT | MODE_CONTINUOUS);
    INST->mode = MODE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    BEGIN("fmi2NewDiscreteStates", MODE_EVENT);
    if (!info) return (fmi2Status)instance_error(INST, "fmi2NewDiscreteStates: null eventInfo");
    memset(info, 0, sizeof(*info));
    /* state events: a joint reached its limit (clamped here), v_f changed (v_act follows) */
    info->valuesOfContinuousStatesChanged = model_event_update(&INST->model) ? fmi2True : fmi2False;
    if (model_jackknifed(&INST->model))
        return (fmi2Status)instance_error(INST, "fmi2NewDiscreteStates: jackknife: |beta| reached "
                                                "beta_max = %g rad at t = %.17g",
                                          INST->model.r[VR_BETA_MAX], INST->time);
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    BEGIN("fmi2EnterContinuousTimeMode", MODE_EVENT);
    INST->mode = MODE_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN("fmi2CompletedIntegratorStep", MODE_CONTINUOUS);
    if (enterEventMode) *enterEventMode = fmi2False;
    if (terminateSimulation) *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    BEGIN("fmi2SetTime", MODE_EVENT | MODE_CONTINUOUS);
    if (!isfinite(time))
        return (fmi2Status)instance_error(INST, "fmi2SetTime: time must be finite");
    if (instance_check_stop_time(INST, "fmi2SetTime", time) != STATUS_OK) return fmi2Error;
    INST->time = time;
    return fmi2OK;
}

static fmi2Status check_state_vector(Instance *inst, const char *function, const void *x,
                                     size_t nx) {
    if (!x && nx > 0) return (fmi2Status)instance_error(inst, "%s: null array", function);
    if (nx != N_STATES)
        return (fmi2Status)instance_error(inst, "%s: expected %d states, got %zu", function,
                                          N_STATES, nx);
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    BEGIN("fmi2SetContinuousStates", MODE_CONTINUOUS);
    if (check_state_vector(INST, "fmi2SetContinuousStates", x, nx) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nx; i++) {
        if (!isfinite(x[i]))
            return (fmi2Status)instance_error(INST, "fmi2SetContinuousStates: state %s is not "
                                                    "finite, rejected", VARIABLES[FIRST_STATE + i].name);
    }
    model_set_states(&INST->model, x);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    BEGIN("fmi2GetDerivatives", MODES_ANY & ~MODE_INSTANTIATED);
    if (check_state_vector(INST, "fmi2GetDerivatives", derivatives, nx) != fmi2OK)
        return fmi2Error;
    model_get_derivatives(&INST->model, derivatives);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    BEGIN("fmi2GetEventIndicators", MODES_ANY & ~MODE_INSTANTIATED);
    if (ni != N_EVENT_INDICATORS || !eventIndicators)
        return (fmi2Status)instance_error(INST, "fmi2GetEventIndicators: expected %d event "
                                                "indicators, got %zu", N_EVENT_INDICATORS, ni);
    model_get_event_indicators(&INST->model, eventIndicators);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    BEGIN("fmi2GetContinuousStates", MODES_ANY & ~MODE_INSTANTIATED);
    if (check_state_vector(INST, "fmi2GetContinuousStates", x, nx) != fmi2OK) return fmi2Error;
    model_get_states(&INST->model, x);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    BEGIN("fmi2GetNominalsOfContinuousStates", MODES_ANY);
    if (check_state_vector(INST, "fmi2GetNominalsOfContinuousStates", x_nominal, nx) != fmi2OK)
        return fmi2Error;
    for (size_t i = 0; i < nx; i++) x_nominal[i] = 1.0;
    return fmi2OK;
}

/* ---------------------------------------------------------------- Co-Simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN("fmi2DoStep", MODE_STEP);
    return (fmi2Status)instance_do_step(INST, currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

/* Every status request concerns an asynchronous or discarded doStep, which this slave never has:
 * the status cannot be supplied (fmi2Discard, FMI 2.0.4 section 4.2.3). */
static fmi2Status no_status(fmi2Component c, const char *function) {
    BEGIN(function, MODES_ANY);
    return (fmi2Status)instance_discard(INST, "%s: no status to report (doStep is synchronous "
                                              "and never discards)", function);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetRealStatus");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetStringStatus");
}
