"""The closed-loop FMU (plant and controller in one, ``fmu_src.closed_loop``) against the master.

Its control period calls the plant's and the controller's generated functions as their FMUs'
runtime does under the master, so its run equals the master's run of the two FMUs bit for bit:
Gauss-Seidel (the paper's ARNN at 1e-5 s, the servo ARNN at 1 ms, each over 10 s with the payload
step, every communication point compared) and
Jacobi (the torque the plant receives).  FMU states continue bit for bit, FMI 3.0 computes what
FMI 2.0 does, a step that is not a multiple of ``h_control`` is refused with a message.
"""

from __future__ import annotations

from ctypes import byref
from pathlib import Path

import numpy as np
import pytest

from controller import fmu_spec
from controller.parameters import ParameterSet
from controller.servo import servo_parameters
from cosim import CoSimulation
from cosim.experiments.experiment import model_spec
from cosim.experiments.scenarios import PAYLOAD_STEP
from cosim.master.connections import connect_vectors
from cosim.master.events import ParameterEvent
from fmu_src.closed_loop import closed_loop_spec
from fmu_src.errors import SpecError
from tests.shared_fmus import FMU_CACHE, build_test_fmu

fmpy = pytest.importorskip("fmpy")
import fmpy.validation  # noqa: E402
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, defaultCallbacks  # noqa: E402

N = 3
MEASURED = [f"{b}[{i}]" for b in ("q", "qd") for i in range(1, N + 1)]
TAU = [f"tau[{i}]" for i in range(1, N + 1)]
CONNECTIONS = connect_vectors("plant", "controller", ["q", "qd"], N) + connect_vectors("controller", "plant", ["tau"], N)


def _fmus(controller_spec, scheme="gauss-seidel", folder=FMU_CACHE):
    plant = model_spec("ManipulatorPlant")
    return (build_test_fmu(plant, folder), build_test_fmu(controller_spec, folder),
            build_test_fmu(closed_loop_spec(plant, controller_spec, scheme=scheme), folder))


#: The servo design's FMUs apart from the default ones of the same identifiers (a folder holds
#: one FMU per identifier, so the two would rebuild each other in turn).
SERVO_DESIGN_FMUS = FMU_CACHE / "servo-design"


@pytest.fixture(scope="module")
def arnn():
    return _fmus(model_spec("ARNNController"))


@pytest.fixture(scope="module")
def pd_jacobi():
    return _fmus(model_spec("PDController"), "jacobi")


def _servo_spec(h):
    ps = ParameterSet.default("ARNNServoController").replace(**servo_parameters(h, controller="ARNNServoController"))
    return fmu_spec.arnn_spec(servo=True, params=ps)


def master_run(plant, controller, h, t_stop, scheme="gauss-seidel", events=()):
    """q, qd and the torque the plant receives, every communication point, from the master."""
    with CoSimulation({"plant": plant, "controller": controller}, CONNECTIONS) as sim:
        r = sim.run(h=h, t_stop=t_stop, scheme=scheme, record=[f"plant.{v}" for v in MEASURED + TAU],
                    events=events)
    assert r.divergence is None
    return np.column_stack([r[f"plant.{v}"] for v in MEASURED + TAU])


def member_run(loop, h, t_stop, events=()):
    """The same rows from the master's run of the loop FMU as its one member (``robot``)."""
    with CoSimulation({"robot": loop}, [], {"robot": {"h_control": h}}) as sim:
        r = sim.run(h=h, t_stop=t_stop, record=[f"robot.{v}" for v in MEASURED + TAU], events=events)
    assert r.divergence is None
    return np.column_stack([r[f"robot.{v}"] for v in MEASURED + TAU])


class Loop:
    """The closed-loop FMU in FMPy's FMI 2.0 slave, its log captured."""

    def __init__(self, path, h, t_stop=None, name="loop"):
        self.md = fmpy.read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[str] = []
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda c, i, s, cat, msg: self.messages.append(msg.decode("utf-8", "replace")))
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(self._callbacks))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=fmpy.extract(str(path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0, stopTime=t_stop)
        self.set({"h_control": h})
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.h = h

    def set(self, values):
        self.fmu.setReal([self.vr[k] for k in values], list(values.values()))

    def get(self, names):
        return np.array(self.fmu.getReal([self.vr[k] for k in names]))

    def run(self, k0, k1, changes=None):
        """Rows of q, qd, tau at the points k0 .. k1 (steps k0 .. k1 - 1 taken)."""
        rows = []
        for k in range(k0, k1 + 1):
            if changes and k in changes:
                self.set(changes[k])
            rows.append(self.get(MEASURED + TAU))
            if k < k1:
                self.fmu.doStep(k * self.h, self.h)
        return np.array(rows)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def loop_run(path, h, t_stop, changes=None):
    loop = Loop(path, h, t_stop)
    try:
        return loop.run(0, round(t_stop / h), changes)
    finally:
        loop.close()


#: The payload step of the paper's parameter-variation scenario (time in s, mass in kg).
T_PAYLOAD, PAYLOAD = PAYLOAD_STEP
T_STOP = 10.0


def test_arnn_loop_fmu_equals_the_master_gauss_seidel_run_bit_for_bit_for_10_s_with_the_payload(arnn):
    """The paper's ARNN at h = 1e-5 s over the paper's 10 s with +1.6 kg at 5 s: every one of
    the 1e6 + 1 communication points of q, qd and tau equal (the master's compiled stepper runs
    both, about 1.5 s each)."""
    plant, controller, loop = arnn
    h = 1e-5
    expected = master_run(plant, controller, h, T_STOP,
                          events=[ParameterEvent(T_PAYLOAD, "plant", "payload", PAYLOAD)])
    got = member_run(loop, h, T_STOP, events=[ParameterEvent(T_PAYLOAD, "robot", "plant.payload", PAYLOAD)])
    assert got.shape == (round(T_STOP / h) + 1, 3 * N)
    np.testing.assert_array_equal(got, expected)
    # the step changed the run: without it the rows differ after 5 s
    k = round(T_PAYLOAD / h)
    assert not np.array_equal(member_run(loop, h, T_STOP)[k + 10:], got[k + 10:])
    # and the master's stepping of the loop FMU is FMPy's (the first 0.05 s, 5000 steps)
    np.testing.assert_array_equal(loop_run(loop, h, 0.05), got[:5001])


def test_servo_arnn_loop_fmu_equals_the_master_at_1_ms_for_10_s_with_the_payload_step():
    plant, controller, loop = _fmus(_servo_spec(1e-3), folder=SERVO_DESIGN_FMUS)
    h = 1e-3
    k_payload = round(T_PAYLOAD / h)
    expected = master_run(plant, controller, h, T_STOP,
                          events=[ParameterEvent(T_PAYLOAD, "plant", "payload", PAYLOAD)])
    got = loop_run(loop, h, T_STOP, {k_payload: {"plant.payload": PAYLOAD}})
    assert got.shape == (round(T_STOP / h) + 1, 3 * N)
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(
        member_run(loop, h, T_STOP, events=[ParameterEvent(T_PAYLOAD, "robot", "plant.payload", PAYLOAD)]), expected)
    # the step changed the run: without it the two differ after 5 s
    assert not np.array_equal(loop_run(loop, h, T_STOP)[k_payload + 10:], got[k_payload + 10:])


def test_jacobi_loop_fmu_equals_the_master_jacobi_run_bit_for_bit(pd_jacobi):
    plant, controller, loop = pd_jacobi
    expected = master_run(plant, controller, 1e-4, 0.5, scheme="jacobi")
    np.testing.assert_array_equal(loop_run(loop, 1e-4, 0.5), expected)
    assert not np.array_equal(expected, master_run(plant, controller, 1e-4, 0.5))  # Jacobi is not GS


def test_loop_fmus_validate_and_fmi3_computes_what_fmi2_does(arnn, fmu_cache):
    assert fmpy.validation.validate_fmu(str(arnn[2])) == []
    plant = model_spec("ManipulatorPlant")
    spec = closed_loop_spec(plant, model_spec("PDController"))
    from fmu_src import build_fmu

    fmi2 = build_test_fmu(spec)
    fmi3 = build_fmu(spec, fmu_cache / "fmi3", fmi_version=3)
    assert fmpy.validation.validate_fmu(str(fmi3)) == []
    a = fmpy.simulate_fmu(str(fmi2), stop_time=0.02, step_size=1e-5, output_interval=1e-5,
                          output=MEASURED + TAU)
    b = fmpy.simulate_fmu(str(fmi3), stop_time=0.02, step_size=1e-5, output_interval=1e-5,
                          output=["q", "qd", "tau"])
    np.testing.assert_array_equal(np.column_stack([a[v] for v in MEASURED + TAU]),
                                  np.column_stack([b["q"], b["qd"], b["tau"]]))


def test_loop_fmu_names_every_parameter_and_signal(arnn):
    md = fmpy.read_model_description(str(arnn[2]))
    by = {v.name: v for v in md.modelVariables}
    for name in ("plant.m[3]", "plant.payload", "controller.L2[1]", "controller.k_M",
                 "h_control", "plant.max_internal_step", "controller.max_internal_step"):
        assert by[name].causality == "parameter", name
    for name in (*MEASURED, *TAU):
        assert by[name].causality == "output", name
    for name in ("controller.z1[1]", "controller.z2[3]", "controller.W_norm_M", "plant.energy"):
        assert by[name].causality == "local", name
    assert by["plant.payload"].variability == "tunable"
    assert "integrator" not in by and "max_internal_step" not in by


def test_state_get_set_and_serialisation_continue_bit_for_bit(arnn):
    h = 1e-5
    loop = Loop(arnn[2], h)
    other = Loop(arnn[2], h, name="other")
    try:
        loop.run(0, 200)
        state = loop.fmu.getFMUstate()
        blob = loop.fmu.serializeFMUstate(state)
        first = loop.run(200, 700)
        loop.set({"controller.max_internal_step": 1e-6})  # moved on: another state
        loop.fmu.setFMUstate(state)
        np.testing.assert_array_equal(loop.run(200, 700), first)
        other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
        np.testing.assert_array_equal(other.run(200, 700), first)
        loop.fmu.freeFMUstate(state)
    finally:
        loop.close()
        other.close()


def test_a_step_of_several_periods_and_a_step_that_is_not_a_multiple(arnn):
    h = 1e-5
    single, multi = Loop(arnn[2], h), Loop(arnn[2], h, name="multi")
    try:
        single.run(0, 100)
        multi.fmu.doStep(0.0, 100 * h)  # 100 control periods (fmpy raises on a status other than OK)
        # the periods of one doStep start at t + j (100 h) / 100, a few ulp from the k h of single
        # steps, and the controller reads its time: agreement to rounding, not bit for bit
        np.testing.assert_allclose(multi.get(MEASURED + TAU), single.get(MEASURED + TAU),
                                   rtol=1e-12, atol=1e-12)
        with pytest.raises(Exception, match="status 3"):  # fmi2Error
            multi.fmu.doStep(100 * h, 2.5 * h)
        assert any("not a multiple of h_control" in m for m in multi.messages), multi.messages[-3:]
    finally:
        single.close()
        multi.fmu.freeInstance()


def test_a_loop_whose_controller_measures_what_the_plant_does_not_hold_is_refused():
    plant = model_spec("ManipulatorPlant")
    ctrl = model_spec("PDController")
    with pytest.raises(SpecError, match="scheme"):
        closed_loop_spec(plant, ctrl, scheme="newton")
    with pytest.raises(SpecError, match="closed loop is made of two models"):
        closed_loop_spec(closed_loop_spec(plant, ctrl), ctrl)


def test_export_fmu_refuses_unknown_names_with_what_to_give(capsys):
    from cosim.commands.cli import main

    assert main(["export-fmu", "--controller", "foo"]) != 0
    assert "give one of arnn" in capsys.readouterr().err
    assert main(["export-fmu", "--urdf", "missing.urdf"]) != 0
    assert "no such file" in capsys.readouterr().err
    assert main(["export-fmu", "--robot", "ur55"]) != 0
    err = capsys.readouterr().err
    assert "'ur55' is not a robot" in err and "--urdf FILE" in err


def test_the_master_runs_the_loop_fmu_as_one_member(arnn):
    """No connections, one instance: the master's compiled loop steps it as FMPy's slave does."""
    h, t_stop = 1e-5, 0.01
    with CoSimulation({"robot": arnn[2]}, [], {"robot": {"h_control": h, "plant.d_amp[1]": 0.5}},
                      stepper="fast") as sim:
        r = sim.run(h=h, t_stop=t_stop, record=[f"robot.{v}" for v in MEASURED + TAU])
    assert r.metadata["stepper"] == "fast"
    loop = Loop(arnn[2], h, t_stop)
    try:
        loop.set({"plant.d_amp[1]": 0.5})
        expected = loop.run(0, round(t_stop / h))
    finally:
        loop.close()
    np.testing.assert_array_equal(np.column_stack([r[f"robot.{v}"] for v in MEASURED + TAU]), expected)


def test_a_desired_position_beyond_its_limit_is_refused_with_its_name(fmu_cache):
    spec = closed_loop_spec(model_spec("ManipulatorPlant"), fmu_spec.pd_spec(trajectory="inputs"),
                            input_limits={"q_d[2]": (-0.5, 0.5)})
    loop = Loop(build_test_fmu(spec, FMU_CACHE / "input-limits"), 1e-3)  # apart from the unlimited one
    try:
        loop.set({"q_d[2]": 0.4})
        with pytest.raises(Exception, match="status 3"):
            loop.set({"q_d[2]": 0.6})
        assert any("q_d[2]" in m and "0.5" in m for m in loop.messages), loop.messages[-3:]
    finally:
        loop.fmu.freeInstance()
    with pytest.raises(SpecError, match="not inputs of the loop"):
        closed_loop_spec(model_spec("ManipulatorPlant"), model_spec("PDController"), input_limits={"q_d[1]": (-1, 1)})


def test_driven_by_a_spline_the_loop_tracks_it_as_the_builtin_trajectory_is_tracked():
    """The servo ARNN at 1 ms as one FMU with trajectory inputs, fed a cubic spline through
    samples of another path every 0.2 s (values and the spline's own derivatives), tracks it as
    closely as the same loop tracks its built-in sinusoid: the RMS of z1 = q_d - q over the last
    two seconds within a factor of two (both are set by the same gains and sampling period;
    measured 2.17e-3 rad for the spline, 5.22e-3 rad for the sinusoid)."""
    from scipy.interpolate import CubicSpline

    h, t_stop = 1e-3, 5.0
    design = servo_parameters(h, controller="ARNNServoController")
    ps = ParameterSet.default("ARNNServoController").replace(**design)
    plant = model_spec("ManipulatorPlant")
    builtin = build_test_fmu(closed_loop_spec(plant, fmu_spec.arnn_spec(servo=True, params=ps)), SERVO_DESIGN_FMUS)
    inputs = build_test_fmu(closed_loop_spec(plant, fmu_spec.arnn_spec(servo=True, params=ps, trajectory="inputs")),
                            SERVO_DESIGN_FMUS)
    knots = np.arange(0.0, t_stop + 0.4, 0.2)
    path = np.column_stack([0.8 * np.sin(1.2 * knots) * np.exp(-0.05 * knots),
                            0.4 * np.sin(1.7 * knots + 0.5) - 0.2, 0.6 * np.cos(0.9 * knots) - 0.6])
    spline = CubicSpline(knots, path, bc_type="clamped")
    z1 = [f"controller.z1[{i}]" for i in range(1, N + 1)]
    desired = [f"{b}[{i}]" for b in ("q_d", "qd_d", "qdd_d") for i in range(1, N + 1)]
    errors = {}
    for key, path_fmu in (("builtin", builtin), ("spline", inputs)):
        loop = Loop(path_fmu, h, t_stop)
        rows = []
        try:
            for k in range(round(t_stop / h)):
                t = k * h
                if key == "spline":
                    loop.set(dict(zip(desired, np.concatenate([spline(t), spline(t, 1), spline(t, 2)]))))
                    assert np.allclose(loop.get(z1), spline(t) - loop.get(MEASURED[:N]), rtol=0, atol=1e-15)
                rows.append(loop.get(z1))
                loop.fmu.doStep(t, h)
        finally:
            loop.close()
        tail = np.array(rows)[round(3.0 / h):]
        errors[key] = float(np.sqrt(np.mean(tail ** 2)))
    assert 0.0 < errors["spline"] <= 2.0 * errors["builtin"], errors


@pytest.mark.slow
@pytest.mark.parametrize("version", [2, 3])
def test_loop_fmu_life_cycles_leak_nothing_under_valgrind(tmp_path, fmu_cache, version):
    """The runtime's life-cycle driver (tests/fmu_src/c/lifecycle_driver.c: a refused token, a
    refused NaN input, steps of 1e-3 s = 100 periods, directional derivatives, FMU states and a
    corrupted blob) under memcheck, on the PD loop with trajectory inputs (the driver sets the
    first input array)."""
    import shutil
    import subprocess
    import zipfile

    from fmu_src import build_fmu
    from fmu_src.fmi_headers import headers_dir

    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind): the leak test needs memcheck")
    driver = tmp_path / "lifecycle_driver"
    source = Path(__file__).resolve().parents[1] / "fmu_src" / "c" / "lifecycle_driver.c"
    subprocess.run(["gcc", "-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-I", str(headers_dir()),
                    str(source), "-o", str(driver), "-ldl", "-lm"], check=True)
    spec = closed_loop_spec(model_spec("ManipulatorPlant"), fmu_spec.pd_spec(trajectory="inputs"))
    fmu = build_fmu(spec, fmu_cache / f"fmi{version}", fmi_version=version)
    where = tmp_path / "fmu"
    zipfile.ZipFile(fmu).extractall(where)
    md = fmpy.read_model_description(str(fmu))
    by = {v.name: v for v in md.modelVariables}
    folder = "linux64" if version == 2 else "x86_64-linux"
    first_in, first_out = ("q_d[1]", "q[1]") if version == 2 else ("q_d", "q")
    n_x = len(spec.states)
    cycles = 100
    proc = subprocess.run(
        ["valgrind", "--tool=memcheck", "--leak-check=full", "--show-leak-kinds=all", "--errors-for-leak-kinds=all",
         "--error-exitcode=99", str(driver), str(version), "cs",
         str(where / "binaries" / folder / f"{spec.model_identifier}.so"), md.guid,
         str(by[first_in].valueReference), str(N), str(by[first_out].valueReference), str(N), str(n_x), "0",
         str(cycles)], capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    assert f"cycles={cycles} live_blocks=0 errors_logged={3 * cycles}" in proc.stdout, proc.stdout
    assert "ERROR SUMMARY: 0 errors" in proc.stderr and "All heap blocks were freed" in proc.stderr


def _container(plant_fmu, controller_fmu, h, folder, payload_input=False):
    """FMPy's container FMU of the two FMUs (``fmpy.container_fmu``, FMI 3.0): outputs q, qd, tau,
    connections plant -> controller first (its fixed internal step then runs them in
    Gauss-Seidel order), and the fix it needs: the FMI 2.0 components' connections are typed
    ``Real`` in its ``container.json``, which its runtime instantiates only as ``Float64``.
    Its limits, beside the loop FMU: a fixed internal step, no FMU state, no directional
    derivatives, only the variables mapped here, Co-Simulation only, and a modelDescription
    without ModelStructure (``fmpy validate`` reports those two problems)."""
    import json
    import shutil
    import uuid
    import zipfile

    from fmpy.container_fmu import Configuration
    from fmpy.container_fmu.cli import create_container_fmu
    from fmpy.container_fmu.config import Component, Connection
    from fmpy.model_description import CoSimulation as CoSimulationType
    from fmpy.model_description import ModelDescription, ModelVariable

    plant = Component("plant", Path(plant_fmu), fmpy.read_model_description(str(plant_fmu)))
    ctrl = Component("controller", Path(controller_fmu), fmpy.read_model_description(str(controller_fmu)))
    pv = {v.name: v for v in plant.modelDescription.modelVariables}
    cv = {v.name: v for v in ctrl.modelDescription.modelVariables}
    md = ModelDescription(fmiVersion="3.0", modelName="container", instantiationToken="{" + str(uuid.uuid4()) + "}")
    md.coSimulation = CoSimulationType(modelIdentifier="container_fmu")
    md.coSimulation.fixedInternalStepSize = h
    md.modelVariables.append(ModelVariable(name="time", type="Float64", causality="independent",
                                           variability="continuous"))
    mappings = {}
    for name in MEASURED + TAU:
        v = ModelVariable(name=name, type="Float64", causality="output", variability="continuous",
                          initial="calculated")
        md.modelVariables.append(v)
        mappings[v] = [(plant, pv[name])] if name in MEASURED else [(ctrl, cv[name])]
    if payload_input:  # the plant's tunable payload, set through the container between steps
        v = ModelVariable(name="payload", type="Float64", causality="input", variability="continuous")
        v.start = "0.0"
        md.modelVariables.append(v)
        mappings[v] = [(plant, pv["payload"])]
    connections = [Connection(plant, [pv[v] for v in MEASURED], ctrl, [cv[v] for v in MEASURED]),
                   Connection(ctrl, [cv[v] for v in TAU], plant, [pv[v] for v in TAU])]
    unzip = folder / "unzip"
    unzip.mkdir(parents=True)
    raw = folder / "raw.fmu"
    create_container_fmu(Configuration(parallelDoStep=False, modelDescription=md, components=[plant, ctrl],
                                       connections=connections, variableMappings=mappings), unzip, raw)
    fixed = folder / "Container.fmu"
    with zipfile.ZipFile(raw) as zin, zipfile.ZipFile(fixed, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/container.json":
                config = json.loads(data)
                assert {c["variableType"] for c in config["connections"]} == {"Real"}
                for c in config["connections"]:
                    c["variableType"] = "Float64"
                data = json.dumps(config).encode()
            zout.writestr(item, data)
    shutil.rmtree(unzip)
    return fixed


@pytest.mark.parametrize("controller, h, t_stop", [("PDController", 5e-4, 0.5), ("ARNNController", 1e-5, 0.02)])
def test_fmpy_container_of_the_two_fmus_agrees_with_the_master_and_the_loop_fmu(tmp_path, controller, h, t_stop):
    plant_fmu, controller_fmu, loop = _fmus(model_spec(controller))
    container = _container(plant_fmu, controller_fmu, h, tmp_path)
    problems = fmpy.validation.validate_fmu(str(container))
    assert len(problems) == 2 and all("ModelStructure" in p for p in problems), problems
    r = fmpy.simulate_fmu(str(container), stop_time=t_stop, step_size=h, output_interval=h,
                          output=MEASURED + TAU, validate=False)
    from_container = np.column_stack([r[v] for v in MEASURED + TAU])
    np.testing.assert_array_equal(from_container, master_run(plant_fmu, controller_fmu, h, t_stop))
    np.testing.assert_array_equal(from_container, loop_run(loop, h, t_stop))


@pytest.mark.parametrize("law", ["servo ARNN at 1 ms", "paper's ARNN at 1e-5 s"])
def test_fmpy_container_agrees_with_the_master_over_10_s_with_the_payload_step(tmp_path, law, arnn):
    """The container of the two FMUs, the payload mapped as a container input and set before the
    step from 5 s (as the master's event is), every point of the 10 s equal to the master's
    Gauss-Seidel run (and so to the loop FMU's, the tests above): the servo ARNN at 1 ms and the
    paper's ARNN at 1e-5 s (1e6 container steps, driven from Python: about a minute)."""
    from fmpy.fmi3 import FMU3Slave

    if law.startswith("servo"):
        plant_fmu, controller_fmu, _ = _fmus(_servo_spec(1e-3), folder=SERVO_DESIGN_FMUS)
        h = 1e-3
    else:
        plant_fmu, controller_fmu, _ = arnn
        h = 1e-5
    k_payload = round(T_PAYLOAD / h)
    container = _container(plant_fmu, controller_fmu, h, tmp_path, payload_input=True)
    md = fmpy.read_model_description(str(container), validate=False)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU3Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(container)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="container")
    slave.instantiate()
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    rows = np.empty((round(T_STOP / h) + 1, 3 * N))
    try:
        out = [vr[v] for v in MEASURED + TAU]
        for k in range(round(T_STOP / h) + 1):
            if k == k_payload:
                slave.setFloat64([vr["payload"]], [PAYLOAD])
            rows[k] = slave.getFloat64(out)
            if k < round(T_STOP / h):
                slave.doStep(k * h, h)
    finally:
        slave.terminate()
        slave.freeInstance()
    expected = master_run(plant_fmu, controller_fmu, h, T_STOP,
                          events=[ParameterEvent(T_PAYLOAD, "plant", "payload", PAYLOAD)])
    np.testing.assert_array_equal(rows, expected)


def test_directional_derivatives_of_the_loop_are_the_laws(fmu_cache):
    """PD inside, trajectory inputs: tau = L2 z2 + z1 with z1 = q_d - q, z2 = qd_d + L1 z1 - qd, so
    d tau_i / d q_d_j = (L2 L1 + 1) delta_ij = 4801 delta_ij and d tau_i / d qd_d_j = L2 delta_ij = 60
    at the paper's gains (exact: the law is linear, the derivative is evaluated, not differenced)."""
    spec = closed_loop_spec(model_spec("ManipulatorPlant"), fmu_spec.pd_spec(trajectory="inputs"))
    loop = Loop(build_test_fmu(spec), 1e-3)
    try:
        tau = [loop.vr[v] for v in TAU]
        for base, expected in (("q_d", 80.0 * 60.0 + 1.0), ("qd_d", 60.0)):
            known = [loop.vr[f"{base}[{i}]"] for i in range(1, N + 1)]
            for j in range(N):
                seed = [1.0 if i == j else 0.0 for i in range(N)]
                got = loop.fmu.getDirectionalDerivative(tau, known, seed)
                np.testing.assert_array_equal(got, np.array(seed) * expected)
    finally:
        loop.close()
