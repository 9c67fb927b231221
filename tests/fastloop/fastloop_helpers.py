"""Run the master with a chosen stepping loop and keep every Stop the loop returned."""

from __future__ import annotations

import inspect

import numpy as np

from cosim.master.cosimulation import advance as _PYTHON_ADVANCE


def run_with(loop_fn, fmus, connections, parameters=None, **run_kw):
    """``CoSimulation(...).run(**run_kw)`` with ``loop_fn`` as the stepping loop.

    Returns ``(result, stops)``: ``stops`` lists what each call of ``loop_fn`` returned.
    The loop is plugged in as the master's ``advance`` attribute when it has one, else as
    the module-level ``cosim.master.cosimulation.advance``; the master is asked for its Python loop when
    it has that option, so that it calls exactly ``loop_fn``.
    """
    import cosim.master.cosimulation as master

    stops = []

    def recording(plan, k_begin, k_end):
        stop = loop_fn(plan, k_begin, k_end)
        stops.append(stop)
        return stop

    original = master.advance
    master.advance = recording
    try:
        with master.CoSimulation(fmus, connections, parameters) as sim:
            if hasattr(sim, "advance"):
                sim.advance = recording
            if "loop" in inspect.signature(sim.run).parameters:
                run_kw.setdefault("loop", "python")
            res = sim.run(progress=False, **run_kw)
    finally:
        master.advance = original
    return res, stops


def python_loop():
    """The reference loop, :func:`cosim.master.cosimulation.advance` as imported (never a replacement)."""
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
