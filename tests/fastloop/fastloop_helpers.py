"""Run the master with a chosen stepper and keep every Stop it returned."""

from __future__ import annotations

import numpy as np

from cosim.master.stepper import advance as _PYTHON_ADVANCE


def run_with(loop_fn, fmus, connections, parameters=None, **run_kw):
    """``CoSimulation(..., stepper=<recording loop_fn>).run(**run_kw)``.

    Returns ``(result, stops)``: ``stops`` lists what each call of ``loop_fn`` returned.
    """
    from cosim.master.cosimulation import CoSimulation

    stops = []

    def recording(plan, k_begin, k_end):
        stop = loop_fn(plan, k_begin, k_end)
        stops.append(stop)
        return stop

    with CoSimulation(fmus, connections, parameters, stepper=recording) as sim:
        res = sim.run(progress=False, **run_kw)
    return res, stops


def python_loop():
    """The reference stepper, :func:`cosim.master.stepper.advance`."""
    return _PYTHON_ADVANCE


def assert_same_result(a, b) -> None:
    """Equal bit for bit: times, every signal, divergence, interruption."""
    assert list(a.signals) == list(b.signals)
    assert a.time.shape == b.time.shape
    assert np.array_equal(a.time, b.time)
    for name in a.signals:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    assert a.divergence == b.divergence
    assert a.interrupted == b.interrupted
    assert a.metadata.get("window") == b.metadata.get("window")  # every-sample statistics, bit for bit
