"""The compiled loop equals the master's Python loop bit for bit: both schemes, decimated
recording, uneven chunks, a run that leaves the bound, a run whose FMU rejects a step, and the
paper's plant with the ARNN controller (stable and diverging)."""

from __future__ import annotations

import numpy as np
import pytest

from fastloop_helpers import assert_same_result, python_loop, run_with

pytestmark = pytest.mark.usefixtures("fast_library")

TOY_RECORD = ["plant.q[1]", "plant.qd[1]", "plant.qdd[1]", "controller.tau[1]", "controller.z1[1]",
              "controller.x[1]"]


def _fast():
    from cosim.master.fastloop import advance_fast

    return advance_fast


def _toy_connections():
    from tests.cosim.toy_loop import CONNECTIONS

    return CONNECTIONS


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("record_every", [1, 7])
def test_toy_loop_equals_the_python_loop(toy_fmus, scheme, record_every):
    kw = dict(h=2.5e-3, t_stop=3.3, t0=0.3, scheme=scheme, record=TOY_RECORD, record_every=record_every,
              stats_from=1.0)
    ref, ref_stops = run_with(python_loop(), toy_fmus, _toy_connections(), **kw)
    res, stops = run_with(_fast(), toy_fmus, _toy_connections(), **kw)
    assert ref.complete and len(ref) == 1200 // record_every + (1 if 1200 % record_every else 0) + 1
    assert_same_result(ref, res)
    # every call ran its chunk to the end (how many calls depends on the time they take: the
    # master sizes its chunks so that Ctrl-C is answered soon, cosim.master.options.CHUNK_SECONDS)
    assert stops and ref_stops and set(stops) == set(ref_stops) == {None}


def test_uneven_chunks_resume_where_the_last_one_ended(toy_fmus, rng):
    """Chunk boundaries at random steps (not multiples of record_every) change nothing."""
    fast = _fast()

    def chunked(plan, k_begin, k_end):
        cuts = np.unique(np.r_[k_begin, rng.integers(k_begin, k_end, size=9), k_end])
        for a, b in zip(cuts[:-1], cuts[1:]):
            stop = fast(plan, int(a), int(b))
            if stop is not None:
                return stop
        return None

    kw = dict(h=1e-3, t_stop=2.0, record=TOY_RECORD, record_every=13, stats_from=0.4567)
    ref, _ = run_with(python_loop(), toy_fmus, _toy_connections(), **kw)
    res, _ = run_with(chunked, toy_fmus, _toy_connections(), **kw)
    assert_same_result(ref, res)


def test_leaving_the_bound_stops_at_the_same_step_with_the_same_stop(toy_fmus):
    kw = dict(h=0.05, t_stop=100.0, bound=1e6, record=TOY_RECORD)
    params = {"controller": {"kp": 4000.0}}
    ref, ref_stops = run_with(python_loop(), toy_fmus, _toy_connections(), params, **kw)
    res, stops = run_with(_fast(), toy_fmus, _toy_connections(), params, **kw)
    assert ref.diverged and ref.divergence.reason == "bound"
    assert stops[-1] == ref_stops[-1] and stops[-1].reason == "bound"
    assert_same_result(ref, res)


def test_a_rejected_step_stops_at_the_same_step_with_the_fmus_message(toy_fmus):
    kw = dict(h=0.05, t_stop=100.0, bound=float("inf"), record=TOY_RECORD, record_every=3)
    params = {"controller": {"kp": 4000.0}}
    ref, ref_stops = run_with(python_loop(), toy_fmus, _toy_connections(), params, **kw)
    res, stops = run_with(_fast(), toy_fmus, _toy_connections(), params, **kw)
    assert ref_stops[-1].reason == "fmi-status" and ref_stops[-1].call == "fmi2DoStep"
    assert stops[-1] == ref_stops[-1]
    assert res.divergence.call == "fmi2DoStep returned Discard" and "non-finite" in res.divergence.message
    assert_same_result(ref, res)


def test_a_non_finite_recorded_value_is_classified_as_the_python_loop_does(toy_fmus):
    """A NaN in a recording buffer: reason "non-finite", not "bound" (checked on a plan directly)."""
    import cosim.master.cosimulation as master

    fast = _fast()
    captured = {}

    def capture(plan, k_begin, k_end):
        captured["plan"] = plan
        return python_loop()(plan, k_begin, k_end)

    run_with(capture, toy_fmus, _toy_connections(), h=1e-3, t_stop=0.01, record=TOY_RECORD)
    plan = captured["plan"]
    # a fresh call at k = n_steps re-reads the FMUs, which were freed: use a plan whose
    # recording list is empty and whose input buffer holds a NaN, so no FMI call is made
    # before the input check
    plan.ops, plan.n_rows = [], 0
    for i in range(len(plan.rec_n)):
        plan.rec_n[i] = 0
    plan.in_buf[1][0] = float("nan")
    plan.in_buf[0][0] = 1e300
    ref = master.Stop(plan.n_steps, "bound", 0)
    assert python_loop()(plan, plan.n_steps, plan.n_steps + 1) == ref
    plan._fastloop = None
    assert fast(plan, plan.n_steps, plan.n_steps + 1) == ref
    plan.in_buf[0][0] = 0.0
    plan._fastloop = None
    assert python_loop()(plan, plan.n_steps, plan.n_steps + 1) == master.Stop(plan.n_steps, "non-finite", 1)
    assert fast(plan, plan.n_steps, plan.n_steps + 1) == master.Stop(plan.n_steps, "non-finite", 1)


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_paper_loop_equals_the_python_loop(paper_fmus, scheme):
    from cosim.experiments.scenarios import ARNN_DIST, loop_connections, record_names

    kw = dict(h=1e-5, t_stop=0.03, scheme=scheme, record=record_names(3), record_every=10, bound=1e6,
              stats_from=0.01)
    ref, _ = run_with(python_loop(), paper_fmus, loop_connections(), ARNN_DIST.parameters(), **kw)
    res, _ = run_with(_fast(), paper_fmus, loop_connections(), ARNN_DIST.parameters(), **kw)
    assert ref.complete and len(ref) == 301
    assert_same_result(ref, res)


def test_paper_loop_diverging_at_a_large_step_stops_identically(paper_fmus):
    """h = 1e-3 s is far beyond the ARNN's stable step (cosim/experiments/scenarios.py): both loops stop at the
    same step with the same Stop and the same partial rows."""
    from cosim.experiments.scenarios import ARNN_DIST, loop_connections, record_names

    kw = dict(h=1e-3, t_stop=10.0, record=record_names(3), record_every=1, bound=1e6, stats_from=0.0)
    ref, ref_stops = run_with(python_loop(), paper_fmus, loop_connections(), ARNN_DIST.parameters(), **kw)
    res, stops = run_with(_fast(), paper_fmus, loop_connections(), ARNN_DIST.parameters(), **kw)
    assert ref.diverged and ref_stops[-1] is not None
    assert stops[-1] == ref_stops[-1]
    assert_same_result(ref, res)


def test_window_statistics_are_those_of_every_sample(toy_fmus):
    """Recorded at every step, the connected values give the window's total variation, RMS and
    peak by hand; recorded every 10th step, the window still counts every step."""
    from tests.cosim.toy_loop import CONNECTIONS

    dst = [c.split("->")[1].strip() for c in CONNECTIONS]
    kw = dict(h=1e-3, t_stop=1.0, record=dst, stats_from=0.25)
    for loop in (python_loop(), _fast()):
        dense, _ = run_with(loop, toy_fmus, _toy_connections(), **kw)
        sparse, _ = run_with(loop, toy_fmus, _toy_connections(), **{**kw, "record_every": 10})
        win = dense.metadata["window"]
        assert win["t_from"] == 0.25 and win["n_samples"] == 751
        assert sparse.metadata["window"] == win
        for name in dst:
            v = dense[name][dense.time >= 0.25 - 1e-12]
            s = win["signals"][name]
            assert s["total_variation"] == pytest.approx(np.sum(np.abs(np.diff(v))), rel=1e-12, abs=1e-15)
            assert s["rms"] == pytest.approx(np.sqrt(np.mean(v**2)), rel=1e-12)
            assert s["max_abs"] == np.max(np.abs(v))
            assert s["max_abs_run"] == np.max(np.abs(dense[name]))
