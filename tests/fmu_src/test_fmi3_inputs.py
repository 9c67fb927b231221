"""Bad input to the FMI 3.0 entry points: NULL pointers, unknown value references, wrong array
sizes, non-finite values, fixed parameters after initialisation, another n, logging categories.
Each is refused with fmi3Error and a message naming what is wrong; nothing is changed."""

from __future__ import annotations

from ctypes import c_bool, c_char_p, c_double, c_size_t, c_uint64

import numpy as np
import pytest

from fmi3_harness import ERROR, OK, Slave3, built, doubles, unzipped, vrs


@pytest.fixture(scope="module")
def plant_dir(tmp_path_factory):
    return unzipped(tmp_path_factory, built(tmp_path_factory, "ManipulatorPlant"))


@pytest.fixture
def plant(plant_dir):
    s = Slave3(plant_dir)
    s.initialize(stop=1.0)
    yield s
    s.free()


def test_null_pointers(plant):
    out = (c_double * 3)()
    cases = [
        ("GetFloat64", (None, c_size_t(1), out, c_size_t(3)), "argument valueReferences[] is NULL"),
        ("GetFloat64", (vrs([plant.vr["q"]]), c_size_t(1), None, c_size_t(3)), "argument values[] is NULL"),
        ("SetFloat64", (None, c_size_t(1), doubles([0, 0, 0]), c_size_t(3)), "argument valueReferences[] is NULL"),
        ("GetFMUState", (None,), "argument FMUState is NULL"),
        ("SetFMUState", (None,), "argument FMUState is NULL"),
        ("DoStep", (c_double(0.0), c_double(1e-3), c_bool(True), None, None, None, None),
         "argument eventHandlingNeeded is NULL"),
        ("GetDirectionalDerivative", (None, c_size_t(1), vrs([plant.vr["tau"]]), c_size_t(1), doubles([1, 0, 0]),
                                      c_size_t(3), out, c_size_t(3)), "argument unknowns[] is NULL"),
        ("GetAdjointDerivative", (vrs([plant.vr["q"]]), c_size_t(1), vrs([plant.vr["tau"]]), c_size_t(1), None,
                                  c_size_t(3), out, c_size_t(3)), "argument seed[] is NULL"),
        ("SetDebugLogging", (c_bool(True), c_size_t(1), None), "argument categories[] is NULL"),
    ]
    for name, args, message in cases:
        assert plant(name, *args) == ERROR, name
        assert plant.last_error() == f"fmi3{name}: {message}", plant.last_error()
        assert plant("Reset") == OK
        plant.initialize(stop=1.0)
    assert plant.dll.fmi3DoStep(None, c_double(0), c_double(1), c_bool(True), None, None, None, None) == ERROR


def test_unknown_value_references_and_wrong_sizes(plant):
    q = plant.vr["q"]
    out = (c_double * 10)()
    n_arrays = max(plant.vr.values())
    cases = [
        ((n_arrays + 5,), 1, "unknown value reference"),
        ((0,), 1, "0 is the UInt64 structural parameter n"),
        ((q,), 1, "nValues = 1, but the value references name 3 elements"),
        ((q, plant.vr["g"]), 3, "nValues = 3, but the value references name 4 elements"),
    ]
    for refs, n, message in cases:
        assert plant("GetFloat64", vrs(refs), c_size_t(len(refs)), out, c_size_t(n)) == ERROR
        assert message in plant.last_error(), plant.last_error()
        plant("Reset")
        plant.initialize(stop=1.0)
    # the independent variable time is readable: the instance's current time
    assert plant("GetFloat64", vrs([plant.vr["time"]]), c_size_t(1), out, c_size_t(1)) == OK and out[0] == 0.0
    assert plant("GetFloat64", vrs([q, plant.vr["g"], q]), c_size_t(3), out, c_size_t(7)) == OK
    assert out[0:3] == out[4:7] and out[3] == 10.0
    for typ in ("Int32", "Boolean", "Float32"):
        assert plant(f"Get{typ}", vrs([q]), c_size_t(1), (c_uint64 * 3)(), c_size_t(3)) == ERROR
        assert f"no {typ} variables" in plant.last_error()
        plant("Reset")
        plant.initialize(stop=1.0)


def test_set_refuses_and_changes_nothing(plant):
    before = plant.get("tau", "payload")
    cases = [
        ({"tau": [1.0, np.nan, 2.0]}, "tau[2] (vr"),
        ({"tau": [1.0, 2.0, 3.0], "payload": -1.0}, "payload (vr"),
        ({"payload": np.inf}, "refused"),
        ({"m": [1.0, 1.0, 1.0]}, "is a fixed parameter"),
        ({"q": [0.0, 0.0, 0.0]}, "computed by the FMU"),
    ]
    for values, message in cases:
        assert plant.set_status(values) == ERROR, values
        assert message in plant.last_error(), plant.last_error()
        assert np.array_equal(plant.get("tau", "payload"), before)
        plant("Reset")
        plant.initialize(stop=1.0)
    n = plant.vr["tau"]
    assert plant("SetFloat64", vrs([n]), c_size_t(1), doubles([1.0, 2.0]), c_size_t(2)) == ERROR
    assert "nValues = 2, but the value references name 3 elements" in plant.last_error()


def test_structural_parameter(plant_dir):
    s = Slave3(plant_dir)
    out = (c_uint64 * 1)()
    assert s("GetUInt64", vrs([0]), c_size_t(1), out, c_size_t(1)) == OK and out[0] == 3
    assert s("EnterConfigurationMode") == OK
    assert s("SetUInt64", vrs([0]), c_size_t(1), (c_uint64 * 1)(3), c_size_t(1)) == OK
    assert s("SetUInt64", vrs([0]), c_size_t(1), (c_uint64 * 1)(4), c_size_t(1)) == ERROR
    assert "n = 4 refused: this binary of ManipulatorPlant is built for n = 3 joints" in s.last_error()
    s.free()


def test_step_arguments(plant):
    for t, h, message in ((0.0, np.nan, "must be finite and > 0"), (0.0, -1e-3, "must be finite and > 0"),
                          (0.5, 1e-3, "does not match the FMU time"), (0.0, 2.0, "goes past stopTime")):
        assert plant.step(t, h)[0] == ERROR
        assert message in plant.last_error()
        plant("Reset")
        plant.initialize(stop=1.0)


def test_internal_step_guard(plant):
    plant.set(max_internal_step=1e-12)
    assert plant.step(0.0, 1.0)[0] == ERROR
    assert "needs more" in plant.last_error()


def test_logging_categories(plant):
    cats = (c_char_p * 2)(b"logCalls", b"logStep")
    assert plant("SetDebugLogging", c_bool(True), c_size_t(2), cats) == OK
    assert plant.step(0.0, 1e-3)[0] == OK
    tail = [(m[1], m[2]) for m in plant.messages[-3:]]
    assert ("logCalls", "fmi3DoStep") in tail and any(c == "logStep" for c, _ in tail)
    bad = (c_char_p * 1)(b"logEverything")
    assert plant("SetDebugLogging", c_bool(True), c_size_t(1), bad) == ERROR
    assert 'unknown log category "logEverything"' in plant.last_error()


def test_percent_in_a_message_reaches_the_logger_unescaped(plant):
    """The runtime doubles '%' for its FMI 2.0 logger format; the FMI 3.0 logger gets plain text."""
    bad = (c_char_p * 1)(b"log%s%%d")
    assert plant("SetDebugLogging", c_bool(True), c_size_t(1), bad) == ERROR
    assert 'unknown log category "log%s%%d"' in plant.last_error()
