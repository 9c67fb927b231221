/*
 * fmu_entries.h -- the entry points that are one runtime operation under a version's name.
 *
 * Most FMI functions of FMI 2.0 and FMI 3.0 take the same arguments (up to the names of their
 * types) and do the same thing: check the instance and the state against the mask of states in
 * which the standard allows the call, then call one operation of the runtime with the
 * function's name (for its messages) and the arguments.  They are listed once here,
 *
 *   FMU_ENTRY(fmi2 name, fmi3 name, mask, operation, (parameters), (arguments))
 *   FMU_ENTRY_0(fmi2 name, fmi3 name, mask, operation)         (the instance only)
 *
 * and each entry-point layer (fmi2_functions.c, fmi3_functions.c) includes this file after
 * defining FMU_NAME(fmi2 name, fmi3 name) (its function's name), FMU_TYPE(name) (its type
 * fmi2<name> or fmi3<name>: Status, Boolean, Byte; the others are the same C types in both
 * versions: double, const char *, void *) and its MASK_<mask> of each mask named here.  The functions whose arguments
 * differ between the versions (instantiation, initialisation, getting and setting values, the
 * step, the derivatives, the event update, the status queries) are written in each layer.
 */

/* Every entry point's start: the instance, the state against the function's mask of allowed
   states (a refused call is logged and answers Error), the call logged when LOG_CALLS is on.  A
   macro, so the common case costs a test and no call. */
#define BEGIN(function, mask) \
    fmu_instance *inst = (fmu_instance *)instance; \
    if (inst == NULL) return (FMU_TYPE(Status))FMU_ERROR; \
    if (!(inst->s.machine_state & (mask))) return (FMU_TYPE(Status))fmu_refuse(inst, function); \
    fmu_log(inst, FMU_OK, LOG_CALLS, "%s", function)

/* The start of the exchange's entry points (get, set and step of Real values): the same checks,
   the call's trace left to the runtime, which logs it apart from its fast path. */
#define BEGIN_EXCHANGE(function, mask) \
    fmu_instance *inst = (fmu_instance *)instance; \
    if (inst == NULL) return (FMU_TYPE(Status))FMU_ERROR; \
    if (!(inst->s.machine_state & (mask))) return (FMU_TYPE(Status))fmu_refuse(inst, function)

#define FMU_UNPACK(...) __VA_ARGS__
#define FMU_STRING(name) FMU_STRING_(name)
#define FMU_STRING_(name) #name

/* The start of an API's fmu_api (fmu_runtime.h): its functions' names, from FMU_NAME. */
#define FMU_ACCESSORS(get2, set2, get3, set3) \
    FMU_STRING(FMU_NAME(get2, get3)) "/" FMU_STRING(FMU_NAME(set2, set3))
#define FMU_API_FUNCTIONS \
    FMU_STRING(FMU_NAME(DoStep, DoStep)), FMU_STRING(FMU_NAME(SetupExperiment, EnterInitializationMode)), \
    FMU_STRING(FMU_NAME(ExitInitializationMode, ExitInitializationMode)), FMU_STRING(FMU_NAME(Reset, Reset)), \
    FMU_STRING(FMU_NAME(SerializedFMUstateSize, SerializedFMUStateSize)), \
    FMU_STRING(FMU_NAME(GetFMUstate, GetFMUState)), \
    {FMU_ACCESSORS(GetReal, SetReal, GetFloat64, SetFloat64), FMU_ACCESSORS(GetInteger, SetInteger, GetInt64, SetInt64), \
     FMU_ACCESSORS(GetBoolean, SetBoolean, GetBoolean, SetBoolean), FMU_ACCESSORS(GetInteger, SetInteger, GetInt64, SetInt64)}
/* The names of the machine states (fmu_machine_state), the two that the versions call otherwise
   given: Step Complete and Step Failed of FMI 2.0 are Step Mode (after a discarded step) in 3.0. */
#define FMU_STATE_NAMES(step_complete, step_failed) \
    {"StartAndEnd", "Instantiated", "InitializationMode", step_complete, "StepInProgress", step_failed, \
     "StepCanceled", "Terminated", "Error", "Fatal", "ConfigurationMode", "EventMode", "ContinuousTimeMode"}

/* The Model Exchange calls are allowed in the same states in FMI 2.0 and 3.0 (FMI 2.0.x section
   3.2.3, FMI 3.0 section 3.2), but for the entry into Event Mode. */
#define MASK_EnterContinuousTimeMode ST_EVENT_MODE
#define MASK_CompletedIntegratorStep ST_CONTINUOUS_TIME_MODE
#define MASK_SetTime (ST_EVENT_MODE | ST_CONTINUOUS_TIME_MODE)
#define MASK_SetContinuousStates ST_CONTINUOUS_TIME_MODE
#define MASK_GetModelValues (ST_INITIALIZATION_MODE | ST_EVENT_MODE | ST_CONTINUOUS_TIME_MODE \
                             | ST_TERMINATED | ST_ERROR)
#define MASK_GetNominals (MASK_GetModelValues | ST_INSTANTIATED)

#define FMU_ENTRY(name2, name3, mask, operation, parameters, arguments) \
    FMU_TYPE(Status) FMU_NAME(name2, name3)(void *instance, FMU_UNPACK parameters) \
    { \
        BEGIN(FMU_STRING(FMU_NAME(name2, name3)), MASK_##mask); \
        return (FMU_TYPE(Status))operation(inst, FMU_STRING(FMU_NAME(name2, name3)), FMU_UNPACK arguments); \
    }

#define FMU_ENTRY_0(name2, name3, mask, operation) \
    FMU_TYPE(Status) FMU_NAME(name2, name3)(void *instance) \
    { \
        BEGIN(FMU_STRING(FMU_NAME(name2, name3)), MASK_##mask); \
        return (FMU_TYPE(Status))operation(inst, FMU_STRING(FMU_NAME(name2, name3))); \
    }

/* Debug logging, initialisation, terminate, reset */
FMU_ENTRY(SetDebugLogging, SetDebugLogging, SetDebugLogging, fmu_set_debug_logging,
          (FMU_TYPE(Boolean) loggingOn, size_t nCategories, const char *const categories[]),
          (loggingOn, nCategories, categories))
FMU_ENTRY_0(ExitInitializationMode, ExitInitializationMode, ExitInitializationMode,
            fmu_exit_initialization)
FMU_ENTRY_0(Terminate, Terminate, Terminate, fmu_terminate)
FMU_ENTRY_0(Reset, Reset, Reset, fmu_reset)

/* FMU state */
FMU_ENTRY(GetFMUstate, GetFMUState, FMUState, fmu_get_state, (void **state), (state))
FMU_ENTRY(SetFMUstate, SetFMUState, FMUState, fmu_set_state, (void *state), (state))
FMU_ENTRY(FreeFMUstate, FreeFMUState, FMUState, fmu_free_state, (void **state), (state))
FMU_ENTRY(SerializedFMUstateSize, SerializedFMUStateSize, FMUState, fmu_serialized_size,
          (void *state, size_t *size), (state, size))
FMU_ENTRY(SerializeFMUstate, SerializeFMUState, FMUState, fmu_serialize_state,
          (void *state, FMU_TYPE(Byte) serializedState[], size_t size),
          (state, (unsigned char *)serializedState, size))
FMU_ENTRY(DeSerializeFMUstate, DeserializeFMUState, FMUState, fmu_deserialize_state,
          (const FMU_TYPE(Byte) serializedState[], size_t size, void **state),
          ((const unsigned char *)serializedState, size, state))

/* Model Exchange */
FMU_ENTRY_0(EnterContinuousTimeMode, EnterContinuousTimeMode, EnterContinuousTimeMode,
            fmu_me_enter_continuous_time_mode)
FMU_ENTRY(CompletedIntegratorStep, CompletedIntegratorStep, CompletedIntegratorStep,
          fmu_me_completed_integrator_step,
          (FMU_TYPE(Boolean) noSetFMUStatePriorToCurrentPoint, FMU_TYPE(Boolean) *enterEventMode,
           FMU_TYPE(Boolean) *terminateSimulation),
          (noSetFMUStatePriorToCurrentPoint, enterEventMode, terminateSimulation,
           sizeof(FMU_TYPE(Boolean))))
FMU_ENTRY(SetTime, SetTime, SetTime, fmu_me_set_time, (double time), (time))
FMU_ENTRY(SetContinuousStates, SetContinuousStates, SetContinuousStates, fmu_me_set_states,
          (const double x[], size_t nx), (x, nx))
FMU_ENTRY(GetDerivatives, GetContinuousStateDerivatives, GetModelValues, fmu_me_get_derivatives,
          (double derivatives[], size_t nx), (derivatives, nx))
FMU_ENTRY(GetEventIndicators, GetEventIndicators, GetModelValues, fmu_me_get_event_indicators,
          (double eventIndicators[], size_t ni), (eventIndicators, ni))
FMU_ENTRY(GetContinuousStates, GetContinuousStates, GetModelValues, fmu_me_get_states,
          (double x[], size_t nx), (x, nx))
FMU_ENTRY(GetNominalsOfContinuousStates, GetNominalsOfContinuousStates, GetNominals,
          fmu_me_get_nominals, (double x_nominal[], size_t nx), (x_nominal, nx))
