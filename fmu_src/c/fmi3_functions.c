/*
 * fmi3_functions.c -- the FMI 3.0 entry points, Co-Simulation and Model Exchange, over the same
 * runtime as the FMI 2.0 ones.
 *
 * Supported: Co-Simulation without event mode, early return, intermediate update or clocks;
 * Model Exchange of a model with states (the switching points' modes held between state events,
 * fmu_runtime.c); fmi3Get/Set of Float64 (array and scalar variables, nValues checked against
 * the elements the value references name), Boolean and Int64 (Enumeration) variables; the
 * independent variable time readable with fmi3GetFloat64 (FMI 3.0, section 2.4.7.4); fmi3Get/
 * SetUInt64 on the structural parameter n (vr 0, fixed at build time: Configuration Mode accepts
 * only its built value); FMU state get/set/free/serialize/deserialize; directional (CasADi
 * forward mode) and adjoint (reverse mode) derivatives; logging categories.  Every other
 * function is present and returns fmi3Error with a message.
 *
 * Each function has the shape of fmi2_functions.c: check the instance, check the state against
 * the mask of states in which FMI 3.0 allows the call (else "illegal call sequence"), translate
 * the arguments for one operation of the runtime, return its status.  The runtime's messages
 * name FMI 3.0 functions and types (FMI3_API); the logger gets the plain text.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_fmi3.h"

/* FMI 3.0 states (sections 3.2 and 4.2: the Model Exchange and Co-Simulation state machines;
   an instance is in the states of its interface only, so one mask serves both where a
   function is common).  Step Mode is ST_STEP_COMPLETE, after a discarded step ST_STEP_FAILED. */
#define MASK_ANY (ST_INSTANTIATED | ST_CONFIGURATION_MODE | ST_INITIALIZATION_MODE \
                  | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_EVENT_MODE | ST_CONTINUOUS_TIME_MODE \
                  | ST_TERMINATED | ST_ERROR)
#define MASK_Reset MASK_ANY
#define MASK_SetDebugLogging MASK_ANY
#define MASK_EnterConfigurationMode ST_INSTANTIATED
#define MASK_ExitConfigurationMode ST_CONFIGURATION_MODE
#define MASK_EnterInitializationMode ST_INSTANTIATED
#define MASK_ExitInitializationMode ST_INITIALIZATION_MODE
#define MASK_Terminate (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_EVENT_MODE | ST_CONTINUOUS_TIME_MODE)
#define MASK_Get (ST_INITIALIZATION_MODE | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_EVENT_MODE \
                  | ST_CONTINUOUS_TIME_MODE | ST_TERMINATED | ST_ERROR)
#define MASK_GetStructural (MASK_Get | ST_INSTANTIATED | ST_CONFIGURATION_MODE)
#define MASK_Set (ST_INSTANTIATED | ST_INITIALIZATION_MODE | ST_STEP_COMPLETE | ST_EVENT_MODE \
                  | ST_CONTINUOUS_TIME_MODE)
#define MASK_SetStructural ST_CONFIGURATION_MODE
#define MASK_FMUState (ST_INSTANTIATED | ST_INITIALIZATION_MODE | ST_STEP_COMPLETE | ST_STEP_FAILED \
                       | ST_EVENT_MODE | ST_CONTINUOUS_TIME_MODE | ST_TERMINATED | ST_ERROR)
#define MASK_Derivative MASK_Get
#define MASK_DoStep ST_STEP_COMPLETE
#define MASK_EnterEventMode ST_CONTINUOUS_TIME_MODE
#define MASK_UpdateDiscreteStates ST_EVENT_MODE

/* The entry points that are one runtime operation under their FMI 3.0 name (fmu_entries.h). */
#define FMU_NAME(name2, name3) fmi3##name3
#define FMU_TYPE(name) fmi3##name
#include "fmu_entries.h"

static const fmu_derivative_names DERIVATIVE_NAMES = {"unknowns[]", "knowns[]", "seed[]", "sensitivity[]"};

/* What an FMI 3.0 instance keeps of its environment: the logger and its first argument. */
typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} fmu3_layer;

static void logger_adapter(void *env, const char *name, fmu_status status, const char *category,
                           const char *message)
{
    const fmu3_layer *layer = (const fmu3_layer *)env;
    (void)name;
    if (layer != NULL && layer->log != NULL) layer->log(layer->env, (fmi3Status)status, category, message);
}

/* A call the capability flags rule out, for any instance. */
#define UNSUPPORTED(function, reason) \
    fmu_instance *inst = (fmu_instance *)instance; \
    if (inst == NULL) return fmi3Error; \
    return (fmi3Status)fmu_unsupported(inst, function, reason)

#define NO_EVENT_MODE "this FMU has no event mode in Co-Simulation (hasEventMode=\"false\")"
#define NO_CLOCKS "this FMU has no clocks"

/* ------------------------------------------------------------------------------------------ */
/* Common functions                                                                           */
/* ------------------------------------------------------------------------------------------ */

const char *fmi3GetVersion(void) { return fmi3Version; }

static fmi3Instance instantiate(const char *function, fmu_interface interface,
                                fmi3String instanceName, fmi3String instantiationToken,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                fmi3LogMessageCallback logMessage)
{
    static const fmu_api FMI3_API = {
        FMU_API_FUNCTIONS, "lastSuccessfulTime", "FMUState", "instantiationToken",
        {"Float64", "Int64", "Boolean", "Enumeration"}, FMU_STATE_NAMES("StepMode", "StepMode after a discarded step")
    };
    fmu_environment env;
    fmu3_layer layer;
    layer.env = instanceEnvironment;
    layer.log = logMessage;
    memset(&env, 0, sizeof env);
    env.api = &FMI3_API;
    env.interface = interface;
    env.logger = logger_adapter;
    env.log_env = &layer;
    env.allocate = calloc;
    env.release = free;
    env.layer = &layer;
    env.layer_size = sizeof layer;
    env.layer_log_env = 1;
    env.work2 = FMU3_MODEL.adjoint_work;
    env.spans = FMU3_MODEL.spans;
    env.n_spans = FMU3_MODEL.n_spans;
    return (fmi3Instance)fmu_instantiate(function, &env, instanceName, instantiationToken, loggingOn);
}

static void log_refusal(fmi3InstanceEnvironment env, fmi3LogMessageCallback log, const char *message)
{
    if (log != NULL) log(env, fmi3Error, "logStatusError", message);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath; (void)visible;
    return instantiate("fmi3InstantiateModelExchange", FMU_MODEL_EXCHANGE, instanceName,
                       instantiationToken, loggingOn, instanceEnvironment, logMessage);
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
             "and Model Exchange FMU, not Scheduled Execution; use fmi3InstantiateCoSimulation or "
             "fmi3InstantiateModelExchange", FMU_MODEL.model_identifier);
    log_refusal(instanceEnvironment, logMessage, message);
    return NULL;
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
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)intermediateUpdate;
    (void)requiredIntermediateVariables;
    if (instanceName != NULL && instanceName[0] != '\0' && eventModeUsed) {
        log_refusal(instanceEnvironment, logMessage,
                    "fmi3InstantiateCoSimulation: eventModeUsed = true, but this FMU has no event "
                    "mode (hasEventMode=\"false\"); instantiate with eventModeUsed = false");
        return NULL;
    }
    if (instanceName != NULL && instanceName[0] != '\0' && nRequiredIntermediateVariables > 0) {
        log_refusal(instanceEnvironment, logMessage,
                    "fmi3InstantiateCoSimulation: requiredIntermediateVariables given, but this FMU "
                    "provides no intermediate update (providesIntermediateUpdate=\"false\")");
        return NULL;
    }
    return instantiate("fmi3InstantiateCoSimulation", FMU_CO_SIMULATION, instanceName,
                       instantiationToken, loggingOn, instanceEnvironment, logMessage);
}

void fmi3FreeInstance(fmi3Instance instance)
{
    fmu_instance *inst = (fmu_instance *)instance;
    if (inst == NULL) return;
    fmu_log(inst, FMU_OK, LOG_CALLS, "fmi3FreeInstance");
    fmu_free_instance(inst);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    static const char *const F = "fmi3EnterInitializationMode";
    BEGIN("fmi3EnterInitializationMode", MASK_EnterInitializationMode);
    if (fmu_setup_experiment(inst, F, toleranceDefined, tolerance, startTime, stopTimeDefined,
                             stopTime) != FMU_OK) {
        return fmi3Error;
    }
    return (fmi3Status)fmu_enter_initialization(inst, F);
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    BEGIN("fmi3EnterConfigurationMode", MASK_EnterConfigurationMode);
    inst->s.machine_state = ST_CONFIGURATION_MODE;
    return fmi3OK;
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    BEGIN("fmi3ExitConfigurationMode", MASK_ExitConfigurationMode);
    inst->s.machine_state = ST_INSTANTIATED;
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Getting and setting variable values                                                         */
/* ------------------------------------------------------------------------------------------ */

#define INT64S (FMU_TYPE_BIT(FMU_INTEGER) | FMU_TYPE_BIT(FMU_ENUMERATION))

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    BEGIN_EXCHANGE("fmi3GetFloat64", MASK_Get);
    return (fmi3Status)fmu_get_spans(inst, "fmi3GetFloat64", valueReferences, nValueReferences,
                                     values, nValues);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    BEGIN_EXCHANGE("fmi3SetFloat64", MASK_Set);
    return (fmi3Status)fmu_set_spans(inst, "fmi3SetFloat64", valueReferences, nValueReferences,
                                     values, nValues);
}

fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int64 values[], size_t nValues)
{
    BEGIN("fmi3GetInt64", MASK_Get);
    return (fmi3Status)fmu_get_values(inst, "fmi3GetInt64", INT64S, FMU_C_INT64, valueReferences,
                                      nValueReferences, values, nValues);
}

fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int64 values[], size_t nValues)
{
    BEGIN("fmi3SetInt64", MASK_Set);
    return (fmi3Status)fmu_set_values(inst, "fmi3SetInt64", INT64S, FMU_C_INT64, valueReferences,
                                      nValueReferences, values, nValues);
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues)
{
    BEGIN("fmi3GetBoolean", MASK_Get);
    return (fmi3Status)fmu_get_values(inst, "fmi3GetBoolean", FMU_TYPE_BIT(FMU_BOOLEAN), FMU_C_BOOL,
                                      valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues)
{
    BEGIN("fmi3SetBoolean", MASK_Set);
    return (fmi3Status)fmu_set_values(inst, "fmi3SetBoolean", FMU_TYPE_BIT(FMU_BOOLEAN), FMU_C_BOOL,
                                      valueReferences, nValueReferences, values, nValues);
}

/* The structural parameter n (vr 0): its built value, settable to that value only. */
static fmi3Status structural(fmu_instance *inst, const char *function,
                             const fmi3ValueReference vr[], size_t nvr, size_t nValues,
                             const void *values, int set)
{
    size_t i;
    if (nValues != nvr) {
        return (fmi3Status)fmu_fail(inst, "%s: nValues = %zu, but the value references name %zu "
                                    "elements (each array counts its elements, in row-major order)",
                                    function, nValues, nvr);
    }
    if (nvr == 0) return fmi3OK;
    if (vr == NULL) return (fmi3Status)fmu_fail(inst, "%s: argument valueReferences[] is NULL", function);
    if (values == NULL) return (fmi3Status)fmu_fail(inst, "%s: argument values[] is NULL", function);
    for (i = 0; i < nvr; i++) {
        if (FMU3_MODEL.n_joints == 0) {
            return (fmi3Status)fmu_fail(inst, "%s: unknown value reference %u: this FMU has no UInt64 "
                                        "variables", function, (unsigned)vr[i]);
        }
        if (vr[i] != 0) {
            return (fmi3Status)fmu_fail(inst, "%s: unknown value reference %u: the only UInt64 "
                                        "variable is the structural parameter n (vr 0)", function,
                                        (unsigned)vr[i]);
        }
        if (set && ((const fmi3UInt64 *)values)[i] != FMU3_MODEL.n_joints) {
            return (fmi3Status)fmu_fail(inst, "%s: n = %llu refused: this binary of %s is built for "
                                        "n = %llu joints; build the FMU for another arm instead",
                                        function, (unsigned long long)((const fmi3UInt64 *)values)[i],
                                        FMU_MODEL.model_identifier, FMU3_MODEL.n_joints);
        }
    }
    if (!set) {
        for (i = 0; i < nvr; i++) ((fmi3UInt64 *)(void *)values)[i] = FMU3_MODEL.n_joints;
    }
    return fmi3OK;
}

fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, fmi3UInt64 values[], size_t nValues)
{
    BEGIN("fmi3GetUInt64", MASK_GetStructural);
    return structural(inst, "fmi3GetUInt64", valueReferences, nValueReferences, nValues, values, 0);
}

fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const fmi3UInt64 values[], size_t nValues)
{
    BEGIN("fmi3SetUInt64", MASK_SetStructural);
    return structural(inst, "fmi3SetUInt64", valueReferences, nValueReferences, nValues, values, 1);
}

/* The other variable types: this FMU has none, so any value reference is unknown. */
#define GETTER(NAME, TYPE) \
    fmi3Status fmi3Get##NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, TYPE values[], size_t nValues) \
    { \
        BEGIN("fmi3Get" #NAME, MASK_Get); \
        (void)values; (void)nValues; \
        return (fmi3Status)fmu_no_variables(inst, "fmi3Get" #NAME, #NAME, valueReferences, nValueReferences); \
    }
#define SETTER(NAME, TYPE) \
    fmi3Status fmi3Set##NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, const TYPE values[], size_t nValues) \
    { \
        BEGIN("fmi3Set" #NAME, MASK_Set); \
        (void)values; (void)nValues; \
        return (fmi3Status)fmu_no_variables(inst, "fmi3Set" #NAME, #NAME, valueReferences, nValueReferences); \
    }

GETTER(Float32, fmi3Float32)
GETTER(Int8, fmi3Int8)
GETTER(UInt8, fmi3UInt8)
GETTER(Int16, fmi3Int16)
GETTER(UInt16, fmi3UInt16)
GETTER(Int32, fmi3Int32)
GETTER(UInt32, fmi3UInt32)
GETTER(String, fmi3String)
SETTER(Float32, fmi3Float32)
SETTER(Int8, fmi3Int8)
SETTER(UInt8, fmi3UInt8)
SETTER(Int16, fmi3Int16)
SETTER(UInt16, fmi3UInt16)
SETTER(Int32, fmi3Int32)
SETTER(UInt32, fmi3UInt32)
SETTER(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    BEGIN("fmi3GetBinary", MASK_Get);
    (void)valueSizes; (void)values; (void)nValues;
    return (fmi3Status)fmu_no_variables(inst, "fmi3GetBinary", "Binary", valueReferences, nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    BEGIN("fmi3SetBinary", MASK_Set);
    (void)valueSizes; (void)values; (void)nValues;
    return (fmi3Status)fmu_no_variables(inst, "fmi3SetBinary", "Binary", valueReferences, nValueReferences);
}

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

/* ------------------------------------------------------------------------------------------ */
/* Partial derivatives                                                                         */
/* ------------------------------------------------------------------------------------------ */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    BEGIN("fmi3GetDirectionalDerivative", MASK_Derivative);
    return (fmi3Status)fmu_directional_derivative(inst, "fmi3GetDirectionalDerivative",
                                                  &DERIVATIVE_NAMES, unknowns, nUnknowns, knowns,
                                                  nKnowns, seed, nSeed, sensitivity, nSensitivity);
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    BEGIN("fmi3GetAdjointDerivative", MASK_Derivative);
    return (fmi3Status)fmu_adjoint_derivative(inst, "fmi3GetAdjointDerivative", &DERIVATIVE_NAMES,
                                              FMU3_MODEL.adjoint, unknowns, nUnknowns, knowns,
                                              nKnowns, seed, nSeed, sensitivity, nSensitivity);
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
    BEGIN_EXCHANGE("fmi3DoStep", MASK_DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL
        || lastSuccessfulTime == NULL) {
        return (fmi3Status)fmu_fail(inst, "fmi3DoStep: argument %s is NULL",
                                    eventHandlingNeeded == NULL ? "eventHandlingNeeded"
                                    : terminateSimulation == NULL ? "terminateSimulation"
                                    : earlyReturn == NULL ? "earlyReturn" : "lastSuccessfulTime");
    }
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    return (fmi3Status)fmu_do_step_to(inst, "fmi3DoStep", currentCommunicationPoint,
                                      communicationStepSize, lastSuccessfulTime);
}

/* ------------------------------------------------------------------------------------------ */
/* Model Exchange (and Co-Simulation's event mode, which this FMU does not have)               */
/* ------------------------------------------------------------------------------------------ */

/* Model Exchange instances only: a Co-Simulation instance has no event mode. */
#define ME_ONLY(function) \
    if (((fmu_instance *)instance) != NULL && ((fmu_instance *)instance)->interface == FMU_CO_SIMULATION) { \
        UNSUPPORTED(function, NO_EVENT_MODE); \
    }

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    ME_ONLY("fmi3EnterEventMode");
    {
        BEGIN("fmi3EnterEventMode", MASK_EnterEventMode);
        return (fmi3Status)fmu_me_enter_event_mode(inst);
    }
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) { UNSUPPORTED("fmi3EnterStepMode", NO_EVENT_MODE); }

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    UNSUPPORTED("fmi3EvaluateDiscreteStates", "providesEvaluateDiscreteStates=\"false\"");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    ME_ONLY("fmi3UpdateDiscreteStates");
    {
        fmu_status status;
        int changed = 0;
        BEGIN("fmi3UpdateDiscreteStates", MASK_UpdateDiscreteStates);
        if (discreteStatesNeedUpdate == NULL || terminateSimulation == NULL
            || nominalsOfContinuousStatesChanged == NULL || valuesOfContinuousStatesChanged == NULL
            || nextEventTimeDefined == NULL || nextEventTime == NULL) {
            return (fmi3Status)fmu_fail(inst, "fmi3UpdateDiscreteStates: an output argument is NULL");
        }
        status = fmu_me_update_discrete_states(inst, "fmi3UpdateDiscreteStates", &changed);
        *discreteStatesNeedUpdate = fmi3False;
        *terminateSimulation = fmi3False;
        *nominalsOfContinuousStatesChanged = fmi3False;
        *valuesOfContinuousStatesChanged = changed ? fmi3True : fmi3False;
        *nextEventTimeDefined = fmi3False;
        *nextEventTime = 0.0;
        return (fmi3Status)status;
    }
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    BEGIN("fmi3GetNumberOfEventIndicators", MASK_ANY);
    if (nEventIndicators == NULL) {
        return (fmi3Status)fmu_fail(inst, "fmi3GetNumberOfEventIndicators: argument nEventIndicators is NULL");
    }
    *nEventIndicators = FMU_MODEL.n_z;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    BEGIN("fmi3GetNumberOfContinuousStates", MASK_ANY);
    if (nContinuousStates == NULL) {
        return (fmi3Status)fmu_fail(inst, "fmi3GetNumberOfContinuousStates: argument nContinuousStates is NULL");
    }
    *nContinuousStates = FMU_MODEL.n_x;
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Clocks and Scheduled Execution: not supported                                              */
/* ------------------------------------------------------------------------------------------ */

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
    UNSUPPORTED("fmi3ActivateModelPartition", "this FMU does not support Scheduled Execution");
}
