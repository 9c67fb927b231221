"""What the master records is what the FMUs received: the recorded torque is the applied torque.

Under Jacobi the outputs are read before the new inputs are set; the controller's ``tau`` has
direct feedthrough, so reading it again after the exchange would give the torque of the *next*
inputs, a signal the plant never integrated.  Here the plant itself is asked, after every step,
which torque it holds (``fmi2GetReal`` of its inputs), and that is compared with the recorded
``controller.tau`` and ``plant.tau`` at every row, under both schemes, for the paper's ARNN and
its servo design; and the monolithic reference, which records the torque its plant integrated by
construction, agrees with the co-simulation's recorded torque.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from cosim.experiments.closed_loop import loop_connections
from cosim.experiments.experiment import model_spec
from cosim.experiments.scenarios import ARNN_DIST, ARNN_SERVO
from cosim.master.cosimulation import CoSimulation
from cosim.master.stepper import advance
from tests.shared_fmus import build_test_fmu

N = 3
TAU = [f"controller.tau[{i}]" for i in range(1, N + 1)]
PLANT_TAU = [f"plant.tau[{i}]" for i in range(1, N + 1)]
RECORD = [f"plant.q[{i}]" for i in range(1, N + 1)] + TAU + PLANT_TAU


@pytest.fixture(scope="module")
def fmus(paper_fmus):
    return {**paper_fmus, "ARNNServoController": build_test_fmu(model_spec("ARNNServoController"))}


def probing(seen: list):
    """A stepping function: the Python stepper one point at a time, then the inputs the plant
    holds (it integrated them over the step just taken) appended to ``seen``."""
    def step(state, k_begin, k_end):
        plant = state.names.index("plant")
        for k in range(k_begin, k_end):
            stop = advance(state, k, k + 1)
            if stop is not None:
                return stop
            held = (ctypes.c_double * state.in_n[plant])()
            state.get_real[plant](state.components[plant], state.in_vr[plant], ctypes.c_size_t(state.in_n[plant]), held)
            seen.append(list(held))
        return None

    return step


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("loop, h", [(ARNN_DIST, 1e-5), (ARNN_SERVO, 1e-3)], ids=["paper-arnn", "arnn-servo"])
def test_recorded_torque_is_the_torque_the_plant_holds(fmus, loop, h, scheme):
    from cosim.experiments.experiment import reference_for

    ctrl = next(m for m in reference_for(loop, jit=False).models if m.name == "controller")
    states = [f"controller.{x}" for x in ctrl.states]
    qs = [f"plant.{b}[{i}]" for b in ("q", "qd") for i in range(1, N + 1)]
    seen: list = []
    files = {inst: fmus[ident] for inst, ident in loop.members().items()}
    with CoSimulation(files, loop.connections(), loop.parameters(), stepper=probing(seen)) as sim:
        res = sim.run(h=h, t_stop=300 * h, scheme=scheme, record=list(dict.fromkeys(RECORD + qs + states)))
    assert res.complete and len(seen) == len(res) == 301
    held = np.array(seen)  # the plant's inputs in their declared order: tau[1..n]
    for i in range(N):
        np.testing.assert_array_equal(res[TAU[i]], held[:, i])
        np.testing.assert_array_equal(res[PLANT_TAU[i]], held[:, i])
    # The test has teeth: the law evaluated on the sample of the same row (what reading tau after
    # the exchange gives; the controller's state is recorded before its step) is the applied torque
    # under Gauss-Seidel and another one under Jacobi, whose plant gets the previous sample's.
    now = np.array([np.asarray(ctrl.spec.output(t, [res[x][k] for x in states], [res[q][k] for q in qs], ctrl.p)
                               ).ravel()[[ctrl.outputs.index(f"tau[{i}]") for i in range(1, N + 1)]]
                    for k, t in enumerate(res.time)])
    gap = np.max(np.abs(now - held))
    if scheme == "jacobi":  # a thousand times the round-off bound of the Gauss-Seidel branch: not rounding
        # (the servo design's blended start-up is smooth, so one sample moves its torque by 0.1 N m only)
        assert gap > 1e-6 * np.max(np.abs(held)), f"the law on the row's own sample differs by only {gap:g} N m here"
    else:  # the generated C and its CasADi function: equal to round-off of the torque's scale
        assert gap <= 1e-9 * np.max(np.abs(held)), gap


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_reference_records_the_same_applied_torque(fmus, scheme):
    from cosim.experiments.experiment import reference_for

    h, n = 1e-3, 200
    files = {inst: fmus[ident] for inst, ident in ARNN_SERVO.members().items()}
    with CoSimulation(files, loop_connections(), ARNN_SERVO.parameters()) as sim:
        res = sim.run(h=h, t_stop=n * h, scheme=scheme, record=RECORD)
    ref = reference_for(ARNN_SERVO, jit=False, chunk=n + 1).run(h=h, t_stop=n * h, scheme=scheme, record=RECORD)
    for name in TAU + PLANT_TAU:
        # the same generated functions in the same order: equal to round-off of the torque's scale
        scale = np.max(np.abs(ref[name]))
        assert np.max(np.abs(res[name] - ref[name])) <= 1e-9 * scale, name
        np.testing.assert_array_equal(ref[name], ref[name.replace("controller.", "plant.")])


def test_both_steppers_record_the_applied_torque_under_jacobi(fmus):
    from cosim.master.fastloop import available

    if not available():
        pytest.skip("the compiled loop cannot be built here (no C compiler?)")
    files = {inst: fmus[ident] for inst, ident in ARNN_DIST.members().items()}
    out = {}
    for stepper in ("python", "fast"):
        with CoSimulation(files, loop_connections(), ARNN_DIST.parameters(), stepper=stepper) as sim:
            out[stepper] = sim.run(h=1e-5, t_stop=0.01, scheme="jacobi", record=RECORD, record_every=7)
    for name in RECORD:
        np.testing.assert_array_equal(out["python"][name], out["fast"][name])
