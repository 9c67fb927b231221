"""Log categories, for every API: declared in modelDescription.xml and honoured by
SetDebugLogging.

``loggingOn`` at instantiation switches on errors and warnings only (FMI 2.0.x, section 2.1.5:
"The FMU enable/disables LogCategories which are useful for debugging according to this argument.
Which LogCategories the FMU sets is unspecified."; FMI 3.0 the same); the per-call, per-step and
per-event categories need SetDebugLogging (with no categories: "all debug messages shall be
output").  Masters such as libcosim instantiate with ``loggingOn = true`` and never call
SetDebugLogging; they do not pay for formatted messages at every step.
"""

from __future__ import annotations

from ctypes import byref, c_bool, c_char_p, c_int, c_size_t, c_void_p

from fmpy import read_model_description

from fmu_src.model_description import LOG_CATEGORIES
from harness import ERROR, OK, WARNING

DECLARED = ["logStatusError", "logStatusWarning", "logCalls", "logStep", "logEvents"]


def categories(slave, since: int = 0) -> list[str]:
    return [m[2] for m in slave.messages[since:]]


def debug_logging(slave, on: bool, names: list[str]) -> int:
    cats = (c_char_p * max(len(names), 1))(*[n.encode() for n in names])
    flag = c_int(on) if slave.version == 2 else c_bool(on)
    return slave("SetDebugLogging", flag, c_size_t(len(names)), cats if names else None)


def warn(slave) -> None:
    """Provoke one warning: a get of an FMU state into a pointer that is not one of its states."""
    garbage = c_void_p(0x1234)
    assert slave("GetFMUstate", byref(garbage)) == WARNING
    slave.free_state(garbage)


def provoke_error(slave) -> int:
    return slave.exit_init()  # illegal once initialised


def test_categories_declared(toy_dirs):
    for version in (2, 3):
        md = read_model_description(str(toy_dirs[version]))
        assert [c.name for c in md.logCategories] == DECLARED
        assert all(c.description for c in md.logCategories)
    assert [name for name, _ in LOG_CATEGORIES] == DECLARED


def test_logging_off_by_default_except_errors(make):
    s = make(logging_on=False)
    s.initialize()
    s.step(0.0, 1e-3)
    assert s.messages == []
    assert provoke_error(s) == ERROR
    assert categories(s) == ["logStatusError"]


def test_logging_on_at_instantiate_means_errors_and_warnings_only(make):
    s = make(logging_on=True)
    s.initialize()
    for k in range(3):
        s.step(k * 1e-3, 1e-3)
    s.get("pos")
    assert s.messages == []                      # no logCalls, no logStep
    warn(s)
    assert categories(s) == ["logStatusWarning"]
    assert provoke_error(s) == ERROR
    assert categories(s) == ["logStatusWarning", "logStatusError"]


def test_warnings_off_without_logging_on(make):
    s = make(logging_on=False)
    s.initialize()
    warn(s)
    assert s.messages == []


def test_set_debug_logging_with_no_categories_after_logging_on_gives_everything(make):
    s = make(logging_on=True)
    assert debug_logging(s, True, []) == OK
    s.initialize()
    s.step(0.0, 1e-3)
    warn(s)
    expected = {"logCalls", "logStatusWarning"} | ({"logStep"} if s.interface == "cs" else set())
    assert expected <= set(categories(s))


def test_switch_single_categories(make_cs):
    s = make_cs(logging_on=False)
    assert debug_logging(s, True, ["logCalls"]) == OK
    s.initialize()
    assert set(categories(s)) == {"logCalls"}
    assert any(s.f("ExitInitializationMode") in m[3] for m in s.messages)
    debug_logging(s, True, ["logStep"])
    debug_logging(s, False, ["logCalls"])
    n = len(s.messages)
    s.step(0.0, 1e-3)
    assert categories(s, n) == ["logStep"]


def test_all_on_then_all_off(make):
    s = make(logging_on=False)
    debug_logging(s, True, [])
    s.initialize()
    s.step(0.0, 1e-3)
    assert "logCalls" in set(categories(s))
    debug_logging(s, False, [])
    n = len(s.messages)
    assert provoke_error(s) == ERROR  # even the error is silent now
    assert s.messages[n:] == []


def test_error_category_can_be_switched_off(make):
    s = make()
    debug_logging(s, False, ["logStatusError"])
    assert provoke_error(s) == ERROR
    assert s.messages == []


def test_unknown_category_refused(make):
    s = make()
    assert debug_logging(s, True, ["logEverything"]) == ERROR
    assert 'unknown log category "logEverything"' in s.last_error()
    assert "logEvents" in s.last_error()


def test_percent_in_messages_survives_a_plain_logger(make):
    """The FMU formats its text itself; an FMI 2.0 logger's format argument has '%' doubled (the
    harness undoes it), an FMI 3.0 logger gets the plain text."""
    s = make()
    assert debug_logging(s, True, ["100%"]) == ERROR
    assert '"100%"' in s.last_error()


def test_two_instances_with_one_name_get_their_own_messages(make):
    a, b = make(name="twin"), make(name="twin")
    assert provoke_error(a) == ERROR
    assert len(a.messages) == 1 and b.messages == []
    assert debug_logging(b, True, ["logCalls"]) == OK
    b.initialize()
    assert len(a.messages) == 1 and b.messages
