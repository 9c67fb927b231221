/*
 * fmi2_functions.c -- the FMI 2.0 entry points, Co-Simulation and Model Exchange.
 *
 * Each function has the same shape: check the instance, check the machine state against the
 * mask of states in which FMI 2.0 allows the call (else "illegal call sequence"), translate the
 * arguments for one operation of the runtime (fmu_runtime.h), return its status.  Any fmi2Error
 * moves the instance to the Error state (FMI 2.0, section 2.1.3: afterwards only getters,
 * fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance are allowed); a rejected doStep returns
 * fmi2Discard and moves to StepFailed.
 *
 * The messages of the runtime name FMI 2.0 functions and types: the instance carries FMI2_API.
 * The environment's logger takes a printf format, so the runtime's plain text reaches it with
 * every '%' doubled (logger_adapter).  FMI 2.0 value references are the rows of the runtime's
 * table (one per scalar, unique across types; the time row is not one).
 */
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_runtime.h"

/* States in which each function may be called (FMI 2.0.x, sections 3.2.3 and 4.2.4: the Model
   Exchange and Co-Simulation state machines; an instance is in the states of its interface
   only, so one mask serves both where a function is common). */
#define MASK_ANY_INSTANCE (ST_INSTANTIATED | ST_INITIALIZATION_MODE | ST_STEP_COMPLETE \
                           | ST_STEP_FAILED | ST_STEP_CANCELED | ST_EVENT_MODE \
                           | ST_CONTINUOUS_TIME_MODE | ST_TERMINATED | ST_ERROR)
#define MASK_SetDebugLogging (MASK_ANY_INSTANCE | ST_STEP_IN_PROGRESS)
#define MASK_SetupExperiment ST_INSTANTIATED
#define MASK_EnterInitializationMode ST_INSTANTIATED
#define MASK_ExitInitializationMode ST_INITIALIZATION_MODE
#define MASK_Terminate (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_EVENT_MODE | ST_CONTINUOUS_TIME_MODE)
#define MASK_Reset MASK_ANY_INSTANCE
#define MASK_Get (ST_INITIALIZATION_MODE | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_STEP_CANCELED \
                  | ST_EVENT_MODE | ST_CONTINUOUS_TIME_MODE | ST_TERMINATED | ST_ERROR)
#define MASK_Set (ST_INSTANTIATED | ST_INITIALIZATION_MODE | ST_STEP_COMPLETE | ST_EVENT_MODE \
                  | ST_CONTINUOUS_TIME_MODE)
#define MASK_FMUState MASK_ANY_INSTANCE
#define MASK_GetDirectionalDerivative MASK_Get
#define MASK_SetRealInputDerivatives (ST_INSTANTIATED | ST_INITIALIZATION_MODE | ST_STEP_COMPLETE)
#define MASK_GetRealOutputDerivatives (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_STEP_CANCELED \
                                       | ST_TERMINATED | ST_ERROR)
#define MASK_DoStep ST_STEP_COMPLETE
#define MASK_CancelStep ST_STEP_IN_PROGRESS
#define MASK_Status (ST_STEP_COMPLETE | ST_STEP_IN_PROGRESS | ST_STEP_FAILED | ST_TERMINATED)
#define MASK_EnterEventMode (ST_EVENT_MODE | ST_CONTINUOUS_TIME_MODE)
#define MASK_NewDiscreteStates ST_EVENT_MODE

/* The entry points that are one runtime operation under their FMI 2.0 name (fmu_entries.h). */
#define FMU_NAME(name2, name3) fmi2##name2
#define FMU_TYPE(name) fmi2##name
#include "fmu_entries.h"

#define DERIVATIVE_NAMES {"vUnknown_ref[]", "vKnown_ref[]", "dvKnown[]", "dvUnknown[]"}

/* The runtime's message, '%' doubled, to the environment's fmi2CallbackLogger. */
static void logger_adapter(void *env, const char *name, fmu_status status, const char *category,
                           const char *message)
{
    const fmi2CallbackFunctions *cb = (const fmi2CallbackFunctions *)env;
    char escaped[2048];
    if (cb == NULL || cb->logger == NULL) return;
    fmu_escape_percent(message, escaped, sizeof escaped);
    cb->logger(cb->componentEnvironment, name, (fmi2Status)status, category, escaped);
}

/* ------------------------------------------------------------------------------------------ */
/* Common functions                                                                           */
/* ------------------------------------------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    static const fmu_api FMI2_API = {
        FMU_API_FUNCTIONS, "fmi2LastSuccessfulTime", "FMUstate", "GUID",
        {"Real", "Integer", "Boolean", "Enumeration"}, FMU_STATE_NAMES("StepComplete", "StepFailed")
    };
    fmu_environment env;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL) return NULL;
    memset(&env, 0, sizeof env);
    env.api = &FMI2_API;
    env.interface = fmuType == fmi2ModelExchange ? FMU_MODEL_EXCHANGE : FMU_CO_SIMULATION;
    env.logger = logger_adapter;
    env.log_env = (void *)functions;
    env.allocate = functions->allocateMemory;
    env.release = functions->freeMemory;
    env.layer = functions;
    env.layer_size = sizeof(fmi2CallbackFunctions);
    env.layer_log_env = 1;
    if (functions->allocateMemory == NULL || functions->freeMemory == NULL) {
        fmu_log_without_instance(&env, instanceName, "fmi2Instantiate: the callback functions "
                                 "allocateMemory and freeMemory must not be NULL");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        fmu_log_without_instance(&env, instanceName, "fmi2Instantiate: fmuType = %d is neither "
                                 "fmi2ModelExchange nor fmi2CoSimulation", (int)fmuType);
        return NULL;
    }
    return (fmi2Component)fmu_instantiate("fmi2Instantiate", &env, instanceName, fmuGUID, loggingOn);
}

void fmi2FreeInstance(fmi2Component instance)
{
    fmu_instance *inst = (fmu_instance *)instance;
    if (inst == NULL) return;
    fmu_log(inst, FMU_OK, LOG_CALLS, "fmi2FreeInstance");
    fmu_free_instance(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component instance, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    BEGIN("fmi2SetupExperiment", MASK_SetupExperiment);
    return (fmi2Status)fmu_setup_experiment(inst, "fmi2SetupExperiment", toleranceDefined,
                                            tolerance, startTime, stopTimeDefined, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component instance)
{
    BEGIN("fmi2EnterInitializationMode", MASK_EnterInitializationMode);
    return (fmi2Status)fmu_enter_initialization(inst, "fmi2EnterInitializationMode");
}

/* ------------------------------------------------------------------------------------------ */
/* Getting and setting variable values                                                         */
/* ------------------------------------------------------------------------------------------ */

#define INTEGERS (FMU_TYPE_BIT(FMU_INTEGER) | FMU_TYPE_BIT(FMU_ENUMERATION))

fmi2Status fmi2GetReal(fmi2Component instance, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    BEGIN_EXCHANGE("fmi2GetReal", MASK_Get);
    return (fmi2Status)fmu_get_rows(inst, "fmi2GetReal", vr, nvr, value);
}

fmi2Status fmi2GetInteger(fmi2Component instance, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    BEGIN("fmi2GetInteger", MASK_Get);
    return (fmi2Status)fmu_get_values(inst, "fmi2GetInteger", INTEGERS, FMU_C_INT, vr, nvr, value, nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component instance, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    BEGIN("fmi2GetBoolean", MASK_Get);
    return (fmi2Status)fmu_get_values(inst, "fmi2GetBoolean", FMU_TYPE_BIT(FMU_BOOLEAN), FMU_C_INT,
                                      vr, nvr, value, nvr);
}

fmi2Status fmi2GetString(fmi2Component instance, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    BEGIN("fmi2GetString", MASK_Get);
    (void)value;
    return (fmi2Status)fmu_no_variables(inst, "fmi2GetString", "String", vr, nvr);
}

fmi2Status fmi2SetReal(fmi2Component instance, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    BEGIN_EXCHANGE("fmi2SetReal", MASK_Set);
    return (fmi2Status)fmu_set_rows(inst, "fmi2SetReal", vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component instance, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    BEGIN("fmi2SetInteger", MASK_Set);
    return (fmi2Status)fmu_set_values(inst, "fmi2SetInteger", INTEGERS, FMU_C_INT, vr, nvr, value, nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component instance, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    BEGIN("fmi2SetBoolean", MASK_Set);
    return (fmi2Status)fmu_set_values(inst, "fmi2SetBoolean", FMU_TYPE_BIT(FMU_BOOLEAN), FMU_C_INT,
                                      vr, nvr, value, nvr);
}

fmi2Status fmi2SetString(fmi2Component instance, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    BEGIN("fmi2SetString", MASK_Set);
    (void)value;
    return (fmi2Status)fmu_no_variables(inst, "fmi2SetString", "String", vr, nvr);
}

/* ------------------------------------------------------------------------------------------ */
/* FMU state                                                                                  */
/* ------------------------------------------------------------------------------------------ */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component instance, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    static const fmu_derivative_names names = DERIVATIVE_NAMES;
    BEGIN("fmi2GetDirectionalDerivative", MASK_GetDirectionalDerivative);
    return (fmi2Status)fmu_directional_derivative(inst, "fmi2GetDirectionalDerivative", &names,
                                                  vUnknown_ref, nUnknown, vKnown_ref, nKnown,
                                                  dvKnown, nKnown, dvUnknown, nUnknown);
}

/* ------------------------------------------------------------------------------------------ */
/* Model Exchange                                                                              */
/* ------------------------------------------------------------------------------------------ */

fmi2Status fmi2EnterEventMode(fmi2Component instance)
{
    BEGIN("fmi2EnterEventMode", MASK_EnterEventMode);
    return (fmi2Status)fmu_me_enter_event_mode(inst);
}

fmi2Status fmi2NewDiscreteStates(fmi2Component instance, fmi2EventInfo *fmi2eventInfo)
{
    fmu_status status;
    int changed = 0;
    BEGIN("fmi2NewDiscreteStates", MASK_NewDiscreteStates);
    if (fmi2eventInfo == NULL) return (fmi2Status)fmu_fail(inst, "fmi2NewDiscreteStates: argument fmi2eventInfo is NULL");
    status = fmu_me_update_discrete_states(inst, "fmi2NewDiscreteStates", &changed);
    fmi2eventInfo->newDiscreteStatesNeeded = fmi2False;
    fmi2eventInfo->terminateSimulation = fmi2False;
    fmi2eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    fmi2eventInfo->valuesOfContinuousStatesChanged = changed ? fmi2True : fmi2False;
    fmi2eventInfo->nextEventTimeDefined = fmi2False;
    fmi2eventInfo->nextEventTime = 0.0;
    return (fmi2Status)status;
}

/* ------------------------------------------------------------------------------------------ */
/* Co-Simulation                                                                               */
/* ------------------------------------------------------------------------------------------ */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component instance, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    BEGIN("fmi2SetRealInputDerivatives", MASK_SetRealInputDerivatives);
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)fmu_unsupported(inst, "fmi2SetRealInputDerivatives", "inputs are held "
                                       "constant over a communication step (canInterpolateInputs=\"false\")");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component instance, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    BEGIN("fmi2GetRealOutputDerivatives", MASK_GetRealOutputDerivatives);
    (void)vr;
    (void)order;
    (void)value;
    if (nvr == 0) return fmi2OK;
    return (fmi2Status)fmu_unsupported(inst, "fmi2GetRealOutputDerivatives",
                                       "maxOutputDerivativeOrder=\"0\"");
}

fmi2Status fmi2DoStep(fmi2Component instance, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    BEGIN_EXCHANGE("fmi2DoStep", MASK_DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)fmu_do_step_to(inst, "fmi2DoStep", currentCommunicationPoint,
                                      communicationStepSize, NULL);
}

fmi2Status fmi2CancelStep(fmi2Component instance)
{
    BEGIN("fmi2CancelStep", MASK_CancelStep);
    return fmi2OK;  /* unreachable: doStep is synchronous, StepInProgress never happens */
}

fmi2Status fmi2GetStatus(fmi2Component instance, const fmi2StatusKind s, fmi2Status *value)
{
    BEGIN("fmi2GetStatus", MASK_Status);
    if (value == NULL) return (fmi2Status)fmu_fail(inst, "fmi2GetStatus: argument value is NULL");
    fmu_log(inst, FMU_DISCARD, LOG_STATUS_WARNING, "fmi2GetStatus: no status of kind %d: doStep "
            "is synchronous (fmi2Pending never happens)", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component instance, const fmi2StatusKind s, fmi2Real *value)
{
    BEGIN("fmi2GetRealStatus", MASK_Status);
    if (value == NULL) return (fmi2Status)fmu_fail(inst, "fmi2GetRealStatus: argument value is NULL");
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->s.last_successful_time;
        return fmi2OK;
    }
    fmu_log(inst, FMU_DISCARD, LOG_STATUS_WARNING, "fmi2GetRealStatus: only "
            "fmi2LastSuccessfulTime is a Real status, not kind %d", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component instance, const fmi2StatusKind s, fmi2Integer *value)
{
    BEGIN("fmi2GetIntegerStatus", MASK_Status);
    if (value == NULL) return (fmi2Status)fmu_fail(inst, "fmi2GetIntegerStatus: argument value is NULL");
    fmu_log(inst, FMU_DISCARD, LOG_STATUS_WARNING, "fmi2GetIntegerStatus: no Integer status "
            "(kind %d)", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component instance, const fmi2StatusKind s, fmi2Boolean *value)
{
    BEGIN("fmi2GetBooleanStatus", MASK_Status);
    if (value == NULL) return (fmi2Status)fmu_fail(inst, "fmi2GetBooleanStatus: argument value is NULL");
    if (s == fmi2Terminated) {
        *value = fmi2False;  /* the FMU never asks the master to stop */
        return fmi2OK;
    }
    fmu_log(inst, FMU_DISCARD, LOG_STATUS_WARNING, "fmi2GetBooleanStatus: only fmi2Terminated "
            "is a Boolean status, not kind %d", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component instance, const fmi2StatusKind s, fmi2String *value)
{
    BEGIN("fmi2GetStringStatus", MASK_Status);
    if (value == NULL) return (fmi2Status)fmu_fail(inst, "fmi2GetStringStatus: argument value is NULL");
    fmu_log(inst, FMU_DISCARD, LOG_STATUS_WARNING, "fmi2GetStringStatus: no String status "
            "(kind %d): doStep is synchronous", (int)s);
    return fmi2Discard;
}
