"""The master (cosim.master) with FMI 3.0 FMUs: the plant + ARNN loop of FMI 3.0 FMUs, and of
FMI 2.0 and 3.0 FMUs mixed, equals the FMI 2.0 loop bit for bit (0.05 s at h = 1e-5, a payload
set before the run and a payload event during it).  The compiled stepping loop refuses a plan
with FMI 3.0 FMUs (FastLoopUnsupported), so these runs take the Python loop."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from cosim.master.connections import connect_vectors
from cosim.master.cosimulation import CoSimulation, ParameterEvent
from fmi3_harness import built

CONNECTIONS = connect_vectors("plant", "controller", ("q", "qd"), 3) + \
    connect_vectors("controller", "plant", ("tau",), 3)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return {(v, mid): built(tmp_path_factory, mid, v) for v in (2, 3)
            for mid in ("ManipulatorPlant", "ARNNController")}


def _run(fmus, plant_version, controller_version, stepper="python", **kwargs):
    sim = CoSimulation(fmus={"plant": fmus[(plant_version, "ManipulatorPlant")],
                             "controller": fmus[(controller_version, "ARNNController")]},
                       connections=CONNECTIONS, stepper=stepper, parameters={"plant": {"payload": 0.4}}, **kwargs)
    try:
        result = sim.run(h=1e-5, t_stop=0.05, events=[ParameterEvent(0.03, "plant", "payload", 1.6)])
        return result, result.metadata["stepper"]
    finally:
        sim.close()


def _equal(a, b):
    assert list(a.signals) == list(b.signals)
    assert np.array_equal(a.time, b.time)
    for k in a.signals:
        assert np.array_equal(a.signals[k], b.signals[k]), k


@pytest.fixture(scope="module")
def fmi2_run(fmus):
    return _run(fmus, 2, 2)[0]


@pytest.mark.parametrize("versions", [(3, 3), (3, 2), (2, 3)])
def test_loop_equals_fmi2_bit_for_bit(fmus, fmi2_run, versions):
    result, stepper = _run(fmus, *versions)
    assert stepper == "python" and result.divergence is None and len(result.time) == 5001
    _equal(fmi2_run, result)
    assert len(result.signals) > 200  # every output and local variable, element by element
    assert result.signals["plant.q[1]"][-1] != result.signals["plant.q[1]"][0]


def test_compiled_loop_refuses_fmi3_plans(fmus, fmi2_run):
    from cosim.master.fastloop import FastLoopUnsupported, available

    if not available():
        pytest.skip("the compiled loop does not build here")
    fast2, stepper = _run(fmus, 2, 2, stepper="fast")
    assert stepper == "fast"
    _equal(fmi2_run, fast2)
    with pytest.raises(FastLoopUnsupported, match="not a C function pointer"):
        _run(fmus, 3, 3, stepper="fast")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        auto, stepper = _run(fmus, 3, 2, stepper="auto")
    assert stepper == "python" and any("running the Python stepper" in str(w.message) for w in caught)
    _equal(fmi2_run, auto)


def test_reused_instances_and_names(fmus):
    sim = CoSimulation(fmus={"plant": fmus[(3, "ManipulatorPlant")], "controller": fmus[(3, "ARNNController")]},
                       connections=CONNECTIONS, stepper="python", reuse_instances=True)
    ref = CoSimulation(fmus={"plant": fmus[(2, "ManipulatorPlant")], "controller": fmus[(2, "ARNNController")]},
                       connections=CONNECTIONS, stepper="python")
    try:
        assert sim.variables("plant") == ref.variables("plant")
        assert sim.variables("controller", "parameter") == ref.variables("controller", "parameter")
        first = sim.run(h=1e-4, t_stop=0.01)
        second = sim.run(h=1e-4, t_stop=0.01)
        _equal(first, second)
        _equal(ref.run(h=1e-4, t_stop=0.01), first)
        from cosim.errors import ParameterError

        sim.parameters = {"plant": {"m[1]": -1.0}}
        with pytest.raises(ParameterError, match=r"m\[1\] \(vr .*refused"):
            sim.run(h=1e-4, t_stop=0.001)
    finally:
        sim.close()
        ref.close()
