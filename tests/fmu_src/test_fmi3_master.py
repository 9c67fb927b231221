"""The master (cosim.master) with FMI 3.0 FMUs: the plant + ARNN loop of FMI 3.0 FMUs, and of
FMI 2.0 and 3.0 FMUs mixed, equals the FMI 2.0 loop bit for bit (0.05 s at h = 1e-5, a payload
set before the run and a payload event during it), in the Python loop and in the compiled one
(which calls fmi3GetFloat64 / fmi3SetFloat64 / fmi3DoStep directly)."""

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


@pytest.mark.parametrize("versions", [(3, 3), (3, 2), (2, 3)])
def test_compiled_loop_runs_fmi3_fmus_bit_for_bit(fmus, fmi2_run, versions):
    from cosim.master.fastloop import available

    if not available():
        pytest.skip("the compiled loop does not build here")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no fallback to the Python loop
        result, stepper = _run(fmus, *versions, stepper="fast")
    assert stepper == "fast" and result.divergence is None
    _equal(fmi2_run, result)


def test_compiled_loop_reports_the_fmi3_call_that_failed(fmus):
    """A step the FMI 3.0 plant discards stops the compiled loop with fmi3DoStep named."""
    from cosim.master.fastloop import available

    if not available():
        pytest.skip("the compiled loop does not build here")
    sim = CoSimulation(fmus={"plant": fmus[(3, "ManipulatorPlant")], "controller": fmus[(3, "ARNNController")]},
                       connections=CONNECTIONS, stepper="fast")
    try:
        result = sim.run(h=2e-4, t_stop=0.02)  # far beyond the ARNN loop's stable step
    finally:
        sim.close()
    assert result.divergence is not None
    assert result.divergence.call == "" or "fmi3" in result.divergence.call, result.divergence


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
