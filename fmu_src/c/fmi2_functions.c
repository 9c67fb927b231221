/*
 * fmi2_functions.c -- every FMI 2.0 common and Co-Simulation entry point.
 *
 * Each function has the same shape: check the instance, check the machine state against the mask
 * of states in which the standard allows the call (else "illegal call sequence"), check the
 * arguments, do the work through fmu_runtime.c, log.  Any fmi2Error moves the instance to the
 * Error state (FMI 2.0, section 2.1.3: afterwards only getters, fmi2SetFMUstate, fmi2Reset and
 * fmi2FreeInstance are allowed); a rejected doStep returns fmi2Discard and moves to StepFailed.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmu_runtime.h"

/* States in which each function may be called (FMI 2.0.x, section 4.2.4 state machine). */
#define MASK_ANY_INSTANCE (ST_INSTANTIATED | ST_INITIALIZATION_MODE | ST_STEP_COMPLETE \
                           | ST_STEP_FAILED | ST_STEP_CANCELED | ST_TERMINATED | ST_ERROR)
#define MASK_SetDebugLogging (MASK_ANY_INSTANCE | ST_STEP_IN_PROGRESS)
#define MASK_FreeInstance MASK_ANY_INSTANCE
#define MASK_SetupExperiment ST_INSTANTIATED
#define MASK_EnterInitializationMode ST_INSTANTIATED
#define MASK_ExitInitializationMode ST_INITIALIZATION_MODE
#define MASK_Terminate (ST_STEP_COMPLETE | ST_STEP_FAILED)
#define MASK_Reset MASK_ANY_INSTANCE
#define MASK_Get (ST_INITIALIZATION_MODE | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_STEP_CANCELED \
                  | ST_TERMINATED | ST_ERROR)
#define MASK_Set (ST_INSTANTIATED | ST_INITIALIZATION_MODE | ST_STEP_COMPLETE)
#define MASK_FMUstate MASK_ANY_INSTANCE
#define MASK_GetDirectionalDerivative MASK_Get
#define MASK_SetRealInputDerivatives (ST_INSTANTIATED | ST_INITIALIZATION_MODE | ST_STEP_COMPLETE)
#define MASK_GetRealOutputDerivatives (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_STEP_CANCELED \
                                       | ST_TERMINATED | ST_ERROR)
#define MASK_DoStep ST_STEP_COMPLETE
#define MASK_CancelStep ST_STEP_IN_PROGRESS
#define MASK_Status (ST_STEP_COMPLETE | ST_STEP_IN_PROGRESS | ST_STEP_FAILED | ST_TERMINATED)

/* A communication point matches the FMU time when they differ by at most this fraction of h:
   generous to a master that accumulates t += h (rounding drift), still catching any skipped or
   repeated step (an error of at least h). */
#define FMU_TIME_TOLERANCE 1e-3

/* The names the runtime's messages give the entry points. */
static const fmu_api_names FMI2_NAMES = {"fmi2DoStep", "fmi2LastSuccessfulTime"};

static const char *state_name(int s)
{
    switch (s) {
    case ST_START_AND_END: return "StartAndEnd";
    case ST_INSTANTIATED: return "Instantiated";
    case ST_INITIALIZATION_MODE: return "InitializationMode";
    case ST_STEP_COMPLETE: return "StepComplete";
    case ST_STEP_IN_PROGRESS: return "StepInProgress";
    case ST_STEP_FAILED: return "StepFailed";
    case ST_STEP_CANCELED: return "StepCanceled";
    case ST_TERMINATED: return "Terminated";
    case ST_ERROR: return "Error";
    case ST_FATAL: return "Fatal";
    default: return "unknown";
    }
}

/* Log an error and move to the Error state. */
static fmi2Status fail(fmu_instance *inst, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(FMU_PRINTF_FORMAT, 2, 3)))
#endif
    ;

static fmi2Status fail(fmu_instance *inst, const char *fmt, ...)
{
    char message[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(message, sizeof message, fmt, ap);
    va_end(ap);
    fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s", message);
    inst->s.machine_state = ST_ERROR;
    return fmi2Error;
}

static fmi2Status refused(fmu_instance *inst, const char *function)
{
    return fail(inst, "%s: illegal call sequence: the call is not allowed in state %s", function,
                state_name(inst->s.machine_state));
}

/* Every entry point's start: the instance, the state against the function's mask of allowed
   states (a refused call is logged and answers fmi2Error), the call logged when LOG_CALLS is on.
   A macro, so the common case costs a test and no call. */
#define BEGIN(function, mask) \
    fmu_instance *inst = (fmu_instance *)c; \
    if (inst == NULL) return fmi2Error; \
    if (!(inst->s.machine_state & (mask))) return refused(inst, function); \
    fmu_log(inst, fmi2OK, LOG_CALLS, "%s", function)

#define NOT_NULL(function, what, ptr) \
    do { if ((ptr) == NULL) return fail(inst, "%s: argument %s is NULL", function, what); } while (0)

static const char *kind_name(fmu_kind kind)
{
    switch (kind) {
    case FMU_PARAMETER: return "a parameter";
    case FMU_INPUT: return "an input";
    case FMU_OUTPUT: return "an output";
    case FMU_STATE: return "a state";
    case FMU_MAX_STEP: return "a parameter";
    case FMU_DERIVATIVE: return "a state derivative";
    case FMU_INTEGRATOR: return "a parameter";
    default: return "a variable";
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Common functions                                                                           */
/* ------------------------------------------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    size_t i;
    int j, which[LOG_N_CATEGORIES];
    BEGIN("fmi2SetDebugLogging", MASK_SetDebugLogging);
    if (nCategories == 0) {
        for (j = 0; j < LOG_N_CATEGORIES; j++) inst->log_on[j] = loggingOn ? 1 : 0;
        return fmi2OK;
    }
    NOT_NULL("fmi2SetDebugLogging", "categories[]", categories);
    for (j = 0; j < LOG_N_CATEGORIES; j++) which[j] = 0;
    for (i = 0; i < nCategories; i++) {
        int found = 0;
        if (categories[i] != NULL) {
            for (j = 0; j < LOG_N_CATEGORIES; j++) {
                if (strcmp(categories[i], FMU_LOG_CATEGORY_NAMES[j]) == 0) {
                    which[j] = 1;
                    found = 1;
                }
            }
        }
        if (!found) {
            return fail(inst, "fmi2SetDebugLogging: unknown log category \"%s\"; the categories "
                        "are logStatusError, logStatusWarning, logCalls, logStep",
                        categories[i] ? categories[i] : "(NULL)");
        }
    }
    for (j = 0; j < LOG_N_CATEGORIES; j++) {
        if (which[j]) inst->log_on[j] = loggingOn ? 1 : 0;
    }
    return fmi2OK;
}

static void log_without_instance(const fmi2CallbackFunctions *f, fmi2String name,
                                 const char *message)
{
    char escaped[2048];
    if (f != NULL && f->logger != NULL) {
        fmu_escape_percent(message, escaped, sizeof escaped);
        f->logger(f->componentEnvironment, name ? name : "(NULL)", fmi2Error, "logStatusError",
                  escaped);
    }
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    const fmu_model *m = &FMU_MODEL;
    fmu_instance *inst;
    char message[512];
    int j;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL) return NULL;
    if (functions->allocateMemory == NULL || functions->freeMemory == NULL) {
        log_without_instance(functions, instanceName,
                             "fmi2Instantiate: the callback functions allocateMemory and "
                             "freeMemory must not be NULL");
        return NULL;
    }
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_without_instance(functions, instanceName,
                             "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        snprintf(message, sizeof message,
                 "fmi2Instantiate: %s supports fmi2CoSimulation only, not Model Exchange",
                 m->model_identifier);
        log_without_instance(functions, instanceName, message);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, m->guid) != 0) {
        snprintf(message, sizeof message,
                 "fmi2Instantiate: GUID mismatch: got \"%.100s\", this binary of %s has \"%s\"; "
                 "the modelDescription.xml and the binary come from different builds",
                 fmuGUID ? fmuGUID : "(NULL)", m->model_identifier, m->guid);
        log_without_instance(functions, instanceName, message);
        return NULL;
    }
    inst = fmu_instance_new(instanceName, functions, &FMI2_NAMES);
    if (inst == NULL) {
        log_without_instance(functions, instanceName, "fmi2Instantiate: out of memory");
        return NULL;
    }
    /* Errors always; loggingOn adds warnings only.  FMI 2.0.x, section 2.1.5: "The FMU
       enable/disables LogCategories which are useful for debugging according to this argument.
       Which LogCategories the FMU sets is unspecified."  logCalls and logStep (a message per call)
       need fmi2SetDebugLogging: masters that instantiate with loggingOn = true and never call it
       (libcosim) would otherwise have the FMU format 8 messages per step for nothing. */
    for (j = 0; j < LOG_N_CATEGORIES; j++) inst->log_on[j] = 0;
    inst->log_on[LOG_STATUS_ERROR] = 1;
    inst->log_on[LOG_STATUS_WARNING] = loggingOn ? 1 : 0;
    fmu_instance_reset(inst);
    fmu_log(inst, fmi2OK, LOG_CALLS, "fmi2Instantiate: %s instance \"%s\"", m->model_identifier,
            instanceName);
    return (fmi2Component)inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    fmu_instance *inst = (fmu_instance *)c;
    if (inst == NULL) return;
    fmu_log(inst, fmi2OK, LOG_CALLS, "fmi2FreeInstance");
    fmu_instance_free(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    BEGIN("fmi2SetupExperiment", MASK_SetupExperiment);
    if (!isfinite(startTime)) {
        return fail(inst, "fmi2SetupExperiment: startTime = %g is not finite", startTime);
    }
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime)) {
        return fail(inst, "fmi2SetupExperiment: stopTime = %g must be finite and >= startTime = %g",
                    stopTime, startTime);
    }
    if (toleranceDefined) {
        fmu_log(inst, fmi2OK, LOG_CALLS, "fmi2SetupExperiment: tolerance %g ignored: fixed-step "
                "integration, accuracy set by max_internal_step", tolerance);
    }
    inst->s.start_time = startTime;
    inst->s.t_base = startTime;
    inst->s.k = 0;
    inst->s.h_current = 0.0;
    inst->s.last_successful_time = startTime;
    inst->s.stop_time_defined = stopTimeDefined ? 1 : 0;
    inst->s.stop_time = stopTimeDefined ? stopTime : 0.0;
    fmu_touch(inst);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    BEGIN("fmi2EnterInitializationMode", MASK_EnterInitializationMode);
    if (fmu_check_parameters(inst, "fmi2EnterInitializationMode") != fmi2OK) {
        inst->s.machine_state = ST_ERROR;
        return fmi2Error;
    }
    inst->s.machine_state = ST_INITIALIZATION_MODE;
    fmu_touch(inst);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    size_t i;
    BEGIN("fmi2ExitInitializationMode", MASK_ExitInitializationMode);
    if (fmu_check_parameters(inst, "fmi2ExitInitializationMode") != fmi2OK) {
        inst->s.machine_state = ST_ERROR;
        return fmi2Error;
    }
    fmu_touch(inst);
    if (fmu_update(inst, 0) != 0) {
        return fail(inst, "fmi2ExitInitializationMode: evaluating the initial state x0(p) failed");
    }
    for (i = 0; i < FMU_MODEL.n_x; i++) {
        if (!isfinite(inst->s.x[i])) {
            return fail(inst, "fmi2ExitInitializationMode: initial state %zu is not finite (%g); "
                        "check the parameters", i, inst->s.x[i]);
        }
    }
    inst->s.t_base = inst->s.start_time;
    inst->s.k = 0;
    inst->s.h_current = 0.0;
    inst->s.last_successful_time = inst->s.start_time;
    inst->s.machine_state = ST_STEP_COMPLETE;
    fmu_touch(inst);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    BEGIN("fmi2Terminate", MASK_Terminate);
    inst->s.machine_state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    BEGIN("fmi2Reset", MASK_Reset);
    fmu_instance_reset(inst);
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Getting and setting variable values                                                         */
/* ------------------------------------------------------------------------------------------ */

/* fmi2GetReal with every check and message (the fast path below falls back to it). */
static fmi2Status get_real_checked(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[])
{
    const size_t n_vars = FMU_MODEL.n_vars;
    size_t i;
    unsigned need = 0;
    BEGIN("fmi2GetReal", MASK_Get);
    if (nvr == 0) return fmi2OK;
    NOT_NULL("fmi2GetReal", "vr[]", vr);
    NOT_NULL("fmi2GetReal", "value[]", value);
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= n_vars) {
            return fail(inst, "fmi2GetReal: unknown value reference %u (this FMU has Real value "
                        "references 0 to %zu)", (unsigned)vr[i], n_vars - 1);
        }
        need |= inst->access[vr[i]];
    }
    /* only what is read is evaluated (and, before initialisation, x = x0(p)) */
    if (fmu_update(inst, need & FMU_NEED_MASK) != 0) {
        return fail(inst, "fmi2GetReal: evaluating the model outputs failed");
    }
    for (i = 0; i < nvr; i++) {
        const double *where = inst->value_of[vr[i]];
        value[i] = where != NULL ? *where : inst->s.x[inst->state_index[vr[i]]];
    }
    return fmi2OK;
}

/* The exchange of a co-simulation step: every reference known, logCalls off.  The same
   evaluation and the same reads as get_real_checked, with fewer tests; anything else (before
   anything is evaluated or written) is left to get_real_checked. */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    fmu_instance *inst = (fmu_instance *)c;
    const size_t n_vars = FMU_MODEL.n_vars;
    const unsigned *access;
    double *const *value_of;
    const int *state_index;
    const double *x;
    unsigned need = 0;
    size_t i;
    if (inst == NULL || !(inst->s.machine_state & MASK_Get) || inst->log_on[LOG_CALLS]
        || nvr == 0 || vr == NULL || value == NULL) {
        return get_real_checked(c, vr, nvr, value);
    }
    access = inst->access;
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= n_vars) return get_real_checked(c, vr, nvr, value);
        need |= access[vr[i]];
    }
    if (fmu_update(inst, need & FMU_NEED_MASK) != 0) {
        return fail(inst, "fmi2GetReal: evaluating the model outputs failed");
    }
    value_of = inst->value_of;
    state_index = inst->state_index;
    x = inst->s.x;
    for (i = 0; i < nvr; i++) {
        const double *where = value_of[vr[i]];
        value[i] = where != NULL ? *where : x[state_index[vr[i]]];
    }
    return fmi2OK;
}

/* fmi2SetReal with every check and message (the fast path below falls back to it). */
static fmi2Status set_real_checked(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[])
{
    const fmu_model *m = &FMU_MODEL;
    size_t i;
    int before_init;
    unsigned inputs_only = FMU_SET_INPUT;
    BEGIN("fmi2SetReal", MASK_Set);
    if (nvr == 0) return fmi2OK;
    NOT_NULL("fmi2SetReal", "vr[]", vr);
    NOT_NULL("fmi2SetReal", "value[]", value);
    before_init = inst->s.machine_state & (ST_INSTANTIATED | ST_INITIALIZATION_MODE);
    /* check everything first, so that a refused call changes nothing */
    for (i = 0; i < nvr; i++) {
        const fmu_variable *v;
        if (vr[i] >= m->n_vars) {
            return fail(inst, "fmi2SetReal: unknown value reference %u (this FMU has Real value "
                        "references 0 to %zu)", (unsigned)vr[i], m->n_vars - 1);
        }
        inputs_only &= inst->access[vr[i]];
        /* the common case: a tunable variable without a range, set to a finite value */
        if ((inst->access[vr[i]] & (FMU_SET_OK | FMU_SET_FIXED | FMU_SET_CHECK)) == FMU_SET_OK
            && isfinite(value[i])) {
            continue;
        }
        v = &m->vars[vr[i]];
        if (v->kind == FMU_OUTPUT || v->kind == FMU_STATE || v->kind == FMU_DERIVATIVE) {
            return fail(inst, "fmi2SetReal: variable %s (vr %u) is %s computed by the FMU; it "
                        "cannot be set", v->name, (unsigned)vr[i], kind_name(v->kind));
        }
        if ((v->kind == FMU_PARAMETER || v->kind == FMU_MAX_STEP || v->kind == FMU_INTEGRATOR)
            && !v->tunable && !before_init) {
            return fail(inst, "fmi2SetReal: variable %s (vr %u) is a fixed parameter; it can be "
                        "set only before fmi2ExitInitializationMode (use fmi2Reset to change it)",
                        v->name, (unsigned)vr[i]);
        }
        if (!fmu_accepts(v, value[i])) {
            return fail(inst, "fmi2SetReal: variable %s (vr %u) = %.16g refused: the value must "
                        "be %s; the variable keeps its value", v->name, (unsigned)vr[i],
                        value[i], v->range);
        }
    }
    for (i = 0; i < nvr; i++) *inst->value_of[vr[i]] = value[i];
    if (inputs_only) fmu_touch_inputs(inst);
    else fmu_touch(inst);
    return fmi2OK;
}

/* The exchange of a co-simulation step: every reference known and settable without a check
   (an input or a tunable parameter without a range), every value finite, logCalls off.  Then
   set_real_checked would accept every value and set them in order; this path does the same
   with one pass of tests whose outcome it combines, and leaves anything else (which it has not
   changed) to set_real_checked, so every status and message is that of the checked path. */
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    fmu_instance *inst = (fmu_instance *)c;
    const size_t n_vars = FMU_MODEL.n_vars;
    const unsigned *access;
    double *const *value_of;
    unsigned all = FMU_SET_OK | FMU_SET_INPUT, any = 0;
    unsigned long long exponents = 0;
    size_t i;
    if (inst == NULL || !(inst->s.machine_state & MASK_Set) || inst->log_on[LOG_CALLS]
        || nvr == 0 || vr == NULL || value == NULL) {
        return set_real_checked(c, vr, nvr, value);
    }
    access = inst->access;
    for (i = 0; i < nvr; i++) {
        unsigned long long bits;
        unsigned a;
        if (vr[i] >= n_vars) return set_real_checked(c, vr, nvr, value);
        a = access[vr[i]];
        all &= a;
        any |= a;
        /* not finite exactly when the exponent bits are all ones: then the sum's top bit is set */
        memcpy(&bits, value + i, sizeof bits);
        exponents |= (bits & 0x7ff0000000000000ULL) + 0x0010000000000000ULL;
    }
    if (!(all & FMU_SET_OK) || (any & (FMU_SET_FIXED | FMU_SET_CHECK)) || (exponents >> 63)) {
        return set_real_checked(c, vr, nvr, value);
    }
    value_of = inst->value_of;
    for (i = 0; i < nvr; i++) *value_of[vr[i]] = value[i];
    if (all & FMU_SET_INPUT) fmu_touch_inputs(inst);
    else fmu_touch(inst);
    return fmi2OK;
}

/* This FMU has Real variables only: any Integer, Boolean or String reference is unknown. */
#define NO_VARIABLES(function, mask) \
    BEGIN(function, mask); \
    (void)value; \
    if (nvr == 0) return fmi2OK; \
    NOT_NULL(function, "vr[]", vr); \
    return fail(inst, "%s: unknown value reference %u: this FMU has Real variables only", \
                function, (unsigned)vr[0])

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    NO_VARIABLES("fmi2GetInteger", MASK_Get);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    NO_VARIABLES("fmi2GetBoolean", MASK_Get);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    NO_VARIABLES("fmi2GetString", MASK_Get);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    NO_VARIABLES("fmi2SetInteger", MASK_Set);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    NO_VARIABLES("fmi2SetBoolean", MASK_Set);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    NO_VARIABLES("fmi2SetString", MASK_Set);
}

/* ------------------------------------------------------------------------------------------ */
/* FMU state                                                                                  */
/* ------------------------------------------------------------------------------------------ */

static int foreign(const fmu_snapshot *snap) { return snap->owner != &FMU_MODEL; }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    fmu_snapshot *snap;
    BEGIN("fmi2GetFMUstate", MASK_FMUstate);
    NOT_NULL("fmi2GetFMUstate", "FMUstate", FMUstate);
    snap = (fmu_snapshot *)*FMUstate;
    if (snap == NULL) {
        snap = fmu_snapshot_new(inst);
        if (snap == NULL) return fail(inst, "fmi2GetFMUstate: out of memory");
    } else if (foreign(snap)) {
        return fail(inst, "fmi2GetFMUstate: *FMUstate is not an FMU state of %s",
                    FMU_MODEL.model_identifier);
    }
    fmu_snapshot_copy(inst, snap, &inst->s);
    *FMUstate = (fmi2FMUstate)snap;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    const fmu_snapshot *snap = (const fmu_snapshot *)FMUstate;
    BEGIN("fmi2SetFMUstate", MASK_FMUstate);
    NOT_NULL("fmi2SetFMUstate", "FMUstate", FMUstate);
    if (foreign(snap)) {
        return fail(inst, "fmi2SetFMUstate: FMUstate is not an FMU state of %s",
                    FMU_MODEL.model_identifier);
    }
    fmu_snapshot_copy(inst, &inst->s, snap);
    fmu_touch(inst);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2FreeFMUstate", MASK_FMUstate);
    NOT_NULL("fmi2FreeFMUstate", "FMUstate", FMUstate);
    if (*FMUstate == NULL) return fmi2OK;
    if (foreign((const fmu_snapshot *)*FMUstate)) {
        return fail(inst, "fmi2FreeFMUstate: *FMUstate is not an FMU state of %s",
                    FMU_MODEL.model_identifier);
    }
    fmu_snapshot_free(inst, (fmu_snapshot *)*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    BEGIN("fmi2SerializedFMUstateSize", MASK_FMUstate);
    NOT_NULL("fmi2SerializedFMUstateSize", "FMUstate", FMUstate);
    NOT_NULL("fmi2SerializedFMUstateSize", "size", size);
    if (foreign((const fmu_snapshot *)FMUstate)) {
        return fail(inst, "fmi2SerializedFMUstateSize: FMUstate is not an FMU state of %s",
                    FMU_MODEL.model_identifier);
    }
    *size = fmu_serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    BEGIN("fmi2SerializeFMUstate", MASK_FMUstate);
    NOT_NULL("fmi2SerializeFMUstate", "FMUstate", FMUstate);
    NOT_NULL("fmi2SerializeFMUstate", "serializedState[]", serializedState);
    if (foreign((const fmu_snapshot *)FMUstate)) {
        return fail(inst, "fmi2SerializeFMUstate: FMUstate is not an FMU state of %s",
                    FMU_MODEL.model_identifier);
    }
    if (size < fmu_serialized_size()) {
        return fail(inst, "fmi2SerializeFMUstate: buffer of %zu bytes is too small, %zu needed "
                    "(ask fmi2SerializedFMUstateSize)", size, fmu_serialized_size());
    }
    fmu_serialize((const fmu_snapshot *)FMUstate, (unsigned char *)serializedState);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    fmu_snapshot *snap;
    const char *why = "";
    int fresh = 0;
    BEGIN("fmi2DeSerializeFMUstate", MASK_FMUstate);
    NOT_NULL("fmi2DeSerializeFMUstate", "serializedState[]", serializedState);
    NOT_NULL("fmi2DeSerializeFMUstate", "FMUstate", FMUstate);
    snap = (fmu_snapshot *)*FMUstate;
    if (snap == NULL) {
        snap = fmu_snapshot_new(inst);
        if (snap == NULL) return fail(inst, "fmi2DeSerializeFMUstate: out of memory");
        fresh = 1;
    } else if (foreign(snap)) {
        return fail(inst, "fmi2DeSerializeFMUstate: *FMUstate is not an FMU state of %s",
                    FMU_MODEL.model_identifier);
    }
    if (fmu_deserialize((const unsigned char *)serializedState, size, snap, &why) != 0) {
        if (fresh) fmu_snapshot_free(inst, snap);
        return fail(inst, "fmi2DeSerializeFMUstate: refused: %s", why);
    }
    *FMUstate = (fmi2FMUstate)snap;
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Directional derivatives                                                                     */
/* ------------------------------------------------------------------------------------------ */

/*
 * dvUnknown = J * dvKnown with J the partial derivatives of the unknowns (outputs y or state
 * derivatives der(x)) with respect to the knowns (inputs u, states x, parameters p), the other
 * knowns held fixed, at the current (t, x, u, p): one evaluation of the CasADi forward-mode
 * function with the seed (dx, du, dp) assembled from dvKnown.
 */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    const fmu_model *m = &FMU_MODEL;
    const size_t nx = m->n_x, nu = m->n_u, np = m->n_p;
    double *dx, *du, *dp, *dxdot, *dy;
    size_t i, j;
    BEGIN("fmi2GetDirectionalDerivative", MASK_GetDirectionalDerivative);
    if (nUnknown == 0) return fmi2OK;
    NOT_NULL("fmi2GetDirectionalDerivative", "vUnknown_ref[]", vUnknown_ref);
    NOT_NULL("fmi2GetDirectionalDerivative", "dvUnknown[]", dvUnknown);
    if (nKnown > 0) {
        NOT_NULL("fmi2GetDirectionalDerivative", "vKnown_ref[]", vKnown_ref);
        NOT_NULL("fmi2GetDirectionalDerivative", "dvKnown[]", dvKnown);
    }
    for (i = 0; i < nUnknown; i++) {
        fmi2ValueReference r = vUnknown_ref[i];
        if (r >= m->n_vars) {
            return fail(inst, "fmi2GetDirectionalDerivative: unknown value reference %u", (unsigned)r);
        }
        if (m->vars[r].kind != FMU_OUTPUT && m->vars[r].kind != FMU_DERIVATIVE) {
            return fail(inst, "fmi2GetDirectionalDerivative: unknown %s (vr %u) is %s; unknowns "
                        "must be outputs, local outputs or state derivatives", m->vars[r].name,
                        (unsigned)r, kind_name(m->vars[r].kind));
        }
    }
    for (j = 0; j < nKnown; j++) {
        fmi2ValueReference r = vKnown_ref[j];
        if (r >= m->n_vars) {
            return fail(inst, "fmi2GetDirectionalDerivative: unknown value reference %u", (unsigned)r);
        }
        if (m->vars[r].kind != FMU_INPUT && m->vars[r].kind != FMU_STATE
            && m->vars[r].kind != FMU_PARAMETER) {
            return fail(inst, "fmi2GetDirectionalDerivative: known %s (vr %u) is %s; knowns must "
                        "be inputs, states or model parameters", m->vars[r].name, (unsigned)r,
                        kind_name(m->vars[r].kind));
        }
        if (!isfinite(dvKnown[j])) {
            return fail(inst, "fmi2GetDirectionalDerivative: dvKnown[%zu] = %g is not finite", j,
                        dvKnown[j]);
        }
    }
    if (fmu_update(inst, 0) != 0) {
        return fail(inst, "fmi2GetDirectionalDerivative: evaluating the model failed");
    }
    dx = inst->seed;
    du = dx + nx;
    dp = du + nu;
    dxdot = dp + np;
    dy = dxdot + nx;
    memset(inst->seed, 0, (nx + nu + np) * sizeof(double));
    for (j = 0; j < nKnown; j++) {
        const fmu_variable *b = &m->vars[vKnown_ref[j]];
        double *seed = b->kind == FMU_STATE ? dx : (b->kind == FMU_INPUT ? du : dp);
        seed[b->index] += dvKnown[j];
    }
    if (m->directional(fmu_time(inst), inst->s.x, inst->s.u, inst->s.p, dx, du, dp, dxdot, dy,
                       &inst->work) != 0) {
        return fail(inst, "fmi2GetDirectionalDerivative: evaluating the derivative failed");
    }
    for (i = 0; i < nUnknown; i++) {
        const fmu_variable *a = &m->vars[vUnknown_ref[i]];
        dvUnknown[i] = a->kind == FMU_DERIVATIVE ? dxdot[a->index] : dy[a->index];
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Co-Simulation                                                                               */
/* ------------------------------------------------------------------------------------------ */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    BEGIN("fmi2SetRealInputDerivatives", MASK_SetRealInputDerivatives);
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail(inst, "fmi2SetRealInputDerivatives: not supported: inputs are held constant over "
                "a communication step (canInterpolateInputs=\"false\")");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    BEGIN("fmi2GetRealOutputDerivatives", MASK_GetRealOutputDerivatives);
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return fail(inst, "fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder=\"0\")");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    double t, h = communicationStepSize;
    fmi2Status status;
    BEGIN("fmi2DoStep", MASK_DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!(isfinite(h) && h > 0.0)) {
        return fail(inst, "fmi2DoStep: communicationStepSize = %g must be finite and > 0", h);
    }
    t = fmu_time(inst);
    if (!(fabs(currentCommunicationPoint - t) <= FMU_TIME_TOLERANCE * h)) {
        return fail(inst, "fmi2DoStep: currentCommunicationPoint = %.16g does not match the FMU "
                    "time %.16g (tolerance %g * communicationStepSize); steps must follow each "
                    "other without gaps", currentCommunicationPoint, t, FMU_TIME_TOLERANCE);
    }
    if (inst->s.stop_time_defined && t + h > inst->s.stop_time + FMU_TIME_TOLERANCE * h) {
        return fail(inst, "fmi2DoStep: the step to t = %.16g goes past stopTime = %.16g set in "
                    "fmi2SetupExperiment", t + h, inst->s.stop_time);
    }
    status = fmu_do_step(inst, h);
    if (status == fmi2Discard) {
        inst->s.machine_state = ST_STEP_FAILED;
    } else if (status != fmi2OK) {
        inst->s.machine_state = ST_ERROR;
    }
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    BEGIN("fmi2CancelStep", MASK_CancelStep);
    return fmi2OK;  /* unreachable: doStep is synchronous, StepInProgress never happens */
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    BEGIN("fmi2GetStatus", MASK_Status);
    NOT_NULL("fmi2GetStatus", "value", value);
    (void)s;
    fmu_log(inst, fmi2Discard, LOG_STATUS_WARNING, "fmi2GetStatus: no status of kind %d: doStep "
            "is synchronous (fmi2Pending never happens)", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    BEGIN("fmi2GetRealStatus", MASK_Status);
    NOT_NULL("fmi2GetRealStatus", "value", value);
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->s.last_successful_time;
        return fmi2OK;
    }
    fmu_log(inst, fmi2Discard, LOG_STATUS_WARNING, "fmi2GetRealStatus: only "
            "fmi2LastSuccessfulTime is a Real status, not kind %d", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    BEGIN("fmi2GetIntegerStatus", MASK_Status);
    NOT_NULL("fmi2GetIntegerStatus", "value", value);
    fmu_log(inst, fmi2Discard, LOG_STATUS_WARNING, "fmi2GetIntegerStatus: no Integer status "
            "(kind %d)", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    BEGIN("fmi2GetBooleanStatus", MASK_Status);
    NOT_NULL("fmi2GetBooleanStatus", "value", value);
    if (s == fmi2Terminated) {
        *value = fmi2False;  /* the FMU never asks the master to stop */
        return fmi2OK;
    }
    fmu_log(inst, fmi2Discard, LOG_STATUS_WARNING, "fmi2GetBooleanStatus: only fmi2Terminated "
            "is a Boolean status, not kind %d", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    BEGIN("fmi2GetStringStatus", MASK_Status);
    NOT_NULL("fmi2GetStringStatus", "value", value);
    fmu_log(inst, fmi2Discard, LOG_STATUS_WARNING, "fmi2GetStringStatus: no String status "
            "(kind %d): doStep is synchronous", (int)s);
    return fmi2Discard;
}
