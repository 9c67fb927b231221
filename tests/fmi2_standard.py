"""Facts from the FMI 2.0 standard the tests check binaries against, written from the standard
(not from this project's runtime), in one place."""

#: FMI 2.0.x common functions (section 2.1) and Co-Simulation functions (section 4.2).
FMI2_CS_FUNCTIONS = frozenset({
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2GetInteger",
    "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
    "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus",
    "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus",
})
assert len(FMI2_CS_FUNCTIONS) == 34

#: FMI 2.0.x Model Exchange functions (section 3.2).
FMI2_ME_FUNCTIONS = frozenset({
    "fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetDerivatives",
    "fmi2GetEventIndicators", "fmi2GetContinuousStates", "fmi2GetNominalsOfContinuousStates",
})
assert len(FMI2_ME_FUNCTIONS) == 10

#: Every function of an FMU that offers both interfaces (the common ones once): 44.
FMI2_FUNCTIONS = FMI2_CS_FUNCTIONS | FMI2_ME_FUNCTIONS
