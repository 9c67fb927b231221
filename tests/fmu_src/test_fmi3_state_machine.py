"""The FMI 3.0 state machine of the Co-Simulation FMUs: every (state, call) pair that FMI 3.0
forbids is refused with fmi3Error and "illegal call sequence"; the allowed ones are carried out.
The functions of what the FMU does not support (event mode, clocks, Scheduled Execution, ...)
refuse with fmi3Error and say why; the Model Exchange functions are not part of a Co-Simulation
instance's state machine (an illegal call sequence)."""

from __future__ import annotations

from ctypes import POINTER, byref, c_bool, c_double, c_int, c_size_t, c_uint32, c_uint64, c_void_p

import pytest

from fmi3_harness import DISCARD, ERROR, OK, Slave3, built, doubles, unzipped, vrs

STATES = ("Instantiated", "ConfigurationMode", "InitializationMode", "StepMode", "StepDiscarded",
          "Terminated", "Error")
ANY = set(STATES)
GET = {"InitializationMode", "StepMode", "StepDiscarded", "Terminated", "Error"}


@pytest.fixture(scope="module")
def plant_dir(tmp_path_factory):
    return unzipped(tmp_path_factory, built(tmp_path_factory, "ManipulatorPlant"))


def in_state(plant_dir, state: str) -> Slave3:
    s = Slave3(plant_dir)
    if state == "ConfigurationMode":
        assert s("EnterConfigurationMode") == OK
    elif state != "Instantiated":
        assert s.enter_init(0.0, 1.0) == OK
        if state != "InitializationMode":
            assert s("ExitInitializationMode") == OK
        if state == "StepDiscarded":
            s.set(tau=[1e300, 1e300, 1e300])
            assert s.step(0.0, 1e-2)[0] == DISCARD, s.messages
        elif state == "Terminated":
            assert s("Terminate") == OK
        elif state == "Error":
            assert s("ExitInitializationMode") == ERROR  # illegal in StepMode
    return s


def _get(s):
    out = (c_double * 3)()
    return s("GetFloat64", vrs([s.vr["q"]]), c_size_t(1), out, c_size_t(3))


def _set(s):
    return s("SetFloat64", vrs([s.vr["tau"]]), c_size_t(1), doubles([0.1, 0.2, 0.3]), c_size_t(3))


def _get_n(s):
    out = (c_uint64 * 1)()
    return s("GetUInt64", vrs([0]), c_size_t(1), out, c_size_t(1))


def _set_n(s):
    return s("SetUInt64", vrs([0]), c_size_t(1), (c_uint64 * 1)(3), c_size_t(1))


def _state(s):
    st = c_void_p()
    return s("GetFMUState", byref(st))


def _step(s):
    return s.step(0.0, 1e-3)[0]


def _dd(fn):
    def call(s):
        out = (c_double * 6)()
        return s(fn, vrs([s.vr["der(x)"]]), c_size_t(1), vrs([s.vr["tau"]]), c_size_t(1),
                 doubles([1.0, 0.0, 0.0]) if fn == "GetDirectionalDerivative" else doubles([1.0] * 6),
                 c_size_t(3 if fn == "GetDirectionalDerivative" else 6), out,
                 c_size_t(6 if fn == "GetDirectionalDerivative" else 3))
    return call


#: call name -> (how to make it, the states FMI 3.0 allows it in)
CALLS = {
    "SetDebugLogging": (lambda s: s("SetDebugLogging", c_bool(True), c_size_t(0), None), ANY),
    "EnterConfigurationMode": (lambda s: s("EnterConfigurationMode"), {"Instantiated"}),
    "ExitConfigurationMode": (lambda s: s("ExitConfigurationMode"), {"ConfigurationMode"}),
    "EnterInitializationMode": (lambda s: s.enter_init(), {"Instantiated"}),
    "ExitInitializationMode": (lambda s: s("ExitInitializationMode"), {"InitializationMode"}),
    "Terminate": (lambda s: s("Terminate"), {"StepMode", "StepDiscarded"}),
    "Reset": (lambda s: s("Reset"), ANY),
    "GetFloat64": (_get, GET),
    "SetFloat64": (_set, {"Instantiated", "InitializationMode", "StepMode"}),
    "GetUInt64": (_get_n, ANY),
    "SetUInt64": (_set_n, {"ConfigurationMode"}),
    "GetFMUState": (_state, ANY - {"ConfigurationMode"}),
    "DoStep": (_step, {"StepMode"}),
    "GetDirectionalDerivative": (_dd("GetDirectionalDerivative"), GET),
    "GetAdjointDerivative": (_dd("GetAdjointDerivative"), GET),
}


@pytest.mark.parametrize("state", STATES)
def test_every_state_call_pair(plant_dir, state):
    refused, carried = [], []
    for name, (call, allowed) in CALLS.items():
        s = in_state(plant_dir, state)
        n_before = len(s.messages)
        status = call(s)
        new = [m[2] for m in s.messages[n_before:] if m[0] == ERROR]
        illegal = any("illegal call sequence" in m and f"fmi3{name}" in m for m in new)
        if state in allowed:
            if illegal or status != OK:
                carried.append((name, status, new))
        elif not (status == ERROR and illegal):
            refused.append((name, status, new))
        s.free()
    assert refused == [], f"allowed in {state} but FMI 3.0 forbids: {refused}"
    assert carried == [], f"refused in {state} but FMI 3.0 allows: {carried}"


def test_error_state_allows_only_getters_reset_state_free(plant_dir):
    s = in_state(plant_dir, "Error")
    assert _step(s) == ERROR and "state Error" in s.last_error()
    assert _get(s) == OK
    assert s("Reset") == OK
    s.initialize()
    assert _step(s) == OK
    s.free()


def test_discarded_step_reports_last_successful_time(plant_dir):
    s = in_state(plant_dir, "StepMode")
    assert s.step(0.0, 1e-3) == (OK, 1e-3)
    s.set(tau=[1e300, 1e300, 1e300])
    status, last = s.step(1e-3, 1e-2)
    assert status == DISCARD and last == 1e-3
    assert "non-finite" in s.messages[-1][2]
    assert s.step(1e-3, 1e-3)[0] == ERROR  # no step after a discarded one
    s.free()


#: The Model Exchange functions: not part of a Co-Simulation instance's state machine.
MODEL_EXCHANGE_ONLY = {
    "EnterContinuousTimeMode": (), "SetTime": (c_double(0.0),),
    "GetContinuousStates": ((c_double * 6)(), c_size_t(6)),
    "GetContinuousStateDerivatives": ((c_double * 6)(), c_size_t(6)),
    "SetContinuousStates": ((c_double * 6)(), c_size_t(6)),
    "GetNominalsOfContinuousStates": ((c_double * 6)(), c_size_t(6)),
    "GetEventIndicators": ((c_double * 1)(), c_size_t(0)),
    "CompletedIntegratorStep": (c_bool(True), byref(c_bool()), byref(c_bool())),
}

UNSUPPORTED = {
    "EnterEventMode": (), "EnterStepMode": (), "EvaluateDiscreteStates": (),
    "UpdateDiscreteStates": tuple(byref(x) for x in (c_bool(), c_bool(), c_bool(), c_bool(), c_bool(), c_double())),
    "GetClock": (vrs([1]), c_size_t(1), (c_bool * 1)()),
    "SetClock": (vrs([1]), c_size_t(1), (c_bool * 1)()),
    "GetIntervalDecimal": (vrs([1]), c_size_t(1), (c_double * 1)(), (c_int * 1)()),
    "GetIntervalFraction": (vrs([1]), c_size_t(1), (c_uint64 * 1)(), (c_uint64 * 1)(), (c_int * 1)()),
    "GetShiftDecimal": (vrs([1]), c_size_t(1), (c_double * 1)()),
    "GetShiftFraction": (vrs([1]), c_size_t(1), (c_uint64 * 1)(), (c_uint64 * 1)()),
    "SetIntervalDecimal": (vrs([1]), c_size_t(1), (c_double * 1)()),
    "SetIntervalFraction": (vrs([1]), c_size_t(1), (c_uint64 * 1)(), (c_uint64 * 1)()),
    "SetShiftDecimal": (vrs([1]), c_size_t(1), (c_double * 1)()),
    "SetShiftFraction": (vrs([1]), c_size_t(1), (c_uint64 * 1)(), (c_uint64 * 1)()),
    "ActivateModelPartition": (c_uint32(1), c_double(0.0)),
    "GetOutputDerivatives": (vrs([1]), c_size_t(1), (c_int * 1)(1), (c_double * 3)(), c_size_t(3)),
    "GetNumberOfVariableDependencies": (c_uint32(1), byref(c_size_t())),
    "GetVariableDependencies": (c_uint32(1), None, None, None, None, c_size_t(0)),
}


@pytest.mark.parametrize("name", sorted(UNSUPPORTED))
def test_unsupported_functions_refuse_with_a_reason(plant_dir, name):
    s = in_state(plant_dir, "StepMode")
    assert s(name, *UNSUPPORTED[name]) == ERROR
    assert s.last_error().startswith(f"fmi3{name}: not supported: ")
    s.free()


@pytest.mark.parametrize("name", sorted(MODEL_EXCHANGE_ONLY))
def test_model_exchange_functions_are_illegal_in_co_simulation(plant_dir, name):
    s = in_state(plant_dir, "StepMode")
    assert s(name, *MODEL_EXCHANGE_ONLY[name]) == ERROR
    assert s.last_error() == f"fmi3{name}: illegal call sequence: the call is not allowed in state StepMode"
    s.free()


def test_the_counts_are_answered_in_every_interface(plant_dir):
    """fmi3GetNumberOfContinuousStates / ...EventIndicators describe the model, not the interface
    (as modelDescription.xml does): a Co-Simulation instance answers them too."""
    s = in_state(plant_dir, "StepMode")
    n = c_size_t()
    assert s("GetNumberOfContinuousStates", byref(n)) == OK and n.value == 6
    assert s("GetNumberOfEventIndicators", byref(n)) == OK and n.value == 3
    s.free()


def test_other_instantiations_refused(plant_dir):
    s = Slave3(plant_dir, instantiate=False)
    f = s.dll.fmi3InstantiateScheduledExecution
    f.restype = c_void_p
    assert f(b"x", s.token.encode(), b"", c_bool(False), c_bool(False), None, s._log, None, None, None) is None
    assert s.last_error().startswith("fmi3InstantiateScheduledExecution: ") and "Scheduled Execution" in s.last_error()
    ev = Slave3(plant_dir, event_mode=True)
    assert ev.c is None and "eventModeUsed" in ev.last_error()
    bad = Slave3(plant_dir, token="{00000000-0000-0000-0000-000000000000}")
    assert bad.c is None and "instantiationToken mismatch" in bad.last_error()
    f = s.dll.fmi3InstantiateCoSimulation
    f.restype = c_void_p
    assert f(b"x", s.token.encode(), b"", False, False, False, False, (c_uint32 * 1)(13), c_size_t(1),
             None, s._log, None) is None
    assert "intermediate update" in s.last_error()
    assert f(b"", s.token.encode(), b"", False, False, False, False, None, c_size_t(0), None, s._log,
             None) is None
    assert "non-empty" in s.last_error()
