"""Restart skips cached runs; a failing or diverged run is a row, never a crashed study."""

from __future__ import annotations

import json

from cosim.studies.sweep import run_sweep
from cosim.studies.plan import Recording, Variation

STEPS = [1e-3, 5e-4]
T_STOP = 0.1


def _pd():
    from cosim.studies.sweep import default_loops

    return next(lp for lp in default_loops() if lp.controller == "PDController")


def _strip(study):
    return study.to_json()["rows"]  # the table's rows: no timing, no cache flag


def test_restart_skips_completed_runs(paper_fmus, tmp_path):
    cache = tmp_path / "cache"
    kw = dict(t_stop=T_STOP, bisect=False, predict=False, workers=1, cache_dir=cache, recording=Recording(sample=1e-3))
    first = run_sweep([_pd()], paper_fmus, steps=STEPS[:1], **kw)  # "interrupted" after the first step
    assert (first.n_run, first.n_cached) == (2, 0)  # both schemes
    assert len(list(cache.glob("*.json"))) == 2
    full = run_sweep([_pd()], paper_fmus, steps=STEPS, **kw)
    assert (full.n_run, full.n_cached) == (2, 2)
    again = run_sweep([_pd()], paper_fmus, steps=STEPS, **kw)
    assert (again.n_run, again.n_cached) == (0, 4)
    assert _strip(again) == _strip(full)
    assert all(r.cached for r in again.rows)
    # any change of input is a different key: a new run
    other = run_sweep([_pd()], paper_fmus, steps=STEPS[:1], **{**kw, "t_stop": 2 * T_STOP})
    assert other.n_run == 2
    # a damaged entry is run again, not trusted
    victim = cache / f"{full.rows[0].key}.json"
    victim.write_text("{not json")
    repaired = run_sweep([_pd()], paper_fmus, steps=STEPS, **kw)
    assert (repaired.n_run, repaired.n_cached) == (1, 3)


def test_failing_and_diverged_runs_are_rows(paper_fmus, tmp_path):
    from dataclasses import replace

    from cosim.studies.sweep import default_loops

    arnn = next(lp for lp in default_loops() if lp.controller == "ARNNController")
    broken = replace(_pd(), key="pd_broken", controller_parameters={"no_such_gain": 1.0})
    # a variation's name the PD law lacks is left out for it (and listed), not an error
    width = Variation("rbf_width=0.8", controller_parameters={"rbf_width": 0.8})
    study = run_sweep([_pd(), broken, arnn], paper_fmus, steps=STEPS, t_stop=T_STOP, variations=[width],
                      schemes=("gauss-seidel",), workers=2, cache_dir=tmp_path / "cache", predict=False,
                      recording=Recording(sample=1e-3))
    errors = [r for r in study.rows if not r.ok]
    assert len(errors) == 2 and all(r.loop == "pd_broken" for r in errors)
    assert all("no_such_gain" in r.error and r.verdict == "error" for r in errors)
    pd_rows = [r for r in study.rows if r.loop == _pd().key]
    assert pd_rows and all(r.ok and r.ignored_parameters == "controller.rbf_width" for r in pd_rows)
    assert all(r.ignored_parameters is None for r in study.rows if r.loop == arnn.key)
    diverged = [r for r in study.rows if r.verdict == "diverged"]
    assert {r.loop for r in diverged} == {arnn.key}
    assert all(0 < r.t_diverged < T_STOP and r.steps_done < r.n_steps for r in diverged)
    assert all(r.ok for r in diverged)
    # error rows are not cached (a restart retries them); diverged ones are results and are
    keys = {p.stem for p in (tmp_path / "cache").glob("*.json")}
    assert not keys & {r.key for r in errors}
    assert {r.key for r in diverged} <= keys
    # the table and the summary carry them
    paths = study.save(tmp_path / "out", figures=False)
    table = json.loads(paths["json"].read_text())
    assert sum(r["status"] == "error" for r in table["rows"]) == 2
    assert "ERROR" in study.summary() and "no_such_gain" in study.summary()
    assert "no_such_gain" in paths["csv"].read_text()


class _KillsTheWorker(Variation):
    """A variation that terminates the worker process that unpickles it (a stand-in for a crashed worker)."""

    def __reduce__(self):
        import os

        return (os._exit, (3,))


def test_a_dead_worker_is_an_error_row_and_the_study_goes_on(paper_fmus, tmp_path):
    kw = dict(steps=STEPS, t_stop=T_STOP, schemes=("gauss-seidel",), workers=2, bisect=False, predict=False,
              cache_dir=tmp_path / "cache", recording=Recording(sample=1e-3))
    study = run_sweep([_pd()], paper_fmus, variations=[_KillsTheWorker("killer")], **kw)
    assert len(study.rows) == 2
    assert all(not r.ok and r.error.startswith("worker failure") for r in study.rows)
    assert "BrokenProcessPool" in study.rows[0].error
    # the executor recovers: after a dead worker, its next round runs on a fresh pool
    from cosim.studies.plan import plan_grid
    from cosim.studies.runner import Executor

    fmus = {k: paper_fmus[k] for k in ("ManipulatorPlant", "PDController")}
    with Executor(fmus, workers=2) as ex:
        lost = ex.run(plan_grid([_pd()], STEPS, T_STOP, ("gauss-seidel",), [_KillsTheWorker("killer")]))
        fine = ex.run(plan_grid([_pd()], STEPS, T_STOP, ("gauss-seidel",)))
    assert all(not o.row.ok for o in lost)
    assert all(o.row.ok and o.row.verdict != "error" for o in fine)
