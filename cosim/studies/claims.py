"""Running the claims' sensitivity study: each distinct run once, in workers or on Dask, cached.

The study's data and analysis are :mod:`cosim.experiments.sensitivity` (what to run, the verdicts
and what they depend on, the record); this module runs its plan with the study runner's machinery
(:mod:`cosim.studies.runner`: the FMU sources sent to workers, the per-process FMU instances reused
between runs, the fork-server worker context, the Dask scheduler's errors):

:func:`execute`
    One run in a worker: the co-simulation of a :class:`~cosim.experiments.sensitivity.StudyRun`,
    summarised for the claims (:class:`~cosim.experiments.claims.RunSummary`) and, for the ARNN's
    nominal run, the model its networks hold (:mod:`cosim.experiments.leakage`).  It never
    raises: an exception becomes the outcome's ``error``.
:class:`Workers`
    In this process, in local worker processes, or on a Dask cluster (the FMU bytes scattered
    once).
:class:`OutcomeCache`
    ``<folder>/<key>.json`` per completed run, checked by its own digest, so a restart skips them.
:func:`run_sensitivity`
    ``arnn-cosim claims`` as a function.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path

from cosim.experiments import leakage
from cosim.experiments import readings as rd
from cosim.experiments.claims import summarise
from cosim.experiments.experiment import build_fmus, record_for
from cosim.experiments.scenarios import DEFAULT_H, SCENARIOS, T_STOP, Scenario
from cosim.experiments.sensitivity import (
    Plan, RunOutcome, SensitivityError, SensitivityStudy, StudyRun, plan,
)
from cosim.registry import PLANT, RBFNN
from cosim.results import strict_json
from cosim.results.atomic import atomic_write_text
from cosim.studies.runner import SCHEDULER_TIMEOUT, FMUSource, SchedulerUnreachable, _cosimulation, worker_context

#: How many samples the learned-model series of a run keeps (for the figure).
SERIES_POINTS = 1001


def execute(run: StudyRun, sources: Mapping) -> RunOutcome:
    """Run ``run`` (in a worker); never raises (an exception becomes ``error``), except on Ctrl-C."""
    sha = {k: s.sha256 for k, s in sources.items()}
    out = RunOutcome(run.key(sha), run.loop.key)
    wall0 = time.perf_counter()
    try:
        sim = _cosimulation(run.loop, sources)
        sim.parameters = {inst: {} for inst in sim.files}  # nothing of the previous run's
        sim.set_parameters(run.loop.parameters())
        res = _simulate(sim, run)
        sc = run.settings()
        out.summary = summarise(res, run.loop.key, sc)
        if res.divergence is not None:
            out.divergence = res.divergence.describe()
        elif run.learned:
            out.learned, out.series = _learned(res, sc)
    except KeyboardInterrupt:
        raise
    except Exception as e:  # a failing run is an outcome, never a crashed study
        out.error = f"{type(e).__name__}: {e}\n{traceback.format_exc(limit=4)}"
    out.wall_s = time.perf_counter() - wall0
    return out


def _simulate(sim, run: StudyRun):
    sc = run.settings()
    n = run.loop.n_joints
    record = record_for(sim, n) + (leakage.weight_names(n, 5) if run.learned else [])
    every = max(1, round(SCENARIOS[run.scenario].record_every * DEFAULT_H / run.h))
    res = sim.run(h=run.h, t_stop=run.t_stop, scheme=run.scheme, record=record, record_every=every,
                  bound=sc.bound, progress=False, stats_from=sc.transient, events=run.loop.events_until(run.t_stop))
    if res.interrupted:
        raise KeyboardInterrupt
    return res


def _learned(res, sc: Scenario) -> tuple[dict, dict]:
    """The learned-model summary of an ARNN run and a thinned series of ``Mhat_11, M_11, Ghat_1, G_1``."""
    params = res.metadata["parameters_in_effect"]
    sig = leakage.signals_of(res, params["controller"], sc.n_joints)
    model = leakage.learned_model(sig, params["plant"], sc.transient)
    M_hat, G_hat = leakage.estimates(sig)
    step = max(1, len(sig.t) // (SERIES_POINTS - 1))
    M, G = leakage.true_model(sig.q[::step], params["plant"])
    series = {"t": sig.t[::step].tolist(), "M_hat_11": M_hat[::step, 0, 0].tolist(), "M_11": M[:, 0, 0].tolist(),
              "G_hat_1": G_hat[::step, 0].tolist(), "G_1": G[:, 0].tolist()}
    return strict_json.clean(model.to_json()), strict_json.clean(series)


class Workers:
    """Runs :class:`~cosim.experiments.sensitivity.StudyRun` objects here, in local worker processes or on Dask.

    Parameters
    ----------
    fmus
        Model identifier -> FMU path.
    workers
        Local processes (``None``: every core; 1: this process).
    scheduler
        A Dask scheduler address (``"tcp://host:port"``) or a :class:`distributed.Client`;
        overrides ``workers``.
    """

    def __init__(self, fmus: Mapping[str, str | os.PathLike], workers: int | None = None, scheduler=None) -> None:
        self.workers = int(workers) if workers else (os.cpu_count() or 1)
        if self.workers < 1:
            raise SensitivityError(f"workers must be >= 1, not {workers!r}")
        self.scheduler = scheduler
        self.sources = {k: FMUSource.from_path(k, p, embed=scheduler is not None) for k, p in fmus.items()}
        self.sha = {k: s.sha256 for k, s in self.sources.items()}

    @property
    def backend(self) -> str:
        if self.scheduler is not None:
            return f"dask {self.scheduler if isinstance(self.scheduler, str) else 'client'}"
        return "in-process" if self.workers == 1 else f"{self.workers} local processes"

    def map(self, runs: Sequence[StudyRun]) -> Iterator[tuple[int, RunOutcome]]:
        """``(index, outcome)`` as the runs complete (any order)."""
        if not runs:
            return
        if self.scheduler is not None:
            yield from self._dask(runs)
        elif self.workers == 1:
            for i, r in enumerate(runs):
                yield i, execute(r, self.sources)
        else:
            yield from self._local(runs)

    def _failed(self, run: StudyRun, e: BaseException) -> RunOutcome:
        return RunOutcome(run.key(self.sha), run.loop.key, error=f"worker failure: {type(e).__name__}: {e}")

    def _local(self, runs):
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=min(self.workers, len(runs)), mp_context=worker_context()) as pool:
            futures = {pool.submit(execute, r, self.sources): i for i, r in enumerate(runs)}
            try:
                for fut in as_completed(futures):
                    i = futures[fut]
                    try:
                        yield i, fut.result()
                    except Exception as e:  # the worker died
                        yield i, self._failed(runs[i], e)
            except BaseException:
                for fut in futures:
                    fut.cancel()
                raise

    def _dask(self, runs):
        try:
            from distributed import Client, as_completed
        except ImportError as e:  # pragma: no cover - distributed is a dependency
            raise SensitivityError(f"--scheduler needs the 'distributed' package ({e})") from None
        own = isinstance(self.scheduler, str)
        try:
            client = Client(self.scheduler, timeout=SCHEDULER_TIMEOUT) if own else self.scheduler
        except (OSError, TimeoutError) as e:
            raise SchedulerUnreachable(
                f"cannot reach the Dask scheduler at {self.scheduler} within {SCHEDULER_TIMEOUT:g} s ({e}); "
                "start it ('dask scheduler', then 'dask worker <address>') or drop --scheduler") from None
        try:
            scattered = client.scatter(dict(self.sources), broadcast=True)
            futures = {client.submit(execute, r, scattered, pure=False): i for i, r in enumerate(runs)}
            for fut in as_completed(list(futures)):
                i = futures[fut]
                try:
                    yield i, fut.result()
                except Exception as e:  # the cluster lost the task
                    yield i, self._failed(runs[i], e)
        finally:
            if own:
                client.close()


class OutcomeCache:
    """Completed outcomes by key, ``<folder>/<key>.json`` with a checksum of its content; a
    damaged or altered entry is run again, an outcome with an error is not stored."""

    def __init__(self, folder: str | os.PathLike | None) -> None:
        self.folder = None if folder is None else Path(folder)

    def get(self, key: str) -> RunOutcome | None:
        if self.folder is None or not (self.folder / f"{key}.json").is_file():
            return None
        try:
            entry = json.loads((self.folder / f"{key}.json").read_text())
            if entry["sha256"] != _digest(entry["outcome"]) or entry["outcome"]["key"] != key:
                return None
            return RunOutcome.from_json(entry["outcome"])
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def put(self, out: RunOutcome) -> None:
        if self.folder is None or out.error:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        body = strict_json.clean(out.to_json())
        atomic_write_text(self.folder / f"{out.key}.json",
                          strict_json.dumps({"outcome": body, "sha256": _digest(body)}, indent=None))


def _digest(body) -> str:
    return hashlib.sha256(json.dumps(body, sort_keys=True, allow_nan=False).encode()).hexdigest()


def run_plan(p: Plan, workers: Workers, cache: OutcomeCache | None = None,
             progress: Callable[[int, int], None] | None = None) -> tuple[list[RunOutcome], dict]:
    """Every run of ``p`` (the cached ones read back); the outcomes in plan order and the timing."""
    cache = cache or OutcomeCache(None)
    t0 = time.perf_counter()
    keys = [r.key(workers.sha) for r in p.runs]
    out: list[RunOutcome | None] = [cache.get(k) for k in keys]
    todo = [i for i, o in enumerate(out) if o is None]
    if progress:
        progress(len(p.runs) - len(todo), len(p.runs))
    for j, o in workers.map([p.runs[i] for i in todo]):
        out[todo[j]] = o
        cache.put(o)
        if progress:
            progress(1, 0)
    fresh = set(todo)
    timing = {"runs": len(p.runs), "run_now": len(todo), "cached": len(p.runs) - len(todo),
              "wall_s": time.perf_counter() - t0, "run_s": sum(o.wall_s for i, o in enumerate(out) if i in fresh),
              "run_s_all": sum(o.wall_s for o in out), "backend": workers.backend}
    return out, timing  # type: ignore[return-value]


def run_sensitivity(
    varied: Sequence[str] | None = None,
    t_stop: float = T_STOP,
    h: float = DEFAULT_H,
    fmu_dir: str | Path = Path("build") / "fmus",
    workers: int | None = None,
    scheduler=None,
    cache_dir: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    log: Callable[..., None] = print,
) -> SensitivityStudy:
    """The study as a function: plan the grid of ``varied`` readings (default: all), build the FMUs,
    run (cached), evaluate (:class:`~cosim.experiments.sensitivity.SensitivityStudy`)."""

    names = list(rd.BY_NAME) if varied is None else list(dict.fromkeys(varied))
    for n in names:
        rd.reading(n)
    selections = rd.grid(names)
    p = plan(selections, t_stop, h, varied=names)
    log(f"claims: {len(selections)} readings ({' x '.join(str(len(rd.reading(n).choices)) for n in names) or '1'}), "
        f"{len(p.runs)} distinct runs of {t_stop:g} s at h = {h:g} s", flush=True)
    fmus = build_fmus([PLANT.identifier, RBFNN.identifier, *(r.loop.controller for r in p.runs)], fmu_dir)
    pool = Workers(fmus, workers, scheduler)
    outcomes, timing = run_plan(p, pool, OutcomeCache(cache_dir), progress)
    return SensitivityStudy(p, outcomes, timing)


