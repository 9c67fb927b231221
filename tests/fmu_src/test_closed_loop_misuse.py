"""The runtime's misuse sequences over the closed-loop FMU (``fmu_src.closed_loop``), FMI 2.0 and
3.0 Co-Simulation: the forbidden calls of the state machine, unknown and NULL arguments,
computed variables written, fixed parameters after initialisation, values out of range or not
finite, a wrong token, bad steps, a step that overflows: each refused with an error status and a
message naming it, nothing changed.  The loop is the paper's arm under PD with trajectory inputs,
``q_d[2]`` limited to [-0.5, 0.5] rad, so it has inputs, fixed and tunable parameters of both
models, locals and states, and the loop's own ``h_control``.  The same sequences run once more in
a child Python under valgrind memcheck: no error and no lost block in the FMU's code.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
from ctypes import c_double, c_size_t
from pathlib import Path

import numpy as np
import pytest

from harness import CS_APIS, DISCARD, ERROR, OK, Instance, status, uints, unzip

#: The control period the instances run with (s), and the steps of these tests: one period.
H = 1e-3
LIMIT = (-0.5, 0.5)


#: Set by the memcheck test for its child: ``2=<folder>,3=<folder>``, the FMUs extracted there.
PREBUILT = "ARNN_COSIM_MISUSE_LOOP_DIRS"


@pytest.fixture(scope="module")
def loop_dirs(tmp_path_factory) -> dict[int, Path]:
    if os.environ.get(PREBUILT):
        return {int(k): Path(v) for k, v in (item.split("=", 1) for item in os.environ[PREBUILT].split(","))}
    from controller import fmu_spec
    from cosim.experiments.experiment import model_spec
    from fmu_src import build_fmu
    from fmu_src.closed_loop import closed_loop_spec

    spec = closed_loop_spec(model_spec("ManipulatorPlant"), fmu_spec.pd_spec(trajectory="inputs"),
                            input_limits={"q_d[2]": LIMIT})
    where = tmp_path_factory.mktemp("loop-fmus")
    return {v: unzip(build_fmu(spec, where / f"v{v}", fmi_version=v), tmp_path_factory.mktemp(f"loop{v}"))
            for v in (2, 3)}


@pytest.fixture(params=CS_APIS, ids=lambda a: f"fmi{a[0]}-{a[1]}")
def make(loop_dirs, request):
    made = []

    def factory(**kwargs) -> Instance:
        inst = Instance(loop_dirs[request.param[0]], *request.param, **kwargs)
        made.append(inst)
        return inst

    yield factory
    for inst in made:
        inst.free()


@pytest.fixture
def running(make):
    s = make(name="loop-under-test")
    s.initialize(h_control=H)
    return s


def test_misuse_a_read_before_initialisation_names_the_instance_and_the_state(make):
    s = make(name="loop-under-test")
    assert status(s.get, "q[1]") == ERROR
    name, stat, category, text = s.messages[-1]
    assert name == "loop-under-test" and stat == ERROR and category == "logStatusError"
    assert text.startswith(s.f("GetReal")) and "illegal call sequence" in text and "Instantiated" in text


def test_misuse_the_error_state_allows_only_getters_reset_and_free(running):
    assert running.set_status({"plant.payload": math.nan}) == ERROR
    assert running.enter_init() == ERROR
    assert "illegal call sequence" in running.last_error() and "Error" in running.last_error()
    assert status(running.get, "q[1]") == OK
    assert running.reset() == OK
    running.initialize(h_control=H)
    assert running.step(0.0, H) == OK


@pytest.mark.parametrize("case", ["unknown", "null", "component"])
def test_misuse_unknown_and_null_arguments(running, case):
    tail = (c_size_t(1),) if running.version == 3 else ()
    if case == "unknown":
        assert running("GetReal", uints([99999]), c_size_t(1), (c_double * 1)(), *tail) == ERROR
        assert "unknown value reference 99999" in running.last_error()
    elif case == "null":
        assert running("SetReal", None, c_size_t(1), (c_double * 1)(1.0), *tail) == ERROR
        assert "is NULL" in running.last_error()
    else:
        assert running.fn("Terminate")(None) == ERROR


@pytest.mark.parametrize("name, what", [("q[1]", "an output"), ("tau[2]", "an output"),
                                        ("controller.z1[1]", "an output"), ("plant.x[1]", "a state")])
def test_misuse_computed_variables_cannot_be_set(running, name, what):
    assert running.set_status({name: 0.0}) == ERROR
    named = name if running.version == 2 else name.split("[")[0]
    assert f"variable {named}" in running.last_error() and what in running.last_error()


def test_misuse_a_fixed_parameter_after_initialisation(running):
    assert running.set_status({"controller.L1[1]": 5.0}) == ERROR
    msg = running.last_error()
    assert "controller.L1" in msg and "fixed parameter" in msg and running.f("ExitInitializationMode") in msg


def test_tunable_parameters_of_both_models_are_set_between_steps(running):
    assert running.step(0.0, H) == OK
    running.set(**{"plant.payload": 1.6, "controller.max_internal_step": 5e-4})
    assert running.get("plant.payload", "controller.max_internal_step").tolist() == [1.6, 5e-4]


@pytest.mark.parametrize("name, value, range_text", [
    ("plant.m[1]", 0.0, "> 0"), ("controller.L1[3]", -1.0, "> 0"), ("h_control", 0.0, "> 0"),
    ("plant.max_internal_step", -1e-3, "> 0"), ("q_d[2]", 0.6, "in [-0.5, 0.5]"),
    ("q_d[2]", -0.7, "in [-0.5, 0.5]")])
def test_misuse_values_out_of_range_are_refused_with_the_range(make, name, value, range_text):
    s = make()
    assert s.set_status({name: value}) == ERROR
    msg = s.last_error()
    named = name if s.version == 2 else name.split("[")[0]
    assert f"variable {named}" in msg and f"must be {range_text}" in msg, msg


@pytest.mark.parametrize("name", ["q_d[1]", "qdd_d[3]", "plant.payload", "controller.max_internal_step"])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_misuse_non_finite_values_are_refused_and_change_nothing(running, name, bad):
    assert running.step(0.0, H) == OK
    watched = ("q_d[1]", "qdd_d[3]", "plant.payload", "controller.max_internal_step", "plant.x[1]", "tau[1]")
    before = running.get(*watched)
    assert running.set_status({name: bad}) == ERROR
    named = name if running.version == 2 else name.split("[")[0]
    assert f"variable {named}" in running.last_error() and "refused" in running.last_error()
    np.testing.assert_array_equal(running.get(*watched), before)


def test_misuse_a_refused_batch_changes_nothing(running):
    before = running.get("q_d[1]", "q_d[2]", "tau[1]")
    assert running.set_status({"q_d[1]": 0.2, "q_d[2]": 0.9}) == ERROR  # the second beyond its limit
    np.testing.assert_array_equal(running.get("q_d[1]", "q_d[2]", "tau[1]"), before)


@pytest.mark.parametrize("api", CS_APIS, ids=lambda a: f"fmi{a[0]}-{a[1]}")
def test_misuse_a_wrong_token_and_an_empty_name(loop_dirs, api):
    s = Instance(loop_dirs[api[0]], *api, name="wrong", instantiate=False)
    assert not s.instantiate(token="{not-the-guid}")
    assert f"{'GUID' if api[0] == 2 else 'instantiationToken'} mismatch" in s.last_error()
    assert not s.instantiate(name="")
    assert "instanceName must be a non-empty string" in s.last_error()


@pytest.mark.parametrize("h", [0.0, -H, math.nan, math.inf])
def test_misuse_non_positive_or_non_finite_steps(running, h):
    assert running.step(0.0, h) == ERROR
    assert "communicationStepSize" in running.last_error() and "> 0" in running.last_error()


def test_misuse_steps_off_the_communication_point_past_the_stop_time_or_not_a_multiple(make):
    s = make()
    s.initialize(stop_time=10 * H, h_control=H)
    assert s.step(0.0, H) == OK
    assert s.step(0.0, H) == ERROR
    assert "does not match the FMU time 0.001" in s.last_error()
    s = make()
    s.initialize(stop_time=10 * H, h_control=H)
    assert s.step(0.0, 2.5 * H) == ERROR
    assert "not a multiple of h_control" in s.last_error()
    s = make()
    s.initialize(stop_time=10 * H, h_control=H)
    assert s.step(0.0, 10 * H) == OK  # ten periods in one step
    assert s.step(10 * H, H) == ERROR
    assert "stopTime" in s.last_error()


def test_misuse_a_step_whose_torque_overflows_is_discarded_and_keeps_the_state(running):
    """A finite desired position of 1e300 rad asks PD for 4801e300 N m: inf, so the plant's
    derivatives are not finite; the step is discarded, the state and time those before it."""
    assert running.step(0.0, H) == OK
    before = running.get(*[f"plant.x[{i}]" for i in range(1, 7)])
    running.set(**{"q_d[1]": 1e300})
    assert running.step(H, H) == DISCARD
    assert "non-finite" in running.messages[-1][3]
    np.testing.assert_array_equal(running.get(*[f"plant.x[{i}]" for i in range(1, 7)]), before)
    assert running.time() == H
    assert running.step(H, H) == ERROR


def test_misuse_terminated_allows_only_getters(running):
    assert running.step(0.0, H) == OK
    assert running.terminate() == OK
    assert status(running.get, "q[1]") == OK
    assert running.step(H, H) == ERROR
    assert running.set_status({"q_d[1]": 0.1}) == ERROR


#: (state, call) pairs the Co-Simulation state machine forbids (as in test_runtime_errors).
FORBIDDEN = [("Instantiated", "get"), ("Instantiated", "exit_init"), ("Instantiated", "step"),
             ("InitializationMode", "enter_init"), ("InitializationMode", "step"),
             ("InitializationMode", "terminate"), ("Stepping", "enter_init"), ("Stepping", "exit_init"),
             ("Terminated", "step"), ("Terminated", "set"), ("Terminated", "terminate"),
             ("Terminated", "exit_init"), ("Stepping", "set_time"), ("Stepping", "event_update")]


@pytest.mark.parametrize("state, call", FORBIDDEN)
def test_misuse_forbidden_calls_of_the_state_machine(make, state, call):
    s = make(name="machine")
    if state != "Instantiated":
        s.setup(0.0)
        s.set(h_control=H)
        assert s.enter_init() == OK
    if state in ("Stepping", "Terminated"):
        assert s.exit_init() == OK
    if state == "Terminated":
        assert s.terminate() == OK
    calls = {
        "get": lambda: s.get_status("q[1]")[0],
        "set": lambda: s.set_status({"q_d[1]": 0.1}),
        "exit_init": s.exit_init,
        "enter_init": s.enter_init,
        "step": lambda: s.step(0.0, H),
        "terminate": s.terminate,
        "set_time": lambda: s("SetTime", c_double(0.0)),
        "event_update": lambda: s.new_discrete_states()[0],
    }
    assert calls[call]() == ERROR
    msg = s.last_error()
    assert "illegal call sequence: the call is not allowed in state" in msg or "not supported" in msg, msg
    assert s.messages[-1][0] == "machine"


def test_misuse_control_an_instance_left_unfreed(loop_dirs):
    """Only in the memcheck child: one FMI 3.0 instance never freed, its address forgotten, so
    memcheck must report its blocks lost in the FMU's code (the parent checks it finds them: its
    search through the FMU's binary works)."""
    if not os.environ.get(PREBUILT):
        pytest.skip("the memcheck test's control: runs only in its child")
    inst = Instance(loop_dirs[3], 3, "cs", name="control")
    assert inst.c
    inst.c = None  # the only reference to the instance, dropped


@pytest.mark.slow
def test_misuse_sequences_leave_no_memory_error_or_leak_in_the_fmu_under_valgrind(loop_dirs):
    """This module's misuse sequences (both versions) in a child Python under memcheck, on the
    FMUs built here.  Python and NumPy have memcheck reports of their own (their allocators,
    caches kept until exit), so the test counts the reports whose stack passes through the FMU's
    binary: invalid reads or writes, uses of uninitialised values, and blocks definitely or
    indirectly lost that the FMU allocated; there must be none."""
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind): the memcheck run needs it")
    env = {**os.environ, PREBUILT: ",".join(f"{v}={d}" for v, d in loop_dirs.items()), "PYTHONMALLOC": "malloc"}
    proc = subprocess.run(
        ["valgrind", "--tool=memcheck", "--leak-check=full", "--show-leak-kinds=definite,indirect",
         "--num-callers=30", sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-x",
         __file__, "-k", "misuse and not valgrind"],
        capture_output=True, text=True, timeout=3000, env=env, cwd=Path(__file__).resolve().parents[2])
    assert proc.returncode == 0 and " passed" in proc.stdout, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert re.search(r"\b9\d passed", proc.stdout), proc.stdout[-500:]
    binaries = {p.name for d in loop_dirs.values() for p in Path(d).glob("binaries/*/*.so")}
    records = [r for r in re.split(r"\n==\d+== \n", proc.stderr) if any(b in r for b in binaries)]
    errors = [r for r in records if "Invalid" in r or "uninitialised" in r]
    assert errors == [], "\n".join(errors)[:6000]
    # the lost blocks in the FMU: exactly the control's instance (one block lost directly, what
    # it owns indirectly), all from its instantiation
    lost = [r for r in records if "definitely lost" in r or "indirectly lost" in r]
    direct = [r for r in lost if "definitely lost" in r]
    assert len(direct) == 1 and re.search(r"in 1 blocks are definitely lost", direct[0]), "\n".join(lost)[:6000]
    assert all("fmi3InstantiateCoSimulation" in r for r in lost), "\n".join(lost)[:6000]
