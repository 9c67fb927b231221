"""Every bad input the runtime refuses, for every API (FMI 2.0 and 3.0, Co-Simulation and Model
Exchange): an error status and a message naming it, the instance in the Error state, nothing
changed."""

from __future__ import annotations

import math
from ctypes import c_double, c_int, c_size_t, c_void_p

import numpy as np
import pytest

from harness import DISCARD, ERROR, OK, Instance, status, uints


@pytest.fixture
def slave(make):
    return make(name="toy-under-test")


@pytest.fixture
def running(slave):
    slave.initialize()
    return slave


def test_illegal_call_sequence_logs_instance_name(slave):
    assert status(slave.get, "pos") == ERROR  # no read before initialisation
    name, stat, category, text = slave.messages[-1]
    assert name == "toy-under-test"
    assert stat == ERROR and category == "logStatusError"
    assert text.startswith(slave.f("GetReal")) and "illegal call sequence" in text and "Instantiated" in text


@pytest.mark.parametrize("call", ["ExitInitializationMode", "Terminate"])
def test_illegal_calls_in_instantiated_state(slave, call):
    assert slave(call) == ERROR
    assert "illegal call sequence" in slave.last_error()


def test_error_state_allows_only_getters_reset_and_free(running):
    assert running.set_status({"c": math.nan}) == ERROR
    assert running.enter_init() == ERROR  # now in Error: only getters, reset, free, set state
    assert "illegal call sequence" in running.last_error() and "Error" in running.last_error()
    assert status(running.get, "u") == OK
    assert running.reset() == OK
    running.initialize()
    assert running.step(0.0, 1e-3) == OK


def test_null_component(slave):
    for name, args in [("Terminate", ()), ("Reset", ()), ("ExitInitializationMode", ())]:
        assert slave.fn(name)(None, *args) == ERROR


@pytest.mark.parametrize("which", ["vr", "values"])
def test_null_arrays_with_nvr_positive(running, which):
    vr = None if which == "vr" else uints([0])
    val = None if which == "values" else (c_double * 1)()
    args = (vr, c_size_t(1), val) + ((c_size_t(1),) if running.version == 3 else ())
    assert running("GetReal", *args) == ERROR
    name = {("vr", 2): "vr[]", ("values", 2): "value[]", ("vr", 3): "valueReferences[]",
            ("values", 3): "values[]"}[(which, running.version)]
    assert f"argument {name} is NULL" in running.last_error()


def test_null_arrays_with_nvr_zero_are_fine(running):
    tail = (c_size_t(0),) if running.version == 3 else ()
    assert running("GetReal", None, c_size_t(0), None, *tail) == OK
    assert running("SetReal", None, c_size_t(0), None, *tail) == OK


@pytest.mark.parametrize("call", ["GetReal", "SetReal"])
def test_unknown_value_reference(running, call):
    tail = (c_size_t(1),) if running.version == 3 else ()
    assert running(call, uints([999]), c_size_t(1), (c_double * 1)(1.0), *tail) == ERROR
    assert "unknown value reference 999" in running.last_error()


@pytest.mark.parametrize("call", ["GetInteger", "GetBoolean", "SetInteger", "SetBoolean"])
def test_a_real_is_not_read_as_another_type(running, call):
    vr = running.element("k").vr
    tail = (c_size_t(1),) if running.version == 3 else ()
    assert running(call, uints([vr]), c_size_t(1), (c_int * 2)(), *tail) == ERROR
    msg = running.last_error()
    assert f"unknown value reference {vr}" in msg
    assert ("variable k" in msg) or ("no Boolean variables" in msg)


@pytest.mark.parametrize("name, what", [("pos", "an output"), ("energy", "an output"),
                                        ("x[1]", "a state"), ("der(x[2])", "a state derivative")])
def test_computed_variables_cannot_be_set(running, name, what):
    assert running.set_status({name: 0.0}) == ERROR
    # FMI 3.0 writes the whole array: its first element is the one refused
    named = name if running.version == 2 else name.split("[")[0]
    assert f"variable {named}" in running.last_error() and what in running.last_error()


def test_fixed_parameter_not_settable_after_initialisation(running):
    assert running.set_status({"k": 5.0}) == ERROR
    msg = running.last_error()
    assert "k" in msg and "fixed parameter" in msg and running.f("ExitInitializationMode") in msg


def test_fixed_parameter_settable_in_initialization_mode(slave):
    slave.setup(0.0)
    slave.enter_init()
    slave.set(k=9.0, x1_0=2.0)
    # before exit, the states follow the parameters: x = x0(p)
    assert slave.get("x[1]", "energy").tolist() == [2.0, 0.5 * 9.0 * 4.0]
    slave.exit_init()
    assert slave.get("k")[0] == 9.0


def test_tunable_parameter_settable_between_steps(running):
    assert running.step(0.0, 1e-3) == OK
    if running.interface == "me":
        assert running.set_status({"c": 2.0}) == ERROR  # Continuous-Time Mode: inputs only
        assert "only inputs can be set" in running.last_error()
        running.reset()
        running.initialize()
        assert running("EnterEventMode") == OK
    running.set(c=2.0, max_internal_step=5e-4)
    assert running.get("c", "max_internal_step").tolist() == [2.0, 5e-4]


@pytest.mark.parametrize(
    "name, value, range_text",
    [("k", 0.0, "> 0"), ("k", -1.0, "> 0"), ("c", 10.5, "in [0, 10]"), ("c", -0.1, "in [0, 10]"),
     ("epsilon", -1e-9, ">= 0"), ("max_internal_step", 0.0, "> 0"),
     ("max_internal_step", -1e-3, "> 0")],
)
def test_parameter_out_of_range_refused(slave, name, value, range_text):
    assert slave.set_status({name: value}) == ERROR
    msg = slave.last_error()
    assert f"variable {name}" in msg and repr(value).rstrip("0").rstrip(".") in msg
    assert f"must be {range_text}" in msg


@pytest.mark.parametrize("name", ["u", "b", "c", "max_internal_step"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_values_refused_state_unchanged(running, name, bad):
    assert running.step(0.0, 1e-2) == OK
    if running.interface == "me":
        running("EnterEventMode")  # where parameters may be set
    before = running.get("u", "b", "c", "max_internal_step", "x[1]", "x[2]")
    assert running.set_status({name: bad}) == ERROR
    assert f"variable {name}" in running.last_error() and "refused" in running.last_error()
    after = running.get("u", "b", "c", "max_internal_step", "x[1]", "x[2]")
    np.testing.assert_array_equal(after, before)


def test_refused_batch_changes_nothing(running):
    before = running.get("u", "x[1]")
    assert running.set_status({"u": 1.0, "c": math.nan}) == ERROR
    np.testing.assert_array_equal(running.get("u", "x[1]"), before)


def test_token_mismatch(toy_dirs, api):
    s = Instance(toy_dirs[api[0]], *api, name="wrong-guid", instantiate=False)
    assert not s.instantiate(token="{not-the-guid}")
    word = "GUID" if api[0] == 2 else "instantiationToken"
    assert f"{word} mismatch" in s.last_error() and "{not-the-guid}" in s.last_error()


def test_empty_instance_name_refused(toy_dirs, api):
    s = Instance(toy_dirs[api[0]], *api, instantiate=False)
    assert not s.instantiate(name="")
    assert "instanceName must be a non-empty string" in s.last_error()


# --------------------------------------------------------------------------- Co-Simulation steps


@pytest.fixture
def cs(make_cs):
    s = make_cs(name="cs")
    s.initialize()
    return s


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan, math.inf])
def test_non_positive_or_non_finite_step(cs, h):
    assert cs.step(0.0, h) == ERROR
    assert "communicationStepSize" in cs.last_error() and "> 0" in cs.last_error()


def test_communication_point_mismatch(cs):
    assert cs.step(0.0, 1e-3) == OK
    assert cs.step(0.0, 1e-3) == ERROR  # repeats the first step
    msg = cs.last_error()
    assert "currentCommunicationPoint = 0" in msg and "does not match the FMU time 0.001" in msg


def test_communication_point_within_tolerance_accepted(cs):
    assert cs.step(0.0, 1e-3) == OK
    assert cs.step(1e-3 + 1e-10, 1e-3) == OK


def test_step_past_stop_time(make_cs):
    s = make_cs()
    s.initialize(stop_time=1e-2)
    assert s.step(0.0, 1e-2) == OK
    assert s.step(1e-2, 1e-3) == ERROR
    assert "stopTime" in s.last_error() and s.f("SetupExperiment") in s.last_error()


def test_non_finite_step_discarded_state_kept(cs):
    h = 0.5
    assert cs.step(0.0, h) == OK
    x_before = cs.get("x[1]", "x[2]")
    cs.set(u=1e300)  # finite, but the cubic term overflows within the step
    assert cs.step(h, h) == DISCARD
    assert "non-finite" in cs.messages[-1][3]
    np.testing.assert_array_equal(cs.get("x[1]", "x[2]"), x_before)
    assert cs.time() == h  # the last successful time tells the truth
    assert cs.step(h, h) == ERROR  # another doStep is illegal (terminate would be allowed)
    assert "StepFailed" in cs.last_error() or "discarded step" in cs.last_error()


def test_terminate_then_only_getters(cs):
    assert cs.step(0.0, 1e-3) == OK
    assert cs.terminate() == OK
    assert status(cs.get, "x[1]") == OK
    assert cs.step(1e-3, 1e-3) == ERROR


def test_too_many_internal_steps_refused(cs):
    cs.set(max_internal_step=1e-12)
    assert cs.step(0.0, 1.0) == ERROR
    assert "internal steps; increase max_internal_step" in cs.last_error()


# --------------------------------------------------------------------------- the state machines


def _to_state(s: Instance, state: str) -> None:
    if state in ("InitializationMode", "Stepping", "Terminated", "EventMode", "ContinuousTimeMode"):
        s.setup(0.0)
        assert s.enter_init() == OK
    if state in ("Stepping", "Terminated", "EventMode", "ContinuousTimeMode"):
        assert s.exit_init() == OK
    if state == "ContinuousTimeMode":
        assert s("EnterContinuousTimeMode") == OK
    if state == "Terminated":
        assert s.terminate() == OK


def _calls(s: Instance):
    return {
        "get": lambda: s.get_status("pos")[0],
        "set": lambda: s.set_status({"u": 1.0}),
        "exit_init": s.exit_init,
        "enter_init": s.enter_init,
        "step": lambda: s.step(0.0, 1e-3) if s.interface == "cs" else s("DoStep", c_double(0.0), c_double(1e-3), c_int(1)),
        "terminate": s.terminate,
        "set_time": lambda: s("SetTime", c_double(0.0)),
        "set_states": lambda: s("SetContinuousStates", (c_double * 2)(1.0, 0.0), c_size_t(2)),
        "event_update": lambda: s.new_discrete_states()[0],
        "enter_ct": lambda: s("EnterContinuousTimeMode"),
    }


#: (state, call) pairs the standard's state machines forbid: the same for both versions
#: (Stepping: Co-Simulation's StepComplete / Step Mode, Model Exchange's Event Mode).
FORBIDDEN = {
    "cs": [("Instantiated", "get"), ("Instantiated", "exit_init"), ("Instantiated", "step"),
           ("InitializationMode", "enter_init"), ("InitializationMode", "step"),
           ("InitializationMode", "terminate"), ("Stepping", "enter_init"), ("Stepping", "exit_init"),
           ("Terminated", "step"), ("Terminated", "set"), ("Terminated", "terminate"),
           ("Terminated", "exit_init"), ("Stepping", "set_time"), ("Stepping", "event_update")],
    "me": [("Instantiated", "get"), ("Instantiated", "exit_init"), ("Instantiated", "set_time"),
           ("InitializationMode", "enter_init"), ("InitializationMode", "set_states"),
           ("InitializationMode", "terminate"), ("EventMode", "set_states"),
           ("ContinuousTimeMode", "event_update"), ("ContinuousTimeMode", "enter_ct"),
           ("Terminated", "set"), ("Terminated", "set_time"), ("Terminated", "exit_init"),
           ("EventMode", "step")],
}


def _forbidden_cases():
    from harness import APIS

    return [(api, state, call) for api in APIS for state, call in FORBIDDEN[api[1]]]


@pytest.mark.parametrize("api_, state, call", _forbidden_cases(), ids=lambda x: str(x))
def test_state_machine_forbidden_calls(toy_dirs, api_, state, call):
    s = Instance(toy_dirs[api_[0]], *api_, name="machine")
    _to_state(s, state)
    assert _calls(s)[call]() == ERROR
    msg = s.last_error()
    # FMI 3.0 Co-Simulation without event mode refuses the event update as unsupported
    assert "illegal call sequence: the call is not allowed in state" in msg or "not supported" in msg, msg
    assert s.messages[-1][0] == "machine"
    s.free()
