"""The controller FMUs of the UR5 (6 joints) and the Panda (7): built from the arm's data, clean
under ``fmpy validate``, equal to the numpy references, and the closed loop of the robot scenario.

Built once per arm into ``build/test-fmus/<arm>`` (cached by spec hash; ``build/`` is not in
git), the folder :func:`cosim.experiments.robot_scenario.fmu_folder` gives in the tests' FMU
cache, where the gallery's UR5 example (its FMUs in ``<ARNN_COSIM_FMU_DIR>/ur5/``,
``build/test-fmus/ur5`` under ``tests/test_docs.py``) builds the same plant and servo designs:
one build serves both.  The plant, the ARNN's servo design (``ARNNServoController``, 438 / 581
states), PD and the exact-model backstepping re-tuned for 1 ms, and the paper's ARNN law
(``ARNNController``) at the arm's size.  On the shared 2-core machine the first build took about
8 minutes, most of it gcc (and the mingw cross build) on the servo ARNN's four-stage RK4 step:
2.5-3.5 minutes per arm; the paper's ARNN, whose weights step in closed form, 16 and 45 s.  The
RBFNN of 6 and 7 joints (1,590 and 2,555 weights) is tested symbolically here
(``test_robot_controllers.py``), to spare its 3 + 4.5 minutes of build; the UR5's alone as an FMU
in ``test_robot_rbfnn_fmu.py``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import fmpy
import fmpy.validation

from controller.reference import arnn_reference, backstepping_reference, pd_reference, rk4_held
from tests.shared_fmus import FMU_CACHE as CACHE, set_by_type

ROOT = Path(__file__).resolve().parents[2]
ROBOTS = ("ur5", "panda")
SERVO = ("ARNNServoController", "PDServoController", "BacksteppingServoController")
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def robot_fmus():
    """``name -> (scenario, {role: fmu path})``, each arm built on first use."""
    plant = pytest.importorskip("plant")
    from fmu_src import build_fmu

    from controller.fmu_spec import arnn_spec
    from controller.robot_tracking import tracking_scenario
    from cosim.experiments.robot_scenario import fmu_folder

    built: dict[str, tuple] = {}

    def get(name: str):
        if name not in built:
            try:
                chain = plant.robot(name)
            except plant.ConfigurationError as e:
                pytest.skip(str(e))
            sc = tracking_scenario(chain)
            specs = sc.specs()
            specs["ARNNController"] = arnn_spec(arm=sc.chain)
            built[name] = (sc, {role: Path(build_fmu(spec, fmu_folder(CACHE, chain))) for role, spec in specs.items()})
        return built[name]

    return get


@pytest.mark.parametrize("name", ROBOTS)
def test_every_fmu_of_the_arm_passes_fmpy_validate(robot_fmus, name):
    sc, fmus = robot_fmus(name)
    for role, path in fmus.items():
        assert fmpy.validation.validate_fmu(str(path)) == [], role
        md = fmpy.read_model_description(str(path))
        inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        assert len(inputs) == (sc.n if role == "plant" else 2 * sc.n), role


def _instance(path: Path, values: dict[str, float]):
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="controller")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    set_by_type(fmu, md, values)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, vr


def _names(base: str, n: int) -> list[str]:
    return [f"{base}[{i}]" for i in range(1, n + 1)]


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("controller", SERVO + ("ARNNController",))
def test_fmu_equals_numpy_reference_step_by_step(robot_fmus, rng, name, controller):
    """300 steps of 1 ms with held inputs near the reference (0.005 rad, 0.05 rad/s off it): every
    output at every sample, and every state after every step from the FMU's own state at its start.

    Tolerance 1e-12 of the largest magnitude (with a floor of 1): the generated C and numpy evaluate
    the same sums in different orders, a few ulp on values of at most ~1e3 (a few hundred N m,
    weights of order 10), and one step never compounds them; the state is restarted from the FMU's
    at every step, so a branch the two take differently (a torque exactly at its limit, which
    random inputs reach with probability ~1e-12) would show as a failure of one step, not a drift.
    """
    from controller.parameters import ParameterSet

    sc, fmus = robot_fmus(name)
    n = sc.n
    if controller == "ARNNController":
        ps = ParameterSet.default("ARNNController", n).replace(**sc.trajectory)
    else:
        ps = sc.parameter_set(controller)
    P = {k: ps[k] for k, _ in ps.values}
    if controller.startswith("Backstepping"):
        model = {k: (lambda *a, _f=getattr(sc.model, k): np.asarray(_f(*a)).reshape(_f.size_out(0))) for k in "MCGF"}
        ref = lambda t, x, q, qd, P_: backstepping_reference(t, x, q, qd, P_, model)  # noqa: E731
    elif controller.startswith("PD"):
        ref = pd_reference
    else:
        ref = arnn_reference
    fmu, vr = _instance(fmus[controller], ps.flat())
    from controller.arnn import state_names
    states = list(state_names(n, servo=controller == "ARNNServoController")) if controller.startswith("ARNN") else []
    from controller.arnn import SIGNALS as ARNN_SIGNALS
    from controller.backstepping import SIGNALS as BS_SIGNALS
    from controller.pd import SIGNALS as PD_SIGNALS

    signals = ARNN_SIGNALS if controller.startswith("ARNN") else (
        BS_SIGNALS if controller.startswith("Backstepping") else PD_SIGNALS)
    out_names = [nm for s in signals for nm in (_names(s.name, n) if s.size == "joint" else [s.name])]
    o, a, w, ph = (np.array(sc.trajectory[k]) for k in ("traj_offset", "traj_amplitude", "traj_omega", "traj_phase"))
    h, worst_y, worst_x, largest, saturated, free = 1e-3, 0.0, 0.0, 0.0, 0, 0
    try:
        for k in range(300):
            t = k * h
            q = o + a * np.sin(w * t + ph) + rng.normal(0, 0.005, n)
            qd = a * w * np.cos(w * t + ph) + rng.normal(0, 0.05, n)
            fmu.setReal([vr[x] for x in _names("q", n) + _names("qd", n)], list(np.r_[q, qd]))
            y = np.array(fmu.getReal([vr[x] for x in out_names]))
            x = np.array(fmu.getReal([vr[s] for s in states])) if states else np.zeros(0)
            _, sig = ref(t, x, q, qd, P)
            y_ref = np.concatenate([np.atleast_1d(sig[s.name]) for s in signals])
            worst_y = max(worst_y, np.max(np.abs(y - y_ref)) / max(np.max(np.abs(y_ref)), 1.0))
            at_limit = np.abs(sig["tau"]) >= np.asarray(sc.tau_max) if "saturation" in P and P["saturation"][0] > 0 \
                else np.zeros(n, bool)
            saturated += int(np.sum(at_limit))
            free += int(np.sum(~at_limit))
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            if states:
                x_next = rk4_held(ref, t, x, q, qd, P, h, 1)
                x_fmu = np.array(fmu.getReal([vr[s] for s in states]))
                worst_x = max(worst_x, np.max(np.abs(x_fmu - x_next)) / max(np.max(np.abs(x_next)), 1.0))
                largest = max(largest, float(np.max(np.abs(x_next))))
    finally:
        fmu.terminate()
        fmu.freeInstance()
    assert worst_y <= 1e-12, f"outputs: max relative difference {worst_y:.3g}"
    assert worst_x <= 1e-12, f"states: max relative difference {worst_x:.3g}"
    if states:
        assert largest > 0.1, "the weights hardly moved: the comparison would be weak"
    if controller in SERVO:
        assert saturated > 0 and free > saturated, (saturated, free)


# --- the closed loop ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def closed_loops(robot_fmus):
    """``(name, controller) -> figures`` of the robot scenario's 10 s co-simulation (computed once)."""
    from cosim.master.connections import connect_vectors
    from cosim.master.cosimulation import CoSimulation, ParameterEvent

    done: dict[tuple[str, str], dict] = {}

    def get(name: str, controller: str) -> dict:
        if (name, controller) not in done:
            sc, fmus = robot_fmus(name)
            n = sc.n
            connections = (connect_vectors("plant", "controller", ("q", "qd"), n)
                           + connect_vectors("controller", "plant", ("tau",), n))
            record = [f"controller.{b}[{i}]" for b in ("tau", "z1", "q_d") for i in range(1, n + 1)]
            record += [f"plant.{b}[{i}]" for b in ("q", "qd") for i in range(1, n + 1)]
            with CoSimulation({"plant": fmus["plant"], "controller": fmus[controller]}, connections,
                              sc.parameters(controller)) as sim:
                res = sim.run(h=sc.h, t_stop=sc.t_stop, record=record, progress=False,
                              events=[ParameterEvent(*sc.payload_event)])
            t = np.asarray(res.time)
            cols = {b: np.column_stack([res[f"{inst}.{b}[{i}]"] for i in range(1, n + 1)])
                    for inst, b in (("controller", "tau"), ("controller", "z1"), ("controller", "q_d"), ("plant", "q"),
                                    ("plant", "qd"))}
            window = t >= sc.transient - 1e-9
            done[(name, controller)] = {
                "complete": res.complete and not res.diverged, "t": t, **cols,
                "rms": np.sqrt(np.mean(cols["z1"][window] ** 2, axis=0)),
                "events": res.metadata["events"],
            }
        return done[(name, controller)]

    return get


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("controller", SERVO)
def test_closed_loop_is_stable_within_the_effort_limits_with_the_payload_step(robot_fmus, closed_loops,
                                                                              name, controller):
    """10 s at h = 1 ms, 2 kg at the tool from 5 s: complete, every torque sample within the URDF's
    effort limit and none at it after the first second (the loop does not rely on the clipping),
    the arm within its joint limits, the reference the FMU reports the scenario's, and the error
    after the payload step inside the 0.05 rad band of the stability criterion
    (``benchmarks/robot_controllers.py``)."""
    sc, _ = robot_fmus(name)
    f = closed_loops(name, controller)
    assert f["complete"]
    assert len(f["t"]) == round(sc.t_stop / sc.h) + 1
    assert f["events"] == [{"time": 5.0, "step": 5000, "instance": "plant", "name": "payload", "value": 2.0}]
    lim = np.asarray(sc.tau_max)
    assert np.all(np.abs(f["tau"]) <= lim)
    assert not np.any(np.abs(f["tau"][f["t"] >= 1.0]) >= lim), "a torque sits at its limit after 1 s"
    lo, hi = sc.chain.position_limits
    assert np.all(f["q"] > lo) and np.all(f["q"] < hi)
    o, a, w, ph = (np.array(sc.trajectory[k]) for k in ("traj_offset", "traj_amplitude", "traj_omega", "traj_phase"))
    np.testing.assert_allclose(f["q_d"], o + a * np.sin(np.outer(f["t"], w) + ph), rtol=0, atol=1e-12)
    assert np.max(np.abs(f["z1"][f["t"] >= 5.0])) < 0.05


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("controller", ["PDServoController", "BacksteppingServoController"])
def test_closed_loop_torque_is_the_law_of_the_recorded_state(robot_fmus, closed_loops, name, controller):
    """Every 50th sample of the 10 s loop, before and after the payload step: the torque the FMU sent
    is its law evaluated in numpy at the recorded time and plant state (PD and the exact-model
    backstepping have no state, so the recorded q, qd determine it).  This checks the coupling
    (each sample's torque comes from the same sample's measurement, the reference time is the
    master's) besides the law.  Tolerance 1e-12 of max(|tau|, 1): as in the step-by-step test, the
    same sums in another order, a few ulp of values of at most a few hundred N m."""
    from controller.reference import backstepping_reference, pd_reference

    sc, _ = robot_fmus(name)
    f = closed_loops(name, controller)
    ps = sc.parameter_set(controller)
    P = {k: ps[k] for k, _ in ps.values}
    if controller.startswith("Backstepping"):
        model = {k: (lambda *a, _f=getattr(sc.model, k): np.asarray(_f(*a)).reshape(_f.size_out(0))) for k in "MCGF"}
        ref = lambda t, x, q, qd, P_: backstepping_reference(t, x, q, qd, P_, model)  # noqa: E731
    else:
        ref = pd_reference
    worst = 0.0
    for k in range(0, len(f["t"]), 50):
        tau_ref = ref(float(f["t"][k]), np.zeros(0), f["q"][k], f["qd"][k], P)[1]["tau"]
        worst = max(worst, np.max(np.abs(f["tau"][k] - tau_ref)) / max(np.max(np.abs(tau_ref)), 1.0))
    assert worst <= 1e-12, f"recorded torque against the law: max relative difference {worst:.3g}"


@pytest.mark.parametrize("name", ROBOTS)
def test_servo_arnn_beats_re_tuned_pd_on_every_joint(robot_fmus, closed_loops, name):
    """The ARNN's RMS tracking error over 2-10 s (the payload step included) below PD's on every
    joint (measured: 0.03-0.09 of PD's on the UR5, 0.12-0.58 on the Panda), and the payload
    step's peak error below PD's."""
    arnn, pd = closed_loops(name, "ARNNServoController"), closed_loops(name, "PDServoController")
    assert np.all(arnn["rms"] < pd["rms"]), (arnn["rms"], pd["rms"])
    after = arnn["t"] >= 5.0
    assert np.max(np.abs(arnn["z1"][after])) < np.max(np.abs(pd["z1"][after]))


def test_robot_benchmark_smoke():
    """benchmarks/robot_controllers.py --smoke (the UR5's shoulder, 2 joints; its FMUs cached beside
    the arms' here): every part runs and prints its last line."""
    import re
    import shutil
    import subprocess
    import sys

    pytest.importorskip("plant")
    if shutil.which("valgrind") is None:
        pytest.skip("benchmarks/robot_controllers.py counts instructions with valgrind (apt-get install valgrind)")
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "robot_controllers.py"), "--smoke",
                           "--fmu-dir", str(CACHE)], capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout
    for label in ("ARNN servo", "PD re-tuned", "backstepping re-tuned", "command filter on", "largest stable step"):
        assert label in out, label
    last = out.strip().splitlines()[-1]
    assert re.fullmatch(r"ur5_shoulder: arnn_servo = (\d+) instr/step, pd = (\d+) instr/step", last), last
