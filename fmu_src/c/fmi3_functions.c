/*
 * fmi3_functions.c -- every FMI 3.0 entry point, over the same runtime as the FMI 2.0 FMUs.
 *
 * Supported: Co-Simulation without event mode, early return, intermediate update or clocks;
 * fmi3Get/SetFloat64 on the array and scalar variables (nValues checked against the elements
 * the value references name), fmi3Get/SetUInt64 on the structural parameter n (vr 0, fixed at
 * build time: Configuration Mode accepts only its built value); FMU state get/set/free/
 * serialize/deserialize with the runtime's integrity checks; fmi3GetDirectionalDerivative
 * (CasADi forward mode) and fmi3GetAdjointDerivative (CasADi reverse mode); logging categories.
 * Every other function is present and returns fmi3Error with a message.
 *
 * The shape of each function is that of fmi2_functions.c: check the instance, check the state
 * against the mask of states in which FMI 3.0 allows the call (else "illegal call sequence"),
 * check the arguments, work through fmu_runtime.c, log.  Any fmi3Error moves the instance to the
 * Error state (afterwards only getters, fmi3SetFMUState, fmi3Reset and fmi3FreeInstance); a
 * rejected doStep returns fmi3Discard with lastSuccessfulTime, after which the FMU refuses
 * further steps (it may be terminated, read, reset or set to an earlier FMU state).
 *
 * The runtime's machine states serve FMI 3.0: Instantiated, InitializationMode, StepComplete
 * (= Step Mode), StepFailed (= Step Mode after a discarded step), Terminated, Error; the
 * Configuration Mode is a flag of this file (the runtime never sees it: no FMU state may be taken
 * there).  The runtime's own messages (those of fmu_do_step) name the FMI 3.0 functions: the
 * instance carries FMI3_NAMES.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_fmi3.h"

#define ST3_CONFIGURATION (1 << 12)

#define MASK_ANY (ST_INSTANTIATED | ST3_CONFIGURATION | ST_INITIALIZATION_MODE | ST_STEP_COMPLETE \
                  | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)
#define MASK_SetDebugLogging MASK_ANY
#define MASK_Reset MASK_ANY
#define MASK_EnterConfigurationMode ST_INSTANTIATED
#define MASK_ExitConfigurationMode ST3_CONFIGURATION
#define MASK_EnterInitializationMode ST_INSTANTIATED
#define MASK_ExitInitializationMode ST_INITIALIZATION_MODE
#define MASK_Terminate (ST_STEP_COMPLETE | ST_STEP_FAILED)
#define MASK_Get (ST_INITIALIZATION_MODE | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED \
                  | ST_ERROR)
#define MASK_GetStructural (MASK_Get | ST_INSTANTIATED | ST3_CONFIGURATION)
#define MASK_Set (ST_INSTANTIATED | ST_INITIALIZATION_MODE | ST_STEP_COMPLETE)
#define MASK_SetStructural ST3_CONFIGURATION
#define MASK_FMUState (ST_INSTANTIATED | ST_INITIALIZATION_MODE | ST_STEP_COMPLETE | ST_STEP_FAILED \
                       | ST_TERMINATED | ST_ERROR)
#define MASK_Derivative MASK_Get
#define MASK_DoStep ST_STEP_COMPLETE

/* The names the runtime's messages give the entry points: fmi3DoStep returns the last successful
   time in its argument lastSuccessfulTime. */
static const fmu_api_names FMI3_NAMES = {"fmi3DoStep", "lastSuccessfulTime"};

/* as in fmi2_functions.c: a communication point matches the FMU time within this fraction of h */
#define FMU_TIME_TOLERANCE 1e-3

/* What an FMI 3.0 instance adds to the runtime's: the environment's logger, the Configuration
   Mode flag and the adjoint function's work arrays (inst->cb.componentEnvironment points here). */
typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    int configuration;
    fmu_work work;
    void *work_block;
    double *buf;   /* wxdot (n_x), wy (n_y), ax (n_x), au (n_u), ap (n_p) */
} fmu3_env;

static fmu3_env *env_of(const fmu_instance *inst)
{
    return (fmu3_env *)inst->cb.componentEnvironment;
}

static int state_of(const fmu_instance *inst)
{
    return env_of(inst)->configuration ? ST3_CONFIGURATION : inst->s.machine_state;
}

static const char *state_name(int s)
{
    switch (s) {
    case ST_INSTANTIATED: return "Instantiated";
    case ST3_CONFIGURATION: return "ConfigurationMode";
    case ST_INITIALIZATION_MODE: return "InitializationMode";
    case ST_STEP_COMPLETE: return "StepMode";
    case ST_STEP_FAILED: return "StepMode after a discarded step";
    case ST_TERMINATED: return "Terminated";
    case ST_ERROR: return "Error";
    default: return "unknown";
    }
}

/* The runtime logs through an FMI 2.0 logger (message with '%' doubled): undo the escaping and
   hand the text to the FMI 3.0 callback. */
static void logger_adapter(fmi2ComponentEnvironment e, fmi2String name, fmi2Status status,
                           fmi2String category, fmi2String message, ...)
{
    fmu3_env *env = (fmu3_env *)e;
    char text[2048];
    va_list ap;
    (void)name;
    if (env == NULL || env->log == NULL) return;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message, ap);
    va_end(ap);
    env->log(env->env, (fmi3Status)status, category, text);
}

static void *allocate(size_t n, size_t size) { return calloc(n, size); }
static void release(void *p) { free(p); }

static fmi3Status fail(fmu_instance *inst, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(FMU_PRINTF_FORMAT, 2, 3)))
#endif
    ;

static fmi3Status fail(fmu_instance *inst, const char *fmt, ...)
{
    char message[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(message, sizeof message, fmt, ap);
    va_end(ap);
    fmu_log(inst, fmi2Error, LOG_STATUS_ERROR, "%s", message);
    env_of(inst)->configuration = 0;
    inst->s.machine_state = ST_ERROR;
    return fmi3Error;
}

static int allowed(fmu_instance *inst, const char *function, int mask)
{
    int s = state_of(inst);
    if (s & mask) {
        fmu_log(inst, fmi2OK, LOG_CALLS, "%s", function);
        return 1;
    }
    fail(inst, "%s: illegal call sequence: the call is not allowed in state %s", function,
         state_name(s));
    return 0;
}

#define BEGIN(function, mask) \
    fmu_instance *inst = (fmu_instance *)instance; \
    if (inst == NULL) return fmi3Error; \
    if (!allowed(inst, function, mask)) return fmi3Error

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

/* The array of Float64 value reference vr, or NULL. */
static const fmu3_array *array_of(fmi3ValueReference vr)
{
    if (vr == 0 || vr > FMU3_MODEL.n_arrays) return NULL;
    return &FMU3_MODEL.arrays[vr - 1];
}

static const fmu_variable *row_of(const fmu3_array *a) { return &FMU_MODEL.vars[a->first]; }

/* The array name: the runtime name of the first element without its subscript. */
static void array_name(const fmu3_array *a, char *out, size_t size)
{
    const char *name = row_of(a)->name;
    size_t i = 0;
    int der = strncmp(name, "der(", 4) == 0;
    for (; name[i] != '\0' && name[i] != '[' && i + 2 < size; i++) out[i] = name[i];
    if (der && i + 2 < size) out[i++] = ')';
    out[i] = '\0';
}

/* Check the value references of a Float64 call; the number of elements they name in *n. */
static fmi3Status count_elements(fmu_instance *inst, const char *function,
                                 const fmi3ValueReference vr[], size_t nvr, size_t *n)
{
    size_t i, total = 0;
    for (i = 0; i < nvr; i++) {
        const fmu3_array *a = array_of(vr[i]);
        if (a == NULL) {
            return fail(inst, "%s: unknown value reference %u (this FMU has Float64 value "
                        "references 1 to %zu%s)", function, (unsigned)vr[i], FMU3_MODEL.n_arrays,
                        vr[i] == 0 ? "; 0 is the UInt64 structural parameter n" : "");
        }
        total += a->count;
    }
    *n = total;
    return fmi3OK;
}

static fmi3Status check_n_values(fmu_instance *inst, const char *function, const char *what,
                                 size_t expected, size_t given)
{
    if (expected != given) {
        return fail(inst, "%s: %s = %zu, but the value references name %zu elements (each array "
                    "counts its elements, in row-major order)", function, what, given, expected);
    }
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Common functions                                                                           */
/* ------------------------------------------------------------------------------------------ */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    size_t i;
    int j, which[LOG_N_CATEGORIES];
    BEGIN("fmi3SetDebugLogging", MASK_SetDebugLogging);
    if (nCategories == 0) {
        for (j = 0; j < LOG_N_CATEGORIES; j++) inst->log_on[j] = loggingOn ? 1 : 0;
        return fmi3OK;
    }
    NOT_NULL("fmi3SetDebugLogging", "categories[]", categories);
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
            return fail(inst, "fmi3SetDebugLogging: unknown log category \"%s\"; the categories "
                        "are logStatusError, logStatusWarning, logCalls, logStep",
                        categories[i] ? categories[i] : "(NULL)");
        }
    }
    for (j = 0; j < LOG_N_CATEGORIES; j++) {
        if (which[j]) inst->log_on[j] = loggingOn ? 1 : 0;
    }
    return fmi3OK;
}

static void log_without_instance(fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                 const char *message)
{
    if (log != NULL) log(env, fmi3Error, "logStatusError", message);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    char message[256];
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn;
    snprintf(message, sizeof message, "fmi3InstantiateModelExchange: %s is a Co-Simulation FMU "
             "only; use fmi3InstantiateCoSimulation", FMU_MODEL.model_identifier);
    log_without_instance(instanceEnvironment, logMessage, message);
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName,
                                               fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    char message[256];
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn; (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    snprintf(message, sizeof message, "fmi3InstantiateScheduledExecution: %s is a Co-Simulation "
             "FMU only; use fmi3InstantiateCoSimulation", FMU_MODEL.model_identifier);
    log_without_instance(instanceEnvironment, logMessage, message);
    return NULL;
}

static void env_free(fmu3_env *env)
{
    if (env == NULL) return;
    free(env->work_block);
    free(env->buf);
    free(env);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    const fmu_model *m = &FMU_MODEL;
    const fmu_work_size *ws = &FMU3_MODEL.adjoint_work;
    fmi2CallbackFunctions cb;
    fmu_instance *inst;
    fmu3_env *env;
    char message[512];
    int j;
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)intermediateUpdate;
    (void)requiredIntermediateVariables;
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_without_instance(instanceEnvironment, logMessage,
                             "fmi3InstantiateCoSimulation: instanceName must be a non-empty string");
        return NULL;
    }
    if (eventModeUsed) {
        log_without_instance(instanceEnvironment, logMessage,
                             "fmi3InstantiateCoSimulation: eventModeUsed = true, but this FMU has "
                             "no event mode (hasEventMode=\"false\"); instantiate with "
                             "eventModeUsed = false");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        log_without_instance(instanceEnvironment, logMessage,
                             "fmi3InstantiateCoSimulation: requiredIntermediateVariables given, but "
                             "this FMU provides no intermediate update "
                             "(providesIntermediateUpdate=\"false\")");
        return NULL;
    }
    if (instantiationToken == NULL || strcmp(instantiationToken, m->guid) != 0) {
        snprintf(message, sizeof message,
                 "fmi3InstantiateCoSimulation: instantiationToken mismatch: got \"%.100s\", this "
                 "binary of %s has \"%s\"; the modelDescription.xml and the binary come from "
                 "different builds", instantiationToken ? instantiationToken : "(NULL)",
                 m->model_identifier, m->guid);
        log_without_instance(instanceEnvironment, logMessage, message);
        return NULL;
    }
    env = (fmu3_env *)calloc(1, sizeof(fmu3_env));
    if (env != NULL) {
        env->env = instanceEnvironment;
        env->log = logMessage;
        env->buf = (double *)calloc(2 * m->n_x + m->n_y + m->n_u + m->n_p + 1, sizeof(double));
        env->work_block = calloc(1, ws->n_arg * sizeof(double *) + ws->n_res * sizeof(double *)
                                 + ws->n_iw * sizeof(fmu_int) + ws->n_w * sizeof(double) + 1);
    }
    if (env == NULL || env->buf == NULL || env->work_block == NULL) {
        env_free(env);
        log_without_instance(instanceEnvironment, logMessage,
                             "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    {
        unsigned char *wb = (unsigned char *)env->work_block;
        env->work.arg = (const double **)(void *)wb;
        wb += ws->n_arg * sizeof(double *);
        env->work.res = (double **)(void *)wb;
        wb += ws->n_res * sizeof(double *);
        env->work.iw = (fmu_int *)(void *)wb;
        wb += ws->n_iw * sizeof(fmu_int);
        env->work.w = (double *)(void *)wb;
    }
    cb.logger = logger_adapter;
    cb.allocateMemory = allocate;
    cb.freeMemory = release;
    cb.stepFinished = NULL;
    cb.componentEnvironment = env;
    inst = fmu_instance_new(instanceName, &cb, &FMI3_NAMES);
    if (inst == NULL) {
        env_free(env);
        log_without_instance(instanceEnvironment, logMessage,
                             "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    /* errors always, warnings with loggingOn; calls and steps need fmi3SetDebugLogging (as FMI
       2.0: a master that instantiates with loggingOn and never sets categories gets no trace) */
    for (j = 0; j < LOG_N_CATEGORIES; j++) inst->log_on[j] = 0;
    inst->log_on[LOG_STATUS_ERROR] = 1;
    inst->log_on[LOG_STATUS_WARNING] = loggingOn ? 1 : 0;
    fmu_instance_reset(inst);
    fmu_log(inst, fmi2OK, LOG_CALLS, "fmi3InstantiateCoSimulation: %s instance \"%s\"",
            m->model_identifier, instanceName);
    return (fmi3Instance)inst;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    fmu_instance *inst = (fmu_instance *)instance;
    fmu3_env *env;
    if (inst == NULL) return;
    fmu_log(inst, fmi2OK, LOG_CALLS, "fmi3FreeInstance");
    env = env_of(inst);
    fmu_instance_free(inst);
    env_free(env);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    BEGIN("fmi3EnterInitializationMode", MASK_EnterInitializationMode);
    if (!isfinite(startTime)) {
        return fail(inst, "fmi3EnterInitializationMode: startTime = %g is not finite", startTime);
    }
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime)) {
        return fail(inst, "fmi3EnterInitializationMode: stopTime = %g must be finite and >= "
                    "startTime = %g", stopTime, startTime);
    }
    if (toleranceDefined) {
        fmu_log(inst, fmi2OK, LOG_CALLS, "fmi3EnterInitializationMode: tolerance %g ignored: "
                "fixed-step integration, accuracy set by max_internal_step", tolerance);
    }
    if (fmu_check_parameters(inst, "fmi3EnterInitializationMode") != fmi2OK) {
        inst->s.machine_state = ST_ERROR;
        return fmi3Error;
    }
    inst->s.start_time = startTime;
    inst->s.t_base = startTime;
    inst->s.k = 0;
    inst->s.h_current = 0.0;
    inst->s.last_successful_time = startTime;
    inst->s.stop_time_defined = stopTimeDefined ? 1 : 0;
    inst->s.stop_time = stopTimeDefined ? stopTime : 0.0;
    inst->s.machine_state = ST_INITIALIZATION_MODE;
    fmu_touch(inst);
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    size_t i;
    BEGIN("fmi3ExitInitializationMode", MASK_ExitInitializationMode);
    if (fmu_check_parameters(inst, "fmi3ExitInitializationMode") != fmi2OK) {
        inst->s.machine_state = ST_ERROR;
        return fmi3Error;
    }
    fmu_touch(inst);
    if (fmu_update(inst, 0) != 0) {
        return fail(inst, "fmi3ExitInitializationMode: evaluating the initial state x0(p) failed");
    }
    for (i = 0; i < FMU_MODEL.n_x; i++) {
        if (!isfinite(inst->s.x[i])) {
            return fail(inst, "fmi3ExitInitializationMode: initial state %zu is not finite (%g); "
                        "check the parameters", i, inst->s.x[i]);
        }
    }
    inst->s.t_base = inst->s.start_time;
    inst->s.k = 0;
    inst->s.h_current = 0.0;
    inst->s.last_successful_time = inst->s.start_time;
    inst->s.machine_state = ST_STEP_COMPLETE;
    fmu_touch(inst);
    return fmi3OK;
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    BEGIN("fmi3EnterConfigurationMode", MASK_EnterConfigurationMode);
    env_of(inst)->configuration = 1;
    return fmi3OK;
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    BEGIN("fmi3ExitConfigurationMode", MASK_ExitConfigurationMode);
    env_of(inst)->configuration = 0;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    BEGIN("fmi3Terminate", MASK_Terminate);
    inst->s.machine_state = ST_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    BEGIN("fmi3Reset", MASK_Reset);
    env_of(inst)->configuration = 0;
    fmu_instance_reset(inst);
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Getting and setting variable values                                                         */
/* ------------------------------------------------------------------------------------------ */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    size_t i, j, n = 0, at = 0;
    unsigned need = 0;
    BEGIN("fmi3GetFloat64", MASK_Get);
    if (nValueReferences == 0) {
        return check_n_values(inst, "fmi3GetFloat64", "nValues", 0, nValues);
    }
    NOT_NULL("fmi3GetFloat64", "valueReferences[]", valueReferences);
    NOT_NULL("fmi3GetFloat64", "values[]", values);
    if (count_elements(inst, "fmi3GetFloat64", valueReferences, nValueReferences, &n) != fmi3OK) {
        return fmi3Error;
    }
    if (check_n_values(inst, "fmi3GetFloat64", "nValues", n, nValues) != fmi3OK) return fmi3Error;
    for (i = 0; i < nValueReferences; i++) {
        const fmu3_array *a = array_of(valueReferences[i]);
        for (j = 0; j < a->count; j++) need |= inst->access[a->first + j];
    }
    if (fmu_update(inst, need & FMU_NEED_MASK) != 0) {
        return fail(inst, "fmi3GetFloat64: evaluating the model outputs failed");
    }
    for (i = 0; i < nValueReferences; i++) {
        const fmu3_array *a = array_of(valueReferences[i]);
        for (j = 0; j < a->count; j++) {
            unsigned r = a->first + (unsigned)j;
            const double *where = inst->value_of[r];
            values[at++] = where != NULL ? *where : inst->s.x[inst->state_index[r]];
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    const fmu_model *m = &FMU_MODEL;
    size_t i, j, n = 0, at = 0;
    int before_init;
    unsigned inputs_only = FMU_SET_INPUT;
    char name[128];
    BEGIN("fmi3SetFloat64", MASK_Set);
    if (nValueReferences == 0) {
        return check_n_values(inst, "fmi3SetFloat64", "nValues", 0, nValues);
    }
    NOT_NULL("fmi3SetFloat64", "valueReferences[]", valueReferences);
    NOT_NULL("fmi3SetFloat64", "values[]", values);
    if (count_elements(inst, "fmi3SetFloat64", valueReferences, nValueReferences, &n) != fmi3OK) {
        return fmi3Error;
    }
    if (check_n_values(inst, "fmi3SetFloat64", "nValues", n, nValues) != fmi3OK) return fmi3Error;
    before_init = inst->s.machine_state & (ST_INSTANTIATED | ST_INITIALIZATION_MODE);
    /* check everything first, so that a refused call changes nothing */
    for (i = 0; i < nValueReferences; i++) {
        const fmu3_array *a = array_of(valueReferences[i]);
        const fmu_variable *v0 = row_of(a);
        array_name(a, name, sizeof name);
        if (v0->kind == FMU_OUTPUT || v0->kind == FMU_STATE || v0->kind == FMU_DERIVATIVE) {
            return fail(inst, "fmi3SetFloat64: variable %s (vr %u) is %s computed by the FMU; it "
                        "cannot be set", name, (unsigned)valueReferences[i], kind_name(v0->kind));
        }
        for (j = 0; j < a->count; j++, at++) {
            const fmu_variable *v = &m->vars[a->first + j];
            inputs_only &= inst->access[a->first + j];
            if (v->kind != FMU_INPUT && !v->tunable && !before_init) {
                return fail(inst, "fmi3SetFloat64: variable %s (vr %u) is a fixed parameter; it "
                            "can be set only before fmi3ExitInitializationMode (use fmi3Reset to "
                            "change it)", name, (unsigned)valueReferences[i]);
            }
            if (!fmu_accepts(v, values[at])) {
                return fail(inst, "fmi3SetFloat64: variable %s (vr %u) = %.16g refused: the value "
                            "must be %s; the variable keeps its value", v->name,
                            (unsigned)valueReferences[i], values[at], v->range);
            }
        }
    }
    at = 0;
    for (i = 0; i < nValueReferences; i++) {
        const fmu3_array *a = array_of(valueReferences[i]);
        for (j = 0; j < a->count; j++) *inst->value_of[a->first + j] = values[at++];
    }
    if (inputs_only) fmu_touch_inputs(inst);  /* the parameter-only held values stay valid */
    else fmu_touch(inst);
    return fmi3OK;
}

fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, fmi3UInt64 values[], size_t nValues)
{
    size_t i;
    BEGIN("fmi3GetUInt64", MASK_GetStructural);
    if (check_n_values(inst, "fmi3GetUInt64", "nValues", nValueReferences, nValues) != fmi3OK) {
        return fmi3Error;
    }
    if (nValueReferences == 0) return fmi3OK;
    NOT_NULL("fmi3GetUInt64", "valueReferences[]", valueReferences);
    NOT_NULL("fmi3GetUInt64", "values[]", values);
    for (i = 0; i < nValueReferences; i++) {
        if (valueReferences[i] != 0) {
            return fail(inst, "fmi3GetUInt64: unknown value reference %u: the only UInt64 "
                        "variable is the structural parameter n (vr 0)",
                        (unsigned)valueReferences[i]);
        }
    }
    for (i = 0; i < nValueReferences; i++) values[i] = FMU3_MODEL.n_joints;
    return fmi3OK;
}

fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const fmi3UInt64 values[], size_t nValues)
{
    size_t i;
    BEGIN("fmi3SetUInt64", MASK_SetStructural);
    if (check_n_values(inst, "fmi3SetUInt64", "nValues", nValueReferences, nValues) != fmi3OK) {
        return fmi3Error;
    }
    if (nValueReferences == 0) return fmi3OK;
    NOT_NULL("fmi3SetUInt64", "valueReferences[]", valueReferences);
    NOT_NULL("fmi3SetUInt64", "values[]", values);
    for (i = 0; i < nValueReferences; i++) {
        if (valueReferences[i] != 0) {
            return fail(inst, "fmi3SetUInt64: unknown value reference %u: the only UInt64 "
                        "variable is the structural parameter n (vr 0)",
                        (unsigned)valueReferences[i]);
        }
        if (values[i] != FMU3_MODEL.n_joints) {
            return fail(inst, "fmi3SetUInt64: n = %llu refused: this binary of %s is built for "
                        "n = %llu joints; build the FMU for another arm instead",
                        (unsigned long long)values[i], FMU_MODEL.model_identifier,
                        FMU3_MODEL.n_joints);
        }
    }
    return fmi3OK;
}

/* The other variable types: this FMU has none, so any value reference is unknown. */
#define NO_VARIABLES(function, mask, TYPE) \
    BEGIN(function, mask); \
    (void)values; (void)nValues; \
    if (nValueReferences == 0) return fmi3OK; \
    NOT_NULL(function, "valueReferences[]", valueReferences); \
    return fail(inst, "%s: unknown value reference %u: this FMU has Float64 variables and the " \
                "UInt64 structural parameter n only, no " TYPE " variables", function, \
                (unsigned)valueReferences[0])

#define GETTER(NAME, TYPE) \
    fmi3Status fmi3Get##NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, TYPE values[], size_t nValues) \
    { NO_VARIABLES("fmi3Get" #NAME, MASK_Get, #NAME); }
#define SETTER(NAME, TYPE) \
    fmi3Status fmi3Set##NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, const TYPE values[], size_t nValues) \
    { NO_VARIABLES("fmi3Set" #NAME, MASK_Set, #NAME); }

GETTER(Float32, fmi3Float32)
GETTER(Int8, fmi3Int8)
GETTER(UInt8, fmi3UInt8)
GETTER(Int16, fmi3Int16)
GETTER(UInt16, fmi3UInt16)
GETTER(Int32, fmi3Int32)
GETTER(UInt32, fmi3UInt32)
GETTER(Int64, fmi3Int64)
GETTER(Boolean, fmi3Boolean)
GETTER(String, fmi3String)
SETTER(Float32, fmi3Float32)
SETTER(Int8, fmi3Int8)
SETTER(UInt8, fmi3UInt8)
SETTER(Int16, fmi3Int16)
SETTER(UInt16, fmi3UInt16)
SETTER(Int32, fmi3Int32)
SETTER(UInt32, fmi3UInt32)
SETTER(Int64, fmi3Int64)
SETTER(Boolean, fmi3Boolean)
SETTER(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    (void)valueSizes;
    NO_VARIABLES("fmi3GetBinary", MASK_Get, "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes;
    NO_VARIABLES("fmi3SetBinary", MASK_Set, "Binary");
}

/* Refuse a function this FMU does not support (the capability flags of modelDescription.xml
   say so), with the reason. */
#define UNSUPPORTED(function, reason) \
    fmu_instance *inst = (fmu_instance *)instance; \
    if (inst == NULL) return fmi3Error; \
    return fail(inst, "%s: not supported: %s", function, reason)

#define NO_CLOCKS "this FMU has no clocks"

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    (void)valueReferences; (void)nValueReferences; (void)values;
    UNSUPPORTED("fmi3GetClock", NO_CLOCKS);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    (void)valueReferences; (void)nValueReferences; (void)values;
    UNSUPPORTED("fmi3SetClock", NO_CLOCKS);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference; (void)nDependencies;
    UNSUPPORTED("fmi3GetNumberOfVariableDependencies", "the dependencies are in "
                "modelDescription.xml (providesPerElementDependencies=\"false\")");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    UNSUPPORTED("fmi3GetVariableDependencies", "the dependencies are in modelDescription.xml "
                "(providesPerElementDependencies=\"false\")");
}

/* ------------------------------------------------------------------------------------------ */
/* FMU state                                                                                  */
/* ------------------------------------------------------------------------------------------ */

static int foreign(const fmu_snapshot *snap) { return snap->owner != &FMU_MODEL; }

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    fmu_snapshot *snap;
    BEGIN("fmi3GetFMUState", MASK_FMUState);
    NOT_NULL("fmi3GetFMUState", "FMUState", FMUState);
    snap = (fmu_snapshot *)*FMUState;
    if (snap == NULL) {
        snap = fmu_snapshot_new(inst);
        if (snap == NULL) return fail(inst, "fmi3GetFMUState: out of memory");
    } else if (foreign(snap)) {
        return fail(inst, "fmi3GetFMUState: *FMUState is not an FMU state of %s",
                    FMU_MODEL.model_identifier);
    }
    fmu_snapshot_copy(inst, snap, &inst->s);
    *FMUState = (fmi3FMUState)snap;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    const fmu_snapshot *snap = (const fmu_snapshot *)FMUState;
    BEGIN("fmi3SetFMUState", MASK_FMUState);
    NOT_NULL("fmi3SetFMUState", "FMUState", FMUState);
    if (foreign(snap)) {
        return fail(inst, "fmi3SetFMUState: FMUState is not an FMU state of %s",
                    FMU_MODEL.model_identifier);
    }
    fmu_snapshot_copy(inst, &inst->s, snap);
    fmu_touch(inst);
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    BEGIN("fmi3FreeFMUState", MASK_FMUState);
    NOT_NULL("fmi3FreeFMUState", "FMUState", FMUState);
    if (*FMUState == NULL) return fmi3OK;
    if (foreign((const fmu_snapshot *)*FMUState)) {
        return fail(inst, "fmi3FreeFMUState: *FMUState is not an FMU state of %s",
                    FMU_MODEL.model_identifier);
    }
    fmu_snapshot_free(inst, (fmu_snapshot *)*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    BEGIN("fmi3SerializedFMUStateSize", MASK_FMUState);
    NOT_NULL("fmi3SerializedFMUStateSize", "FMUState", FMUState);
    NOT_NULL("fmi3SerializedFMUStateSize", "size", size);
    if (foreign((const fmu_snapshot *)FMUState)) {
        return fail(inst, "fmi3SerializedFMUStateSize: FMUState is not an FMU state of %s",
                    FMU_MODEL.model_identifier);
    }
    *size = fmu_serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    BEGIN("fmi3SerializeFMUState", MASK_FMUState);
    NOT_NULL("fmi3SerializeFMUState", "FMUState", FMUState);
    NOT_NULL("fmi3SerializeFMUState", "serializedState[]", serializedState);
    if (foreign((const fmu_snapshot *)FMUState)) {
        return fail(inst, "fmi3SerializeFMUState: FMUState is not an FMU state of %s",
                    FMU_MODEL.model_identifier);
    }
    if (size < fmu_serialized_size()) {
        return fail(inst, "fmi3SerializeFMUState: buffer of %zu bytes is too small, %zu needed "
                    "(ask fmi3SerializedFMUStateSize)", size, fmu_serialized_size());
    }
    fmu_serialize((const fmu_snapshot *)FMUState, (unsigned char *)serializedState);
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    fmu_snapshot *snap;
    const char *why = "";
    int fresh = 0;
    BEGIN("fmi3DeserializeFMUState", MASK_FMUState);
    NOT_NULL("fmi3DeserializeFMUState", "serializedState[]", serializedState);
    NOT_NULL("fmi3DeserializeFMUState", "FMUState", FMUState);
    snap = (fmu_snapshot *)*FMUState;
    if (snap == NULL) {
        snap = fmu_snapshot_new(inst);
        if (snap == NULL) return fail(inst, "fmi3DeserializeFMUState: out of memory");
        fresh = 1;
    } else if (foreign(snap)) {
        return fail(inst, "fmi3DeserializeFMUState: *FMUState is not an FMU state of %s",
                    FMU_MODEL.model_identifier);
    }
    if (fmu_deserialize((const unsigned char *)serializedState, size, snap, &why) != 0) {
        if (fresh) fmu_snapshot_free(inst, snap);
        return fail(inst, "fmi3DeserializeFMUState: refused: %s", why);
    }
    *FMUState = (fmi3FMUState)snap;
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Partial derivatives                                                                         */
/* ------------------------------------------------------------------------------------------ */

static int is_unknown_kind(fmu_kind k) { return k == FMU_OUTPUT || k == FMU_DERIVATIVE; }

static int is_known_kind(fmu_kind k)
{
    return k == FMU_INPUT || k == FMU_STATE || k == FMU_PARAMETER;
}

/* Check unknowns and knowns of a derivative call; their element counts in *n_unknown, *n_known. */
static fmi3Status check_derivative_refs(fmu_instance *inst, const char *function,
                                        const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns,
                                        size_t *n_unknown, size_t *n_known)
{
    size_t i;
    char name[128];
    if (count_elements(inst, function, unknowns, nUnknowns, n_unknown) != fmi3OK) return fmi3Error;
    if (count_elements(inst, function, knowns, nKnowns, n_known) != fmi3OK) return fmi3Error;
    for (i = 0; i < nUnknowns; i++) {
        const fmu3_array *a = array_of(unknowns[i]);
        if (!is_unknown_kind(row_of(a)->kind)) {
            array_name(a, name, sizeof name);
            return fail(inst, "%s: unknown %s (vr %u) is %s; unknowns must be outputs, local "
                        "outputs or state derivatives", function, name, (unsigned)unknowns[i],
                        kind_name(row_of(a)->kind));
        }
    }
    for (i = 0; i < nKnowns; i++) {
        const fmu3_array *a = array_of(knowns[i]);
        if (!is_known_kind(row_of(a)->kind)) {
            array_name(a, name, sizeof name);
            return fail(inst, "%s: known %s (vr %u) is %s; knowns must be inputs, states or "
                        "model parameters", function, name, (unsigned)knowns[i],
                        kind_name(row_of(a)->kind));
        }
    }
    return fmi3OK;
}

static double *known_slot(const fmu_variable *v, double *x, double *u, double *p)
{
    return v->kind == FMU_STATE ? x + v->index : (v->kind == FMU_INPUT ? u + v->index
                                                                      : p + v->index);
}

/* sensitivity = J seed, J = d(unknowns)/d(knowns) at the current (t, x, u, p), the other knowns
   held: one evaluation of the CasADi forward-mode function. */
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    static const char *const F = "fmi3GetDirectionalDerivative";
    const fmu_model *m = &FMU_MODEL;
    const size_t nx = m->n_x, nu = m->n_u, np = m->n_p;
    double *dx, *du, *dp, *dxdot, *dy;
    size_t i, j, n_unknown = 0, n_known = 0, at;
    BEGIN("fmi3GetDirectionalDerivative", MASK_Derivative);
    if (nUnknowns > 0) {
        NOT_NULL(F, "unknowns[]", unknowns);
        NOT_NULL(F, "sensitivity[]", sensitivity);
    }
    if (nKnowns > 0) {
        NOT_NULL(F, "knowns[]", knowns);
        NOT_NULL(F, "seed[]", seed);
    }
    if (check_derivative_refs(inst, F, unknowns, nUnknowns, knowns, nKnowns, &n_unknown,
                              &n_known) != fmi3OK) {
        return fmi3Error;
    }
    if (check_n_values(inst, F, "nSeed", n_known, nSeed) != fmi3OK) return fmi3Error;
    if (check_n_values(inst, F, "nSensitivity", n_unknown, nSensitivity) != fmi3OK) {
        return fmi3Error;
    }
    for (j = 0; j < nSeed; j++) {
        if (!isfinite(seed[j])) return fail(inst, "%s: seed[%zu] = %g is not finite", F, j, seed[j]);
    }
    if (nUnknowns == 0) return fmi3OK;
    if (fmu_update(inst, 0) != 0) return fail(inst, "%s: evaluating the model failed", F);
    dx = inst->seed;
    du = dx + nx;
    dp = du + nu;
    dxdot = dp + np;
    dy = dxdot + nx;
    memset(inst->seed, 0, (nx + nu + np) * sizeof(double));
    for (i = 0, at = 0; i < nKnowns; i++) {
        const fmu3_array *a = array_of(knowns[i]);
        for (j = 0; j < a->count; j++) *known_slot(&m->vars[a->first + j], dx, du, dp) += seed[at++];
    }
    if (m->directional(fmu_time(inst), inst->s.x, inst->s.u, inst->s.p, dx, du, dp, dxdot, dy,
                       &inst->work) != 0) {
        return fail(inst, "%s: evaluating the derivative failed", F);
    }
    for (i = 0, at = 0; i < nUnknowns; i++) {
        const fmu3_array *a = array_of(unknowns[i]);
        for (j = 0; j < a->count; j++) {
            const fmu_variable *v = &m->vars[a->first + j];
            sensitivity[at++] = v->kind == FMU_DERIVATIVE ? dxdot[v->index] : dy[v->index];
        }
    }
    return fmi3OK;
}

/* sensitivity = J^T seed with J as above: one evaluation of the CasADi reverse-mode function. */
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    static const char *const F = "fmi3GetAdjointDerivative";
    const fmu_model *m = &FMU_MODEL;
    const size_t nx = m->n_x, nu = m->n_u, ny = m->n_y;
    double *wxdot, *wy, *ax, *au, *ap;
    size_t i, j, n_unknown = 0, n_known = 0, at;
    fmu3_env *env;
    BEGIN("fmi3GetAdjointDerivative", MASK_Derivative);
    env = env_of(inst);
    if (nUnknowns > 0) {
        NOT_NULL(F, "unknowns[]", unknowns);
        NOT_NULL(F, "seed[]", seed);
    }
    if (nKnowns > 0) {
        NOT_NULL(F, "knowns[]", knowns);
        NOT_NULL(F, "sensitivity[]", sensitivity);
    }
    if (check_derivative_refs(inst, F, unknowns, nUnknowns, knowns, nKnowns, &n_unknown,
                              &n_known) != fmi3OK) {
        return fmi3Error;
    }
    if (check_n_values(inst, F, "nSeed", n_unknown, nSeed) != fmi3OK) return fmi3Error;
    if (check_n_values(inst, F, "nSensitivity", n_known, nSensitivity) != fmi3OK) return fmi3Error;
    for (j = 0; j < nSeed; j++) {
        if (!isfinite(seed[j])) return fail(inst, "%s: seed[%zu] = %g is not finite", F, j, seed[j]);
    }
    if (nKnowns == 0) return fmi3OK;
    if (fmu_update(inst, 0) != 0) return fail(inst, "%s: evaluating the model failed", F);
    wxdot = env->buf;
    wy = wxdot + nx;
    ax = wy + ny;
    au = ax + nx;
    ap = au + nu;
    memset(env->buf, 0, (nx + ny) * sizeof(double));
    for (i = 0, at = 0; i < nUnknowns; i++) {
        const fmu3_array *a = array_of(unknowns[i]);
        for (j = 0; j < a->count; j++) {
            const fmu_variable *v = &m->vars[a->first + j];
            (v->kind == FMU_DERIVATIVE ? wxdot : wy)[v->index] += seed[at++];
        }
    }
    if (FMU3_MODEL.adjoint(fmu_time(inst), inst->s.x, inst->s.u, inst->s.p, wxdot, wy, ax, au, ap,
                           &env->work) != 0) {
        return fail(inst, "%s: evaluating the derivative failed", F);
    }
    for (i = 0, at = 0; i < nKnowns; i++) {
        const fmu3_array *a = array_of(knowns[i]);
        for (j = 0; j < a->count; j++) {
            sensitivity[at++] = *known_slot(&m->vars[a->first + j], ax, au, ap);
        }
    }
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Co-Simulation                                                                               */
/* ------------------------------------------------------------------------------------------ */

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    (void)valueReferences; (void)orders; (void)values; (void)nValues; (void)nValueReferences;
    UNSUPPORTED("fmi3GetOutputDerivatives", "maxOutputDerivativeOrder=\"0\"");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    double t, h = communicationStepSize;
    fmi2Status status;
    BEGIN("fmi3DoStep", MASK_DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    NOT_NULL("fmi3DoStep", "eventHandlingNeeded", eventHandlingNeeded);
    NOT_NULL("fmi3DoStep", "terminateSimulation", terminateSimulation);
    NOT_NULL("fmi3DoStep", "earlyReturn", earlyReturn);
    NOT_NULL("fmi3DoStep", "lastSuccessfulTime", lastSuccessfulTime);
    if (!(isfinite(h) && h > 0.0)) {
        return fail(inst, "fmi3DoStep: communicationStepSize = %g must be finite and > 0", h);
    }
    t = fmu_time(inst);
    if (!(fabs(currentCommunicationPoint - t) <= FMU_TIME_TOLERANCE * h)) {
        return fail(inst, "fmi3DoStep: currentCommunicationPoint = %.16g does not match the FMU "
                    "time %.16g (tolerance %g * communicationStepSize); steps must follow each "
                    "other without gaps", currentCommunicationPoint, t, FMU_TIME_TOLERANCE);
    }
    if (inst->s.stop_time_defined && t + h > inst->s.stop_time + FMU_TIME_TOLERANCE * h) {
        return fail(inst, "fmi3DoStep: the step to t = %.16g goes past stopTime = %.16g set in "
                    "fmi3EnterInitializationMode", t + h, inst->s.stop_time);
    }
    status = fmu_do_step(inst, h);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = inst->s.last_successful_time;
    if (status == fmi2Discard) {
        inst->s.machine_state = ST_STEP_FAILED;
    } else if (status != fmi2OK) {
        inst->s.machine_state = ST_ERROR;
    }
    return (fmi3Status)status;
}

#define NO_EVENT_MODE "this FMU has no event mode (hasEventMode=\"false\")"
#define CS_ONLY "this FMU supports Co-Simulation only, not Model Exchange"

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { UNSUPPORTED("fmi3EnterEventMode", NO_EVENT_MODE); }

fmi3Status fmi3EnterStepMode(fmi3Instance instance) { UNSUPPORTED("fmi3EnterStepMode", NO_EVENT_MODE); }

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    UNSUPPORTED("fmi3EvaluateDiscreteStates", NO_EVENT_MODE);
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate; (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged; (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined; (void)nextEventTime;
    UNSUPPORTED("fmi3UpdateDiscreteStates", NO_EVENT_MODE);
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    UNSUPPORTED("fmi3EnterContinuousTimeMode", CS_ONLY);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    UNSUPPORTED("fmi3CompletedIntegratorStep", CS_ONLY);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    (void)time;
    UNSUPPORTED("fmi3SetTime", CS_ONLY);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    (void)continuousStates; (void)nContinuousStates;
    UNSUPPORTED("fmi3SetContinuousStates", CS_ONLY);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    (void)derivatives; (void)nContinuousStates;
    UNSUPPORTED("fmi3GetContinuousStateDerivatives", CS_ONLY);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators)
{
    (void)eventIndicators; (void)nEventIndicators;
    UNSUPPORTED("fmi3GetEventIndicators", CS_ONLY);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    (void)continuousStates; (void)nContinuousStates;
    UNSUPPORTED("fmi3GetContinuousStates", CS_ONLY);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    (void)nominals; (void)nContinuousStates;
    UNSUPPORTED("fmi3GetNominalsOfContinuousStates", CS_ONLY);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    UNSUPPORTED("fmi3GetNumberOfEventIndicators", CS_ONLY);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    UNSUPPORTED("fmi3GetNumberOfContinuousStates", CS_ONLY);
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    UNSUPPORTED("fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    (void)qualifiers;
    UNSUPPORTED("fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    UNSUPPORTED("fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    UNSUPPORTED("fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    UNSUPPORTED("fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    UNSUPPORTED("fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    UNSUPPORTED("fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    UNSUPPORTED("fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference; (void)activationTime;
    UNSUPPORTED("fmi3ActivateModelPartition", "this FMU supports Co-Simulation only, not "
                "Scheduled Execution");
}
