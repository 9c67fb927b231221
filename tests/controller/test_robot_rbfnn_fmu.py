"""The RBFNN baseline [3] for the UR5 (6 joints) as an FMU: built from the arm's data, clean under
``fmpy validate``, equal to the numpy reference step by step, and run against the arm's plant FMU.

Six joints take the lattice truncated to two-joint interactions (``controller.rbfnn``: 265 nodes
per joint, 1,590 weights, instead of the 5^6 = 15,625 nodes of the full lattice); the network's
inputs are scaled to the reference (``rbf_q_offset = traj_offset``, ``rbf_q_range =
traj_amplitude``), so the lattice's centres span each joint's swing.  The gains stay the paper's
(``L1 = 80``, ``L2 = 60``): the RBFNN has no servo design.  The FMU is built once into
``build/test-fmus/ur5``, the UR5's folder of the other robot FMU tests and of the gallery's UR5
example, whose plant FMU it reuses (about 3 minutes of gcc on an unloaded 2-core machine, most of it
the RK4 step of 1,590 weights) and reused by spec hash.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import fmpy
import fmpy.validation

from controller.reference import rbfnn_reference, rk4_held
from tests.shared_fmus import FMU_CACHE, set_by_type
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ur5_rbfnn():
    """``(scenario, parameter set, {"plant": path, "controller": path})`` of the UR5's RBFNN loop."""
    plant = pytest.importorskip("plant")
    from controller.fmu_spec import rbfnn_spec
    from controller.parameters import ParameterSet
    from controller.robot_tracking import tracking_scenario
    from cosim.experiments.robot_scenario import fmu_folder
    from fmu_src import build_fmu

    try:
        chain = plant.robot("ur5")
    except plant.ConfigurationError as e:
        pytest.skip(str(e))
    sc = tracking_scenario(chain, controllers=("PDServoController",))
    ps = ParameterSet.default("RBFNNController", sc.n).replace(
        **sc.trajectory, rbf_q_offset=sc.trajectory["traj_offset"], rbf_q_range=sc.trajectory["traj_amplitude"])
    folder = fmu_folder(FMU_CACHE, chain)
    fmus = {"controller": Path(build_fmu(rbfnn_spec(arm=sc.chain, params=ps), folder)),
            "plant": Path(build_fmu(sc.specs(("PDServoController",))["plant"], folder))}
    return sc, ps, fmus


def test_the_fmu_passes_fmpy_validate_with_the_truncated_lattice(ur5_rbfnn):
    from controller.rbfnn import state_names

    _, _, fmus = ur5_rbfnn
    assert fmpy.validation.validate_fmu(str(fmus["controller"])) == []
    md = fmpy.read_model_description(str(fmus["controller"]))
    assert md.coSimulation.modelIdentifier == "RBFNNController"
    states = set(state_names(6, 5, 2))
    assert len(states) == 6 * 265
    assert states <= {v.name for v in md.modelVariables}


def test_fmu_equals_numpy_reference_step_by_step(ur5_rbfnn, rng):
    """200 steps of 1 ms with held inputs near the reference: outputs at every sample and the
    1,590 weights after every step, from the FMU's own weights at its start.

    Tolerance 1e-12 of the largest magnitude: the generated C and numpy sum the same terms in
    different orders, a few ulp of the values, and the restart from the FMU's state at every step
    keeps one step's differences from compounding.  The floor is 1 for the torques (tens of N m)
    and 1e-3 for the weights, which grow from 0 to about 1e-3 in these 0.2 s (a lattice node's
    basis value times ``k_W r h`` per step): with a floor of 1 a weight law off by its own size
    would pass.
    """
    from fmpy.fmi2 import FMU2Slave

    from controller.rbfnn import state_names

    sc, ps, fmus = ur5_rbfnn
    n, h = sc.n, 1e-3
    P = {k: np.asarray(ps[k], dtype=float) for k, _ in ps.values}
    md = fmpy.read_model_description(str(fmus["controller"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(fmus["controller"])),
                    modelIdentifier="RBFNNController", instanceName="controller")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    set_by_type(fmu, md, ps.flat())
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    names = lambda base: [f"{base}[{i}]" for i in range(1, n + 1)]  # noqa: E731
    states = list(state_names(n, 5, 2))
    o, a, w, ph = (P[k] for k in ("traj_offset", "traj_amplitude", "traj_omega", "traj_phase"))
    worst_y = worst_x = largest = 0.0
    try:
        for k in range(200):
            t = k * h
            q = o + a * np.sin(w * t + ph) + rng.normal(0, 0.01, n)
            qd = a * w * np.cos(w * t + ph) + rng.normal(0, 0.1, n)
            fmu.setReal([vr[x] for x in names("q") + names("qd")], list(np.r_[q, qd]))
            tau = np.array(fmu.getReal([vr[x] for x in names("tau")]))
            x = np.array(fmu.getReal([vr[s] for s in states]))
            _, sig = rbfnn_reference(t, x, q, qd, P, order=2)
            worst_y = max(worst_y, np.max(np.abs(tau - sig["tau"])) / max(np.max(np.abs(sig["tau"])), 1.0))
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            law = lambda t_, x_, q_, qd_, P_: rbfnn_reference(t_, x_, q_, qd_, P_, order=2)  # noqa: E731
            x_next = rk4_held(law, t, x, q, qd, P, h, 1)
            x_fmu = np.array(fmu.getReal([vr[s] for s in states]))
            worst_x = max(worst_x, np.max(np.abs(x_fmu - x_next)) / max(np.max(np.abs(x_next)), 1e-3))
            largest = max(largest, float(np.max(np.abs(x_next))))
    finally:
        fmu.terminate()
        fmu.freeInstance()
    assert worst_y <= 1e-12, f"torques: max relative difference {worst_y:.3g}"
    assert worst_x <= 1e-12, f"weights: max relative difference {worst_x:.3g}"
    assert largest > 5e-4, "the weights hardly moved: the comparison would be weak"


def test_the_rbfnn_loop_runs_on_the_ur5_plant(ur5_rbfnn):
    """The RBFNN FMU against the UR5's plant FMU, 2 s at h = 1e-4 s from rest on the reference:
    the loop completes, and its tracking error after 1 s stays within the verdict's 0.05 rad."""
    from cosim.master.connections import connect_vectors
    from cosim.master.cosimulation import CoSimulation

    sc, _, fmus = ur5_rbfnn
    n = sc.n
    connections = (connect_vectors("plant", "controller", ("q", "qd"), n)
                   + connect_vectors("controller", "plant", ("tau",), n))
    with CoSimulation(fmus, connections, {"plant": dict(sc.plant_parameters)}) as sim:
        res = sim.run(h=1e-4, t_stop=2.0, record=[f"controller.z1[{i}]" for i in range(1, n + 1)],
                      record_every=10, progress=False)
    assert res.complete and not res.diverged
    t = np.asarray(res.time)
    z1 = np.column_stack([res[f"controller.z1[{i}]"] for i in range(1, n + 1)])
    assert np.max(np.abs(z1[t >= 1.0])) < 0.05
