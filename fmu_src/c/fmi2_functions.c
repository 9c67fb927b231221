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
#define MASK_FMUstate MASK_ANY_INSTANCE
#define MASK_GetDirectionalDerivative MASK_Get
#define MASK_SetRealInputDerivatives (ST_INSTANTIATED | ST_INITIALIZATION_MODE | ST_STEP_COMPLETE)
#define MASK_GetRealOutputDerivatives (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_STEP_CANCELED \
                                       | ST_TERMINATED | ST_ERROR)
#define MASK_DoStep ST_STEP_COMPLETE
#define MASK_CancelStep ST_STEP_IN_PROGRESS
#define MASK_Status (ST_STEP_COMPLETE | ST_STEP_IN_PROGRESS | ST_STEP_FAILED | ST_TERMINATED)
#define MASK_EnterEventMode (ST_EVENT_MODE | ST_CONTINUOUS_TIME_MODE)
#define MASK_NewDiscreteStates ST_EVENT_MODE
#define MASK_EnterContinuousTimeMode ST_EVENT_MODE
#define MASK_CompletedIntegratorStep ST_CONTINUOUS_TIME_MODE
#define MASK_SetTime (ST_EVENT_MODE | ST_CONTINUOUS_TIME_MODE)
#define MASK_SetContinuousStates ST_CONTINUOUS_TIME_MODE
#define MASK_GetModelValues (ST_INITIALIZATION_MODE | ST_EVENT_MODE | ST_CONTINUOUS_TIME_MODE \
                             | ST_TERMINATED | ST_ERROR)

static const fmu_api FMI2_API = {
    "fmi2DoStep", "fmi2LastSuccessfulTime", "fmi2SetupExperiment", "fmi2ExitInitializationMode",
    "fmi2Reset", "fmi2SerializedFMUstateSize", "fmi2GetFMUstate", "FMUstate", "GUID",
    {"Real", "Integer", "Boolean", "Enumeration"},
    {"fmi2GetReal/fmi2SetReal", "fmi2GetInteger/fmi2SetInteger", "fmi2GetBoolean/fmi2SetBoolean",
     "fmi2GetInteger/fmi2SetInteger"},
    {"StartAndEnd", "Instantiated", "InitializationMode", "StepComplete", "StepInProgress",
     "StepFailed", "StepCanceled", "Terminated", "Error", "Fatal", "ConfigurationMode", "EventMode",
     "ContinuousTimeMode"}
};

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

/* Every entry point's start: the instance, the state against the function's mask of allowed
   states (a refused call is logged and answers fmi2Error), the call logged when LOG_CALLS is on.
   A macro, so the common case costs a test and no call. */
#define BEGIN(function, mask) \
    fmu_instance *inst = (fmu_instance *)c; \
    if (inst == NULL) return fmi2Error; \
    if (!(inst->s.machine_state & (mask))) return (fmi2Status)fmu_refuse(inst, function); \
    fmu_log(inst, FMU_OK, LOG_CALLS, "%s", function)

/* The start of the exchange's entry points (get, set and step of Real values): the same checks,
   the call's trace left to the runtime, which logs it apart from its fast path. */
#define BEGIN_EXCHANGE(function, mask) \
    fmu_instance *inst = (fmu_instance *)c; \
    if (inst == NULL) return fmi2Error; \
    if (!(inst->s.machine_state & (mask))) return (fmi2Status)fmu_refuse(inst, function)

/* ------------------------------------------------------------------------------------------ */
/* Common functions                                                                           */
/* ------------------------------------------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    BEGIN("fmi2SetDebugLogging", MASK_SetDebugLogging);
    return (fmi2Status)fmu_set_debug_logging(inst, "fmi2SetDebugLogging", loggingOn, nCategories,
                                             categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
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

void fmi2FreeInstance(fmi2Component c)
{
    fmu_instance *inst = (fmu_instance *)c;
    if (inst == NULL) return;
    fmu_log(inst, FMU_OK, LOG_CALLS, "fmi2FreeInstance");
    fmu_free_instance(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    BEGIN("fmi2SetupExperiment", MASK_SetupExperiment);
    return (fmi2Status)fmu_setup_experiment(inst, "fmi2SetupExperiment", toleranceDefined,
                                            tolerance, startTime, stopTimeDefined, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    BEGIN("fmi2EnterInitializationMode", MASK_EnterInitializationMode);
    return (fmi2Status)fmu_enter_initialization(inst, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    BEGIN("fmi2ExitInitializationMode", MASK_ExitInitializationMode);
    return (fmi2Status)fmu_exit_initialization(inst, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    BEGIN("fmi2Terminate", MASK_Terminate);
    return (fmi2Status)fmu_terminate(inst);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    BEGIN("fmi2Reset", MASK_Reset);
    return (fmi2Status)fmu_reset(inst);
}

/* ------------------------------------------------------------------------------------------ */
/* Getting and setting variable values                                                         */
/* ------------------------------------------------------------------------------------------ */

#define INTEGERS (FMU_TYPE_BIT(FMU_INTEGER) | FMU_TYPE_BIT(FMU_ENUMERATION))

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    BEGIN_EXCHANGE("fmi2GetReal", MASK_Get);
    return (fmi2Status)fmu_get_rows(inst, "fmi2GetReal", vr, nvr, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    BEGIN("fmi2GetInteger", MASK_Get);
    return (fmi2Status)fmu_get_values(inst, "fmi2GetInteger", INTEGERS, FMU_C_INT, vr, nvr, value, nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    BEGIN("fmi2GetBoolean", MASK_Get);
    return (fmi2Status)fmu_get_values(inst, "fmi2GetBoolean", FMU_TYPE_BIT(FMU_BOOLEAN), FMU_C_INT,
                                      vr, nvr, value, nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    BEGIN("fmi2GetString", MASK_Get);
    (void)value;
    return (fmi2Status)fmu_no_variables(inst, "fmi2GetString", "String", vr, nvr);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    BEGIN_EXCHANGE("fmi2SetReal", MASK_Set);
    return (fmi2Status)fmu_set_rows(inst, "fmi2SetReal", vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    BEGIN("fmi2SetInteger", MASK_Set);
    return (fmi2Status)fmu_set_values(inst, "fmi2SetInteger", INTEGERS, FMU_C_INT, vr, nvr, value, nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    BEGIN("fmi2SetBoolean", MASK_Set);
    return (fmi2Status)fmu_set_values(inst, "fmi2SetBoolean", FMU_TYPE_BIT(FMU_BOOLEAN), FMU_C_INT,
                                      vr, nvr, value, nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    BEGIN("fmi2SetString", MASK_Set);
    (void)value;
    return (fmi2Status)fmu_no_variables(inst, "fmi2SetString", "String", vr, nvr);
}

/* ------------------------------------------------------------------------------------------ */
/* FMU state                                                                                  */
/* ------------------------------------------------------------------------------------------ */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2GetFMUstate", MASK_FMUstate);
    return (fmi2Status)fmu_get_state(inst, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    BEGIN("fmi2SetFMUstate", MASK_FMUstate);
    return (fmi2Status)fmu_set_state(inst, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2FreeFMUstate", MASK_FMUstate);
    return (fmi2Status)fmu_free_state(inst, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    BEGIN("fmi2SerializedFMUstateSize", MASK_FMUstate);
    return (fmi2Status)fmu_serialized_size(inst, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    BEGIN("fmi2SerializeFMUstate", MASK_FMUstate);
    return (fmi2Status)fmu_serialize_state(inst, "fmi2SerializeFMUstate", FMUstate,
                                           (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2DeSerializeFMUstate", MASK_FMUstate);
    return (fmi2Status)fmu_deserialize_state(inst, "fmi2DeSerializeFMUstate",
                                             (const unsigned char *)serializedState, size, FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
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

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    BEGIN("fmi2EnterEventMode", MASK_EnterEventMode);
    return (fmi2Status)fmu_me_enter_event_mode(inst);
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *fmi2eventInfo)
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

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    BEGIN("fmi2EnterContinuousTimeMode", MASK_EnterContinuousTimeMode);
    return (fmi2Status)fmu_me_enter_continuous_time_mode(inst);
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    BEGIN("fmi2CompletedIntegratorStep", MASK_CompletedIntegratorStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (enterEventMode == NULL || terminateSimulation == NULL) {
        return (fmi2Status)fmu_fail(inst, "fmi2CompletedIntegratorStep: argument %s is NULL",
                                    enterEventMode == NULL ? "enterEventMode" : "terminateSimulation");
    }
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return (fmi2Status)fmu_me_completed_integrator_step(inst, "fmi2CompletedIntegratorStep");
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    BEGIN("fmi2SetTime", MASK_SetTime);
    return (fmi2Status)fmu_me_set_time(inst, "fmi2SetTime", time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    BEGIN("fmi2SetContinuousStates", MASK_SetContinuousStates);
    return (fmi2Status)fmu_me_set_states(inst, "fmi2SetContinuousStates", x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    BEGIN("fmi2GetDerivatives", MASK_GetModelValues);
    return (fmi2Status)fmu_me_get_derivatives(inst, "fmi2GetDerivatives", derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    BEGIN("fmi2GetEventIndicators", MASK_GetModelValues);
    return (fmi2Status)fmu_me_get_event_indicators(inst, "fmi2GetEventIndicators", eventIndicators, ni);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    BEGIN("fmi2GetContinuousStates", MASK_GetModelValues);
    return (fmi2Status)fmu_me_get_states(inst, "fmi2GetContinuousStates", x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    BEGIN("fmi2GetNominalsOfContinuousStates", MASK_GetModelValues | ST_INSTANTIATED);
    return (fmi2Status)fmu_me_get_nominals(inst, "fmi2GetNominalsOfContinuousStates", x_nominal, nx);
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
    return (fmi2Status)fmu_unsupported(inst, "fmi2SetRealInputDerivatives", "inputs are held "
                                       "constant over a communication step (canInterpolateInputs=\"false\")");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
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

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    BEGIN_EXCHANGE("fmi2DoStep", MASK_DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)fmu_do_step_to(inst, "fmi2DoStep", currentCommunicationPoint,
                                      communicationStepSize, NULL);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    BEGIN("fmi2CancelStep", MASK_CancelStep);
    return fmi2OK;  /* unreachable: doStep is synchronous, StepInProgress never happens */
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    BEGIN("fmi2GetStatus", MASK_Status);
    if (value == NULL) return (fmi2Status)fmu_fail(inst, "fmi2GetStatus: argument value is NULL");
    fmu_log(inst, FMU_DISCARD, LOG_STATUS_WARNING, "fmi2GetStatus: no status of kind %d: doStep "
            "is synchronous (fmi2Pending never happens)", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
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

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    BEGIN("fmi2GetIntegerStatus", MASK_Status);
    if (value == NULL) return (fmi2Status)fmu_fail(inst, "fmi2GetIntegerStatus: argument value is NULL");
    fmu_log(inst, FMU_DISCARD, LOG_STATUS_WARNING, "fmi2GetIntegerStatus: no Integer status "
            "(kind %d)", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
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

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    BEGIN("fmi2GetStringStatus", MASK_Status);
    if (value == NULL) return (fmi2Status)fmu_fail(inst, "fmi2GetStringStatus: argument value is NULL");
    fmu_log(inst, FMU_DISCARD, LOG_STATUS_WARNING, "fmi2GetStringStatus: no String status "
            "(kind %d): doStep is synchronous", (int)s);
    return fmi2Discard;
}
