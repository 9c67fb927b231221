"""Every bad input the runtime refuses: fmi2Error and a message naming it."""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
from fmpy.fmi2 import fmi2CoSimulation, fmi2ModelExchange

from runtime_harness import DISCARD, ERROR, OK, Slave, c_reals, c_refs, status


@pytest.fixture
def slave(toy_dir):
    s = Slave(toy_dir, name="toy-under-test")
    yield s
    s.free()


@pytest.fixture
def running(slave):
    slave.initialize()
    return slave


def test_illegal_call_sequence_logs_instance_name(slave):
    # doStep before initialisation
    assert status(slave.fmu.doStep, 0.0, 1e-3) == ERROR
    name, stat, category, text = slave.messages[-1]
    assert name == "toy-under-test"
    assert stat == ERROR and category == "logStatusError"
    assert "fmi2DoStep" in text and "illegal call sequence" in text and "Instantiated" in text


@pytest.mark.parametrize("call", ["exitInitializationMode", "terminate"])
def test_illegal_calls_in_instantiated_state(slave, call):
    assert status(getattr(slave.fmu, call)) == ERROR
    assert "illegal call sequence" in slave.last_error()


def test_error_state_allows_only_getters_reset_and_free(running):
    assert status(running.fmu.doStep, 0.0, -1.0) == ERROR
    # now in Error: doStep is illegal, getters work, reset brings back Instantiated
    assert status(running.fmu.doStep, 0.0, 1e-3) == ERROR
    assert "illegal call sequence" in running.last_error() and "Error" in running.last_error()
    assert status(running.get, "u") == OK
    running.fmu.reset()
    running.initialize()
    assert status(running.fmu.doStep, 0.0, 1e-3) == OK


def test_null_component(slave):
    f = slave.fmu  # raw calls with a NULL component instead of the instance
    for call, args in [
        (f.fmi2DoStep, (None, 0.0, 1e-3, 0)),
        (f.fmi2SetupExperiment, (None, 0, 0.0, 0.0, 0, 0.0)),
        (f.fmi2GetReal, (None, c_refs([0]), 1, c_reals([0.0]))),
        (f.fmi2Terminate, (None,)),
    ]:
        assert status(call, *args) == ERROR


@pytest.mark.parametrize("which", ["vr[]", "value[]"])
def test_null_arrays_with_nvr_positive(running, which):
    f = running.fmu
    vr = None if which == "vr[]" else c_refs([0])
    val = None if which == "value[]" else c_reals([0.0])
    assert status(f.fmi2GetReal, f.component, vr, 1, val) == ERROR
    assert f"argument {which} is NULL" in running.last_error()


def test_null_arrays_with_nvr_zero_are_fine(running):
    f = running.fmu
    assert status(f.fmi2GetReal, f.component, None, 0, None) == OK
    assert status(f.fmi2SetReal, f.component, None, 0, None) == OK


@pytest.mark.parametrize("call", ["getReal", "setReal"])
def test_unknown_value_reference(running, call):
    args = ([999],) if call == "getReal" else ([999], [1.0])
    assert status(getattr(running.fmu, call), *args) == ERROR
    assert "unknown value reference 999" in running.last_error()


@pytest.mark.parametrize("call", ["getInteger", "getBoolean", "setInteger", "setBoolean"])
def test_no_integer_or_boolean_variables(running, call):
    args = ([0],) if call.startswith("get") else ([0], [1])
    assert status(getattr(running.fmu, call), *args) == ERROR
    assert "unknown value reference 0" in running.last_error()


@pytest.mark.parametrize("name, what", [("pos", "an output"), ("energy", "an output"),
                                        ("x[1]", "a state"), ("der(x[2])", "a state derivative")])
def test_computed_variables_cannot_be_set(running, name, what):
    assert status(running.set_names, [name], [0.0]) == ERROR
    assert f"variable {name}" in running.last_error() and what in running.last_error()


def test_fixed_parameter_not_settable_after_initialisation(running):
    assert status(running.set, k=5.0) == ERROR
    assert "k" in running.last_error() and "fixed parameter" in running.last_error()


def test_fixed_parameter_settable_in_initialization_mode(slave):
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    slave.set(k=9.0, x1_0=2.0)
    # before exit, the states follow the parameters: x = x0(p)
    assert slave.get("x[1]", "energy").tolist() == [2.0, 0.5 * 9.0 * 4.0]
    slave.fmu.exitInitializationMode()
    assert slave.get("k")[0] == 9.0


def test_tunable_parameter_settable_in_step_mode(running):
    running.fmu.doStep(0.0, 1e-3)
    running.set(c=2.0, max_internal_step=5e-4)
    assert running.get("c", "max_internal_step").tolist() == [2.0, 5e-4]


@pytest.mark.parametrize(
    "name, value, range_text",
    [("k", 0.0, "> 0"), ("k", -1.0, "> 0"), ("c", 10.5, "in [0, 10]"), ("c", -0.1, "in [0, 10]"),
     ("epsilon", -1e-9, ">= 0"), ("max_internal_step", 0.0, "> 0"),
     ("max_internal_step", -1e-3, "> 0")],
)
def test_parameter_out_of_range_refused(slave, name, value, range_text):
    assert status(slave.set, **{name: value}) == ERROR
    msg = slave.last_error()
    assert f"variable {name}" in msg and repr(value).rstrip("0").rstrip(".") in msg
    assert f"must be {range_text}" in msg


@pytest.mark.parametrize("name", ["u", "b", "c", "max_internal_step"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_values_refused_state_unchanged(running, name, bad):
    running.fmu.doStep(0.0, 1e-2)
    before = running.get("u", "b", "c", "max_internal_step", "x[1]", "x[2]")
    assert status(running.set, **{name: bad}) == ERROR
    assert f"variable {name}" in running.last_error() and "refused" in running.last_error()
    after = running.get("u", "b", "c", "max_internal_step", "x[1]", "x[2]")
    np.testing.assert_array_equal(after, before)


def test_refused_batch_changes_nothing(running):
    before = running.get("u", "c")
    assert status(running.set_names, ["u", "c"], [1.0, math.nan]) == ERROR
    np.testing.assert_array_equal(running.get("u", "c"), before)


def test_guid_mismatch(toy_dir):
    s = Slave(toy_dir, name="wrong-guid", instantiate=False)
    comp = s.fmu.fmi2Instantiate(b"wrong-guid", fmi2CoSimulation, b"{not-the-guid}", b"",
                                 s.callbacks, 0, 0)
    assert comp is None
    assert "GUID mismatch" in s.last_error() and "{not-the-guid}" in s.last_error()


def test_model_exchange_refused(toy_dir):
    s = Slave(toy_dir, name="me", instantiate=False)
    comp = s.fmu.fmi2Instantiate(b"me", fmi2ModelExchange, s.md.guid.encode(), b"", s.callbacks,
                                 0, 0)
    assert comp is None
    assert "Co-Simulation only" in s.last_error() or "fmi2CoSimulation only" in s.last_error()


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan, math.inf])
def test_non_positive_or_non_finite_step(running, h):
    assert status(running.fmu.doStep, 0.0, h) == ERROR
    assert "communicationStepSize" in running.last_error() and "> 0" in running.last_error()


def test_communication_point_mismatch(running):
    running.fmu.doStep(0.0, 1e-3)
    assert status(running.fmu.doStep, 0.0, 1e-3) == ERROR  # repeats the first step
    msg = running.last_error()
    assert "currentCommunicationPoint = 0" in msg and "does not match the FMU time 0.001" in msg


def test_communication_point_within_tolerance_accepted(running):
    running.fmu.doStep(0.0, 1e-3)
    assert status(running.fmu.doStep, 1e-3 + 1e-10, 1e-3) == OK


def test_step_past_stop_time(slave):
    slave.initialize(stop_time=1e-2)
    slave.fmu.doStep(0.0, 1e-2)
    assert status(slave.fmu.doStep, 1e-2, 1e-3) == ERROR
    assert "stopTime" in slave.last_error()


def test_non_finite_step_discarded_state_kept(running):
    h = 0.5
    running.fmu.doStep(0.0, h)
    x_before = running.get("x[1]", "x[2]")
    running.set(u=1e300)  # finite, but the cubic term overflows within the step
    assert status(running.fmu.doStep, h, h) == DISCARD
    assert "non-finite" in running.messages[-1][3]
    np.testing.assert_array_equal(running.get("x[1]", "x[2]"), x_before)
    assert running.time() == h  # fmi2LastSuccessfulTime tells the truth
    # StepFailed: another doStep is illegal, terminate is allowed
    assert status(running.fmu.doStep, h, h) == ERROR
    assert "StepFailed" in running.last_error()


def test_terminate_then_only_getters(running):
    running.fmu.doStep(0.0, 1e-3)
    running.fmu.terminate()
    assert status(running.get, "x[1]") == OK
    assert status(running.fmu.doStep, 1e-3, 1e-3) == ERROR


def test_input_derivatives_not_supported(running):
    f = running.fmu
    order = (ctypes.c_int * 1)(1)
    assert status(f.fmi2SetRealInputDerivatives, f.component, c_refs([running.vr["u"]]), 1,
                  order, c_reals([1.0])) == ERROR
    assert "canInterpolateInputs" in running.last_error()


def test_status_queries(running):
    from fmpy.fmi2 import fmi2DoStepStatus, fmi2Terminated

    running.fmu.doStep(0.0, 1e-3)
    assert running.time() == 1e-3
    assert not running.fmu.getBooleanStatus(fmi2Terminated)
    assert status(running.fmu.getStatus, fmi2DoStepStatus) == DISCARD


def _to_state(s: Slave, state: str) -> None:
    if state in ("InitializationMode", "StepComplete", "Terminated"):
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
    if state in ("StepComplete", "Terminated"):
        s.fmu.exitInitializationMode()
    if state == "Terminated":
        s.fmu.terminate()


# (state, call) pairs the FMI 2.0 CS state machine forbids
FORBIDDEN = [
    ("Instantiated", "getReal"), ("Instantiated", "exitInitializationMode"),
    ("Instantiated", "doStep"), ("Instantiated", "getDirectionalDerivative"),
    ("InitializationMode", "setupExperiment"), ("InitializationMode", "enterInitializationMode"),
    ("InitializationMode", "doStep"), ("InitializationMode", "terminate"),
    ("StepComplete", "setupExperiment"), ("StepComplete", "enterInitializationMode"),
    ("StepComplete", "exitInitializationMode"),
    ("Terminated", "doStep"), ("Terminated", "setReal"), ("Terminated", "terminate"),
    ("Terminated", "exitInitializationMode"),
]


@pytest.mark.parametrize("state, call", FORBIDDEN)
def test_state_machine_forbidden_calls(toy_dir, state, call):
    s = Slave(toy_dir, name="machine")
    _to_state(s, state)
    f = s.fmu
    calls = {
        "getReal": lambda: f.getReal([0]),
        "setReal": lambda: f.setReal([s.vr["u"]], [1.0]),
        "exitInitializationMode": f.exitInitializationMode,
        "enterInitializationMode": f.enterInitializationMode,
        "setupExperiment": lambda: f.setupExperiment(startTime=0.0),
        "doStep": lambda: f.doStep(0.0, 1e-3),
        "terminate": f.terminate,
        "getDirectionalDerivative": lambda: f.getDirectionalDerivative([s.vr["pos"]],
                                                                       [s.vr["u"]], [1.0]),
    }
    assert status(calls[call]) == ERROR
    assert f"illegal call sequence: the call is not allowed in state {state}" in s.last_error()
    assert s.messages[-1][0] == "machine"
    s.free()


def test_too_many_internal_steps_refused(running):
    running.set(max_internal_step=1e-12)
    assert status(running.fmu.doStep, 0.0, 1.0) == ERROR
    assert "internal steps; increase max_internal_step" in running.last_error()
