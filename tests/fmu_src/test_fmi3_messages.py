"""The log messages of the FMI 3.0 FMUs name FMI 3.0 functions, never FMI 2.0 ones.

The runtime (``fmu_runtime.c``) is shared by both APIs; its own messages (those of the
communication step) take the entry-point names from the table the API layer hands to
``fmu_instance_new``.  Checked three ways: the binaries of an FMI 3.0 FMU hold no ``fmi2`` text
at all (so no message of any class can carry it); each message class, triggered, names the FMI
3.0 function that was called; and the runtime's messages are those of the FMI 2.0 FMU with the
names exchanged (``fmi2DoStep`` -> ``fmi3DoStep``, ``fmi2LastSuccessfulTime`` -> fmi3DoStep's
argument ``lastSuccessfulTime``), the FMI 2.0 text unchanged.
"""

from __future__ import annotations

import math
import re
import zipfile
from ctypes import c_bool, c_char_p, c_double, c_int, c_int32, c_size_t, c_uint64, c_void_p

import pytest

from fmi3_harness import DISCARD, ERROR, IDENTIFIERS, OK, Slave3, built, doubles, unzipped, vrs
from runtime_harness import Slave, status

#: The runtime's names of the two APIs, as the FMI 2.0 and FMI 3.0 messages use them.
FMI2_TO_FMI3 = {"fmi2DoStep": "fmi3DoStep", "fmi2LastSuccessfulTime": "lastSuccessfulTime"}


@pytest.fixture(scope="module")
def plant_dir(tmp_path_factory):
    return unzipped(tmp_path_factory, built(tmp_path_factory, "ManipulatorPlant"))


@pytest.fixture(scope="module")
def plant2_dir(tmp_path_factory):
    return unzipped(tmp_path_factory, built(tmp_path_factory, "ManipulatorPlant", fmi_version=2))


def leading_name(text: str) -> str:
    """The function a message names first: ``fmi3DoStep`` of ``fmi3DoStep: t = ...``."""
    m = re.match(r"(fmi[23]\w+)(:|$)", text)
    return m.group(1) if m else ""


def categories(s: Slave3, *names: str) -> None:
    cats = (c_char_p * len(names))(*[n.encode() for n in names])
    assert s("SetDebugLogging", c_bool(True), c_size_t(len(names)), cats) == OK, s.last_error()


# --------------------------------------------------------------------------- binaries


@pytest.mark.parametrize("identifier", IDENTIFIERS)
def test_no_fmi2_text_in_the_fmi3_binaries(tmp_path_factory, identifier):
    """Every message an FMU can log is formatted from text in its binary: an FMI 3.0 binary
    without ``fmi2`` in it cannot log it.  The FMI 2.0 binary of the same model holds the runtime's
    FMI 2.0 names, so the scan does find them where they are."""
    fmu3 = built(tmp_path_factory, identifier)
    fmu2 = built(tmp_path_factory, identifier, fmi_version=2)
    with zipfile.ZipFile(fmu3) as zf:
        binaries = {n: zf.read(n) for n in zf.namelist() if n.startswith("binaries/")}
    assert f"binaries/x86_64-linux/{identifier}.so" in binaries
    for name, data in binaries.items():
        assert b"fmi2" not in data, (name, sorted(set(re.findall(rb"\w*fmi2\w*", data))))
        assert b"fmi3DoStep" in data and b"lastSuccessfulTime" in data, name
    with zipfile.ZipFile(fmu2) as zf:
        data = zf.read(f"binaries/linux64/{identifier}.so")
    assert b"fmi2DoStep" in data and b"fmi2LastSuccessfulTime" in data


# --------------------------------------------------------------------------- the runtime's messages


def _runtime_messages_fmi3(plant_dir, case: str) -> tuple[int, list[tuple[int, str, str]]]:
    s = Slave3(plant_dir)
    s.initialize(stop=2.0)
    if case == "logStep":
        categories(s, "logStep")
        s.set(max_internal_step=1e-4)
        st, _ = s.step(0.0, 1e-3)
    elif case == "guard":
        s.set(max_internal_step=1e-12)
        st, _ = s.step(0.0, 1.0)
    else:  # non-finite state
        assert s.step(0.0, 1e-2)[0] == OK
        s.set(tau=[1e300, 1e300, 1e300])
        st, _ = s.step(1e-2, 1e-2)
    messages = list(s.messages)
    s.free()
    return st, messages


def _runtime_messages_fmi2(plant2_dir, case: str) -> tuple[int, list[tuple[int, str, str]]]:
    s = Slave(plant2_dir)
    s.initialize(stop_time=2.0)
    if case == "logStep":
        s.fmu.setDebugLogging(True, ["logStep"])
        s.set(max_internal_step=1e-4)
        st = status(s.fmu.doStep, 0.0, 1e-3)
    elif case == "guard":
        s.set(max_internal_step=1e-12)
        st = status(s.fmu.doStep, 0.0, 1.0)
    else:
        assert status(s.fmu.doStep, 0.0, 1e-2) == OK
        s.set(**{f"tau[{i}]": 1e300 for i in (1, 2, 3)})
        st = status(s.fmu.doStep, 1e-2, 1e-2)
    messages = [(m[1], m[2], m[3]) for m in s.messages]
    s.free()
    return st, messages


@pytest.mark.parametrize("case, expected_status, category, start", [
    ("logStep", OK, "logStep", "fmi3DoStep: t = 0, h = 0.001: 10 RK4 steps of 0.0001"),
    ("guard", ERROR, "logStatusError", "fmi3DoStep: communicationStepSize / max_internal_step = 1 / 1e-12 "
                                       "needs more than 100000000 internal steps"),
    ("non-finite", DISCARD, "logStatusError", "fmi3DoStep: the state became non-finite"),
])
def test_the_runtime_messages_are_the_fmi2_ones_with_the_fmi3_names(plant_dir, plant2_dir, case,
                                                                     expected_status, category, start):
    st3, m3 = _runtime_messages_fmi3(plant_dir, case)
    st2, m2 = _runtime_messages_fmi2(plant2_dir, case)
    assert st3 == st2 == expected_status
    assert len(m3) == len(m2) == 1, (m3, m2)
    (status3, cat3, text3), (status2, cat2, text2) = m3[0], m2[0]
    assert (status3, cat3) == (status2, cat2) == (expected_status, category)
    assert text3.startswith(start), text3
    assert "fmi2" not in text3
    # the FMI 2.0 text as it always was: the same words with the FMI 2.0 names
    assert text2.startswith(start.replace("fmi3DoStep", "fmi2DoStep")), text2
    assert re.sub("|".join(FMI2_TO_FMI3), lambda m: FMI2_TO_FMI3[m.group(0)], text2) == text3
    if case == "non-finite":
        # the step from t = 0.01 is rejected; fmi3DoStep returns that time in lastSuccessfulTime
        assert "(lastSuccessfulTime = 0.01)" in text3 and "(fmi2LastSuccessfulTime = 0.01)" in text2


# --------------------------------------------------------------------------- the API layer's messages


def _unknown_derivative(s):
    out = (c_double * 3)()
    return s("GetDirectionalDerivative", vrs([s.vr["tau"]]), c_size_t(1), vrs([s.vr["tau"]]), c_size_t(1),
             doubles([1.0, 0.0, 0.0]), c_size_t(3), out, c_size_t(3))


def _get_int32(s):
    out = (c_int32 * 1)()
    return s("GetInt32", vrs([1]), c_size_t(1), out, c_size_t(1))


def _get_uint64(s):
    out = (c_uint64 * 1)()
    return s("GetUInt64", vrs([7]), c_size_t(1), out, c_size_t(1))


def _serialize_small(s):
    state = s.get_state()
    buf = (c_int * 1)()
    return s("SerializeFMUState", state, buf, c_size_t(1))


def _trace(*cats):
    def run(s):
        categories(s, *cats)
        s.messages.clear()
        return s("GetFloat64", vrs([s.vr["q"]]), c_size_t(1), (c_double * 3)(), c_size_t(3))
    return run


def _step_trace(s):
    categories(s, "logStep")
    return s.step(0.0, 1e-3)[0]


#: message class -> (what triggers it in Step Mode, the status, the function the message names)
STEP_MODE_CASES = {
    "call trace (logCalls)": (_trace("logCalls"), OK, "fmi3GetFloat64"),
    "step trace (logStep)": (_step_trace, OK, "fmi3DoStep"),
    "illegal call sequence": (lambda s: s("ExitInitializationMode"), ERROR, "fmi3ExitInitializationMode"),
    "NULL argument": (lambda s: s("GetFMUState", None), ERROR, "fmi3GetFMUState"),
    "unknown value reference": (
        lambda s: s("GetFloat64", vrs([999]), c_size_t(1), (c_double * 1)(), c_size_t(1)), ERROR,
        "fmi3GetFloat64"),
    "nValues mismatch": (
        lambda s: s("SetFloat64", vrs([s.vr["tau"]]), c_size_t(1), doubles([1.0]), c_size_t(1)), ERROR,
        "fmi3SetFloat64"),
    "value refused": (lambda s: s.set_status({"tau": [math.nan, 0.0, 0.0]}), ERROR, "fmi3SetFloat64"),
    "fixed parameter": (lambda s: s.set_status({"q0": [0.0, 0.0, 0.0]}), ERROR, "fmi3SetFloat64"),
    "computed variable": (lambda s: s.set_status({"q": [0.0, 0.0, 0.0]}), ERROR, "fmi3SetFloat64"),
    "no such UInt64": (_get_uint64, ERROR, "fmi3GetUInt64"),
    "no variables of a type": (_get_int32, ERROR, "fmi3GetInt32"),
    "not supported": (lambda s: s("EnterEventMode"), ERROR, "fmi3EnterEventMode"),
    "blob refused": (lambda s: s.deserialize(b"not a state")[0], ERROR, "fmi3DeserializeFMUState"),
    "buffer too small": (_serialize_small, ERROR, "fmi3SerializeFMUState"),
    "derivative of a non-unknown": (_unknown_derivative, ERROR, "fmi3GetDirectionalDerivative"),
    "step arguments": (lambda s: s.step(0.5, 1e-3)[0], ERROR, "fmi3DoStep"),
    "step past stopTime": (lambda s: s.step(0.0, 5.0)[0], ERROR, "fmi3DoStep"),
    "step guard (runtime)": (lambda s: (s.set(max_internal_step=1e-12), s.step(0.0, 1.0)[0])[1], ERROR,
                             "fmi3DoStep"),
    "non-finite state (runtime)": (lambda s: (s.set(tau=[1e300] * 3), s.step(0.0, 1e-2)[0])[1], DISCARD,
                                   "fmi3DoStep"),
    "unknown log category": (
        lambda s: s("SetDebugLogging", c_bool(True), c_size_t(1), (c_char_p * 1)(b"logAll")), ERROR,
        "fmi3SetDebugLogging"),
}


def _check(messages, expected_status, function):
    assert messages, "no message"
    for st, cat, text in messages:
        assert "fmi2" not in text, text
        assert leading_name(text).startswith("fmi3"), text
    named = [(st, text) for st, _, text in messages if leading_name(text) == function]
    assert named, f"no message names {function}: {messages}"
    assert named[-1][0] == expected_status, messages


@pytest.mark.parametrize("case", STEP_MODE_CASES)
def test_each_message_class_names_the_fmi3_function(plant_dir, case):
    trigger, expected_status, function = STEP_MODE_CASES[case]
    s = Slave3(plant_dir)
    s.initialize(stop=2.0)
    assert s.messages == []
    assert trigger(s) == expected_status
    _check(s.messages, expected_status, function)
    s.free()


def test_initialisation_messages_name_the_fmi3_functions(plant_dir):
    s = Slave3(plant_dir)
    assert s.enter_init(t0=math.nan) == ERROR
    _check(s.messages, ERROR, "fmi3EnterInitializationMode")
    s.free()
    s = Slave3(plant_dir)
    categories(s, "logCalls")
    s.messages.clear()
    assert s("EnterInitializationMode", c_bool(True), c_double(1e-6), c_double(0.0), c_bool(False),
             c_double(0.0)) == OK
    _check(s.messages, OK, "fmi3EnterInitializationMode")
    assert any("tolerance 1e-06 ignored" in m[2] for m in s.messages)
    s.free()


def test_instantiation_messages_name_the_fmi3_functions(plant_dir):
    s = Slave3(plant_dir, token="{00000000-0000-0000-0000-000000000000}")
    assert s.c is None
    _check(s.messages, ERROR, "fmi3InstantiateCoSimulation")
    assert "instantiationToken mismatch" in s.messages[0][2]
    s = Slave3(plant_dir, event_mode=True)
    assert s.c is None
    _check(s.messages, ERROR, "fmi3InstantiateCoSimulation")
    s = Slave3(plant_dir, instantiate=False)
    f = s.dll.fmi3InstantiateModelExchange
    f.restype = c_void_p
    assert f(b"me", b"{00000000-0000-0000-0000-000000000000}", b"", c_bool(False), c_bool(False), None,
             s._log) is None
    _check(s.messages, ERROR, "fmi3InstantiateModelExchange")
    assert "instantiationToken mismatch" in s.messages[-1][2]


# --------------------------------------------------------------------------- through FMPy


def test_a_run_through_fmpy_logs_fmi3_names_only(plant_dir):
    """fmpy's FMU3Slave with a logger callback and every category on: each message of a whole run
    (initialisation, steps, FMU state, derivatives, a discarded step) names an FMI 3.0 function."""
    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(plant_dir))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    messages = []

    def logger(env, st, category, message):
        messages.append((st, category.decode(), message.decode()))

    fmu = FMU3Slave(guid=md.guid, unzipDirectory=str(plant_dir),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
    fmu.instantiate(loggingOn=True, logMessage=logger)
    fmu.setDebugLogging(True, ["logStatusError", "logStatusWarning", "logCalls", "logStep"])
    fmu.enterInitializationMode(startTime=0.0, stopTime=1.0)
    fmu.exitInitializationMode()
    for k in range(3):
        fmu.setFloat64([vr["tau"]], [1.0, 2.0, 3.0])
        fmu.doStep(k * 1e-3, 1e-3)
        fmu.getFloat64([vr["q"], vr["qd"]], nValues=6)
    state = fmu.getFMUState()
    fmu.serializeFMUState(state)
    fmu.setFMUState(state)
    fmu.freeFMUState(state)
    fmu.getDirectionalDerivative([vr["der(x)"]], [vr["tau"]], [1.0, 0.0, 0.0], nSensitivity=6)
    fmu.setFloat64([vr["tau"]], [1e300, 1e300, 1e300])
    with pytest.raises(FMICallException):
        fmu.doStep(3e-3, 1e-2)
    fmu.terminate()
    fmu.freeInstance()

    assert all("fmi2" not in text for _, _, text in messages), [t for _, _, t in messages if "fmi2" in t]
    names = {leading_name(text) for _, _, text in messages}
    assert all(n.startswith("fmi3") for n in names), names
    assert {"fmi3EnterInitializationMode", "fmi3SetFloat64", "fmi3DoStep",
            "fmi3GetFloat64", "fmi3GetFMUState", "fmi3SerializeFMUState", "fmi3SetFMUState",
            "fmi3GetDirectionalDerivative", "fmi3Terminate", "fmi3FreeInstance"} <= names
    steps = [text for _, cat, text in messages if cat == "logStep"]
    assert len(steps) == 4 and all(t.startswith("fmi3DoStep: t = ") for t in steps)
    st, cat, text = [m for m in messages if m[0] == DISCARD][-1]
    assert cat == "logStatusError" and text.startswith("fmi3DoStep: the state became non-finite")
    assert "(lastSuccessfulTime = 0.003)" in text
