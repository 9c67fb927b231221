"""Results do not depend on who runs them: in-process, 2 local processes, a Dask LocalCluster."""

from __future__ import annotations

import pytest

from cosim.studies.sweep import run_sweep
from cosim.experiments.closed_loop import ClosedLoop
from cosim.studies.plan import Recording
from cosim.studies.verdict import Thresholds

#: Small but not trivial: the PD is stable at 0.5 ms and not at 2 ms (bisected), the ARNN diverges at all three.
STEPS = [2e-3, 1e-3, 5e-4]
T_STOP = 0.2
RTOL = 0.15


def _loops() -> list[ClosedLoop]:
    from cosim.studies.sweep import default_loops

    return [lp for lp in default_loops() if lp.controller in ("PDController", "ARNNController")]


def _study(paper_fmus, recording=Recording(sample=2e-3, thresholds=Thresholds(t_settle=0.1)), **kwargs):
    return run_sweep(_loops(), paper_fmus, steps=STEPS, t_stop=T_STOP, boundary_t_stop=T_STOP, rtol=RTOL,
                     density=2, recording=recording, **kwargs)


def _comparable(study):
    """Rows (as in the JSON table: NaN as None) and the derived results."""
    table = study.to_json()
    return table["rows"], table["groups"]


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
    lo, hi = pd_gs.stable_set.guaranteed()
    assert 5e-4 <= lo < hi <= 2e-3 and hi / lo - 1 <= RTOL
    assert any(r["phase"] == "bisection" for r in rows) and any(r["phase"] == "dense" for r in rows)


def test_two_local_processes_give_identical_results(serial, paper_fmus):
    assert _comparable(_study(paper_fmus, workers=2)) == _comparable(serial)


def test_the_written_files_are_the_same_byte_for_byte_for_one_and_two_workers(paper_fmus, tmp_path):
    """Runs that diverge with the FMU's own message (a bound far above anything finite: the plant
    rejects the step), bisection and reused instances, in whatever order two workers finish them."""
    rec = Recording(sample=2e-3, bound=1e300, thresholds=Thresholds(t_settle=0.1))
    folders = []
    for workers in (1, 2):
        study = _study(paper_fmus, workers=workers, recording=rec)
        folders.append(tmp_path / f"w{workers}")
        study.save(folders[-1], figures=True)
    names = sorted(p.relative_to(folders[0]).as_posix() for p in folders[0].rglob("*") if p.is_file())
    assert names == ["figures/sweep_error_vs_h.png", "figures/sweep_stability_map.png", "summary.txt",
                     "table.csv", "table.json", "timing.json"]
    for name in names[:-1]:  # timing.json says how it ran: 1 or 2 processes
        assert (folders[0] / name).read_bytes() == (folders[1] / name).read_bytes(), name
    assert "FMU log: [Discard]" in (folders[0] / "table.csv").read_text()


def test_dask_local_cluster_gives_identical_results(serial, paper_fmus):
    distributed = pytest.importorskip("distributed", reason="dask[distributed] is needed for the Dask back end")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        via_address = _study(paper_fmus, scheduler=cluster.scheduler_address)
        via_client = _study(paper_fmus, scheduler=client)
        loaded_paths = client.run(lambda: [str(f.path) for f in __import__("cosim.studies.runner", fromlist=["_LOADED"])._LOADED.values()])
    assert _comparable(via_address) == _comparable(serial)
    assert _comparable(via_client) == _comparable(serial)
    assert via_address.backend.startswith("dask")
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
