"""Log categories: declared in modelDescription.xml and honoured by fmi2SetDebugLogging.

``loggingOn`` at fmi2Instantiate switches on errors and warnings only (FMI 2.0.x, section 2.1.5:
"The FMU enable/disables LogCategories which are useful for debugging according to this argument.
Which LogCategories the FMU sets is unspecified."); the per-call and per-step categories need
fmi2SetDebugLogging (with no categories: "all debug messages shall be output").  Masters such as
libcosim instantiate with ``loggingOn = true`` and never call fmi2SetDebugLogging; they no longer
pay for 8 formatted messages per step.
"""

from __future__ import annotations

from fmpy import read_model_description

from fmu_src.model_description import LOG_CATEGORIES
from runtime_harness import DISCARD, ERROR, Slave, status

DECLARED = ["logStatusError", "logStatusWarning", "logCalls", "logStep"]


def categories(slave, since: int = 0) -> list[str]:
    return [m[2] for m in slave.messages[since:]]


def test_categories_declared(toy_fmu):
    md = read_model_description(str(toy_fmu))
    assert [c.name for c in md.logCategories] == DECLARED
    assert all(c.description for c in md.logCategories)
    assert [name for name, _ in LOG_CATEGORIES] == DECLARED


def test_logging_off_by_default_except_errors(toy_dir):
    s = Slave(toy_dir, logging_on=False)
    s.initialize()
    s.fmu.doStep(0.0, 1e-3)
    assert s.messages == []
    assert status(s.fmu.doStep, 0.0, 1e-3) == ERROR
    assert categories(s) == ["logStatusError"]
    s.free()


def warn(slave) -> None:
    """Provoke one warning: fmi2GetIntegerStatus has no Integer status (fmi2Discard)."""
    from ctypes import byref, c_int

    value = c_int()
    assert status(slave.fmu.fmi2GetIntegerStatus, slave.fmu.component, 0, byref(value)) == DISCARD


def test_logging_on_at_instantiate_means_errors_and_warnings_only(toy_dir):
    s = Slave(toy_dir, logging_on=True)
    s.initialize()
    for k in range(3):
        s.fmu.doStep(k * 1e-3, 1e-3)
    s.get("pos")
    assert s.messages == []                      # no logCalls, no logStep
    warn(s)
    assert categories(s) == ["logStatusWarning"]
    assert status(s.fmu.doStep, 0.0, 1e-3) == ERROR
    assert categories(s) == ["logStatusWarning", "logStatusError"]
    s.free()


def test_warnings_off_without_logging_on(toy_dir):
    s = Slave(toy_dir, logging_on=False)
    s.initialize()
    warn(s)
    assert s.messages == []
    s.free()


def test_set_debug_logging_with_no_categories_after_logging_on_gives_everything(toy_dir):
    s = Slave(toy_dir, logging_on=True)
    s.fmu.setDebugLogging(True, [])
    s.initialize()
    s.fmu.doStep(0.0, 1e-3)
    warn(s)
    assert {"logCalls", "logStep", "logStatusWarning"} <= set(categories(s))
    s.free()


def test_switch_single_categories(toy_dir):
    s = Slave(toy_dir, logging_on=False)
    s.fmu.setDebugLogging(True, ["logCalls"])
    s.initialize()
    assert set(categories(s)) == {"logCalls"}
    assert any("fmi2ExitInitializationMode" in m[3] for m in s.messages)
    s.fmu.setDebugLogging(True, ["logStep"])
    s.fmu.setDebugLogging(False, ["logCalls"])
    n = len(s.messages)
    s.fmu.doStep(0.0, 1e-3)
    assert categories(s, n) == ["logStep"]
    s.free()


def test_all_on_then_all_off(toy_dir):
    s = Slave(toy_dir, logging_on=False)
    s.fmu.setDebugLogging(True, [])
    s.initialize()
    s.fmu.doStep(0.0, 1e-3)
    assert {"logCalls", "logStep"} <= set(categories(s))
    s.fmu.setDebugLogging(False, [])
    n = len(s.messages)
    assert status(s.fmu.doStep, 0.0, 1e-3) == ERROR  # even the error is silent now
    assert s.messages[n:] == []
    s.free()


def test_error_category_can_be_switched_off(toy_dir):
    s = Slave(toy_dir)
    s.fmu.setDebugLogging(False, ["logStatusError"])
    assert status(s.fmu.doStep, 0.0, 1e-3) == ERROR
    assert s.messages == []
    s.free()


def test_unknown_category_refused(toy_dir):
    s = Slave(toy_dir)
    assert status(s.fmu.setDebugLogging, True, ["logEverything"]) == ERROR
    assert 'unknown log category "logEverything"' in s.last_error()
    s.free()


def test_percent_in_messages_survives_a_plain_logger(toy_dir):
    """The FMU formats its text itself; the logger's format argument has '%' doubled."""
    s = Slave(toy_dir)
    assert status(s.fmu.setDebugLogging, True, ["100%"]) == ERROR
    assert '"100%%"' in s.last_error()
    s.free()
