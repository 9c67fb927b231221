"""Results do not depend on who runs them: in-process, 2 local processes, a Dask LocalCluster."""

from __future__ import annotations

import pytest

from cosim.studies.sweep import run_sweep
from cosim.experiments.closed_loop import ClosedLoop
from cosim.studies.plan import Recording

#: Small but not trivial: the PD is stable at 0.5 ms and not at 2 ms (bisected), the ARNN diverges at all three.
STEPS = [2e-3, 1e-3, 5e-4]
T_STOP = 0.2
RTOL = 0.15


def _loops() -> list[ClosedLoop]:
    from cosim.studies.sweep import default_loops

    return [lp for lp in default_loops() if lp.controller in ("PDController", "ARNNController")]


def _study(paper_fmus, **kwargs):
    return run_sweep(_loops(), paper_fmus, steps=STEPS, t_stop=T_STOP, boundary_t_stop=T_STOP, rtol=RTOL,
                     recording=Recording(sample=2e-3, e_tol=0.05), **kwargs)


def _comparable(study):
    """Rows (as in the JSON table: NaN as None) without the timing columns, and the derived results."""
    table = study.to_json()
    rows = [{k: v for k, v in r.items() if k not in ("wall_s", "cached", "traceback")} for r in table["rows"]]
    return rows, table["groups"]


@pytest.fixture(scope="module")
def serial(paper_fmus):
    return _study(paper_fmus, workers=1)


def test_serial_study_has_the_expected_shape(serial):
    rows, groups = _comparable(serial)
    assert {(r["loop"], r["scheme"]) for r in rows} == {(lp.key, s) for lp in _loops() for s in ("gauss-seidel", "jacobi")}
    arnn = [r for r in rows if r["controller"] == "ARNNController"]
    assert arnn and all(r["verdict"] == "diverged" and r["t_diverged"] is not None for r in arnn)
    assert all(r["divergence"].startswith("diverged at t =") for r in arnn)
    pd_gs = next(g for g in serial.groups if g.controller == "PDController" and g.scheme == "gauss-seidel")
    assert 5e-4 <= pd_gs.bracket.h_lo < pd_gs.bracket.h_hi <= 2e-3 and pd_gs.bracket.rounds >= 2
    assert any(r["phase"] == "bisection" for r in rows)


def test_two_local_processes_give_identical_results(serial, paper_fmus):
    assert _comparable(_study(paper_fmus, workers=2)) == _comparable(serial)


def test_dask_local_cluster_gives_identical_results(serial, paper_fmus):
    distributed = pytest.importorskip("distributed", reason="dask[distributed] is needed for the Dask back end")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        via_address = _study(paper_fmus, scheduler=cluster.scheduler_address)
        via_client = _study(paper_fmus, scheduler=client)
        loaded_paths = client.run(lambda: [str(f.path) for f in __import__("cosim.studies.runner", fromlist=["_LOADED"])._LOADED.values()])
    assert _comparable(via_address) == _comparable(serial)
    assert _comparable(via_client) == _comparable(serial)
    assert via_address.settings["backend"].startswith("dask")
    # the FMUs travelled as bytes and were written as files on the workers' side, not read from build/
    assert loaded_paths and all(paths for paths in loaded_paths.values())
    for paths in loaded_paths.values():
        assert all("arnn_cosim_fmus" in p and "test-fmus" not in p for p in paths), paths


def test_runs_are_submitted_longest_first_and_ties_keep_plan_order():
    """Longest-processing-time-first: the most communication steps first, so no worker is left
    with a long run at the end; the outcomes go back to plan order (tests above)."""
    from cosim.studies.plan import Case, Variation
    from cosim.studies.runner import _longest_first

    loop = _loops()[0]
    steps = [(1e-3, 2.0), (1e-4, 2.0), (1e-3, 2.0), (2.5e-4, 10.0), (4e-3, 2.0)]
    cases = [Case(loop, Variation(), "jacobi", h, t_stop) for h, t_stop in steps]
    order = [i for i, _ in _longest_first(cases, [10, 11, 12, 13, 14])]
    assert order == [13, 11, 10, 12, 14]  # 40000, 20000, 2000, 2000 (plan order), 500 steps


def test_local_workers_fork_from_a_server_that_preloads_importable_modules():
    """The fork server ignores a preload module that fails to import (the workers would then pay
    the import again, silently): every name must import."""
    import importlib
    import multiprocessing

    from cosim.studies.runner import WORKER_MODULES, worker_context

    for name in WORKER_MODULES:
        importlib.import_module(name)
    expected = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    assert worker_context().get_start_method() == expected


def test_default_loops_by_key_equal_the_filtered_defaults():
    from cosim.studies.sweep import default_loops

    every = default_loops()
    assert [lp.key for lp in every] == ["arnn_dist", "rbfnn_dist", "backstepping_dist", "pd_dist", "arnn_servo"]
    some = default_loops({"pd_dist", "arnn_dist"})
    assert some == [lp for lp in every if lp.key in ("arnn_dist", "pd_dist")]
