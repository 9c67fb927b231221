"""Log categories: declared in modelDescription.xml and honoured by fmi2SetDebugLogging."""

from __future__ import annotations

from fmpy import read_model_description

from fmu_src.model_description import LOG_CATEGORIES
from runtime_harness import ERROR, Slave, status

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
