"""Running the cases of a step-size study: one run in a worker, the cache, local and Dask executors.

One run (:func:`execute`) happens in a worker process: it materialises the
two FMU files (:class:`FMUSource`: a path on this machine, or the file's
bytes sent with the task, written once per worker into a private folder
named by their sha256), co-simulates with :class:`cosim.master.cosimulation.CoSimulation`
and returns an :class:`Outcome`: one table row (verdict, metrics, timing)
plus the recorded ``q`` at the sampled instants, from which the parent later
computes the deviation from the reference run.  It never raises: an
exception (a bad parameter, a crashed FMU call, ...) becomes a row with
``status = "error"`` and the error text, and a run that diverges is a normal
row (``verdict = "diverged"``, ``t_diverged``) that stopped at the step where
it diverged, so unstable steps cost little.

Executors (:class:`Executor`): ``workers = 1`` runs in this process;
``workers > 1`` uses a :class:`concurrent.futures.ProcessPoolExecutor` whose
workers are forked from a fork server that has imported :data:`WORKER_MODULES`
and nothing else (``forkserver`` start method; ``spawn`` where there is none,
on Windows): no FMU library or CasADi state of the caller is inherited, and the
imports are paid once, not once per worker (:func:`start_workers` starts the
server early, so that they overlap the caller's own set-up);
``scheduler="tcp://host:port"`` (or a :class:`distributed.Client`) sends the
runs to a Dask distributed cluster, with the FMU bytes scattered to every
worker once.  A worker that dies turns the runs it held into error rows.
The results do not depend on the executor or the number of workers: each
run is a deterministic function of its :class:`~cosim.studies.plan.Case`, and
the rows are put back in plan order.

Cache (:class:`RunCache`): ``<folder>/<key>.json`` (the row) and
``<key>.npz`` (the samples), written atomically, keyed by
:meth:`cosim.studies.plan.Case.key` (sha256 of the inputs and of both FMU
files).  Completed runs (``status = "ok"``, whatever their verdict) are
cached; error rows are not, so a restart retries them.
"""

from __future__ import annotations

import atexit
import hashlib
import io
import json
import multiprocessing
import os
import tempfile
import time as _time
import traceback
import zipfile
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import as_completed as done
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.experiments.closed_loop import ClosedLoop
from cosim.experiments.metrics import run_metrics
from cosim.master.cosimulation import CoSimulation
from cosim.master.fmu import load_fmu, sha256_of
from cosim.results import strict_json
from cosim.results.atomic import atomic_write_bytes, atomic_write_text
from cosim.studies.plan import Case, SweepError
from cosim.studies.row import JointNumbers, StudyRow
from cosim.studies.verdict import actuator_limits, blend_in_time, judge


@dataclass(frozen=True)
class FMUSource:
    """An FMU file for a worker: a local ``path``, or its bytes (``data``) to write on the worker."""

    identifier: str
    sha256: str
    path: str = ""
    data: bytes = b""

    @classmethod
    def from_path(cls, identifier: str, path: str | os.PathLike, embed: bool = False) -> FMUSource:
        """Describe ``path``; with ``embed=True`` carry its bytes (for workers on other machines)."""
        p = Path(path).resolve()
        if not p.is_file():
            raise SweepError(f"FMU file {p} of {identifier!r} does not exist; build it with 'arnn-cosim build'")
        return cls(identifier, sha256_of(p), str(p), p.read_bytes() if embed else b"")

    def materialise(self) -> Path:
        """A local path holding this FMU: ``path`` if it exists with the right hash, else the bytes written out."""
        if self.path and Path(self.path).is_file() and not self.data:
            return Path(self.path)
        if not self.data:
            raise SweepError(f"FMU {self.identifier!r}: {self.path} is not on this worker and no bytes were sent")
        folder = Path(tempfile.gettempdir()) / f"arnn_cosim_fmus_{os.getuid() if hasattr(os, 'getuid') else 0}"
        folder.mkdir(parents=True, exist_ok=True)
        target = folder / f"{self.identifier}-{self.sha256[:16]}.fmu"
        if not (target.is_file() and sha256_of(target) == self.sha256):
            atomic_write_bytes(target, self.data)
        return target


@dataclass
class Outcome:
    """What one run returns: its row, and ``q`` (rows x n) at the recorded times."""

    row: StudyRow
    time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    extras: dict = field(default_factory=dict)


def _base_row(case: Case, key: str) -> StudyRow:
    return StudyRow(key=key, loop=case.loop.key, label=case.loop.label, controller=case.loop.controller,
                    variation=case.variation.label, scheme=case.scheme, h=float(case.h), t_stop=float(case.t_stop),
                    phase=case.phase, n_steps=int(round(case.t_stop / case.h)))


def _run_parameters(sim, case: Case) -> tuple[dict[str, dict[str, float]], list[str]]:
    """The parameters of ``case`` for ``sim``, and the variation's names this loop's FMUs do not have.

    A variation is crossed with every loop, so its values apply where the
    FMU has the parameter (an RBF width does not apply to the PD law); the
    names left out are returned (and listed in the row).  The loop's own
    overrides are not filtered: a wrong name there is an error.
    """
    params = case.parameters()
    loop_own = case.loop.parameters()
    ignored = []
    for inst, extra in (("plant", case.variation.plant_parameters), ("controller", case.variation.controller_parameters)):
        have = {v.name for v in sim.descriptions[inst].modelVariables if v.causality == "parameter"}
        own = loop_own[inst]
        for name, _ in extra:
            if name not in have and name not in own:
                params[inst].pop(name, None)
                ignored.append(f"{inst}.{name}")
    if case.variation.payload:
        name = f"m[{case.loop.n_joints}]"
        base = params["plant"].get(name)
        if base is None:
            v = {x.name: x for x in sim.descriptions["plant"].modelVariables}.get(name)
            if v is None or v.start is None:
                raise SweepError(f"payload: the plant FMU has no parameter {name!r} with a start value")
            base = float(v.start)
        params["plant"][name] = float(base) + case.variation.payload
    return params, ignored



#: What a local worker imports to run a case, once, in the fork server (module docstring).
WORKER_MODULES = ("cosim.studies.runner", "cosim.studies.verdict", "cosim.master.cosimulation",
                  "cosim.experiments.scenarios")


def worker_context():
    """The multiprocessing context of local workers: ``forkserver`` preloading
    :data:`WORKER_MODULES` where the platform has it, else ``spawn``."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(WORKER_MODULES))
    return ctx


def start_workers() -> None:
    """Start the fork server of the local workers now (no-op with ``spawn``): its imports then
    run while the caller builds FMUs and plans, instead of after."""
    if worker_context().get_start_method() == "forkserver":
        from multiprocessing import forkserver  # POSIX only

        forkserver.ensure_running()


def _longest_first(cases: Sequence[Case], index: Sequence[int]) -> list[tuple[int, Case]]:
    """``(index, case)`` pairs, the runs of most communication steps first (stable otherwise).

    Workers take the runs in submission order; with the longest first (the finest steps), the
    last runs to start are short, so no worker is left with a long run while the others idle
    (longest-processing-time-first scheduling).  The outcomes are put back in plan order.
    """
    return sorted(zip(index, cases), key=lambda ic: -ic[1].t_stop / ic[1].h)


#: This process's extracted FMUs by sha256 (filled on first use, removed at exit), so
#: a worker extracts each FMU once, not once per run.
_LOADED: dict = {}


def _loaded(source: FMUSource):
    """The extracted :class:`cosim.master.fmu.FMUFile` of ``source`` in this process."""
    f = _LOADED.get(source.sha256)
    if f is None:
        if not _LOADED:
            atexit.register(_close_loaded)
        f = _LOADED[source.sha256] = load_fmu(source.materialise())
    return f


def _close_loaded() -> None:
    for sim in _SIMS.values():
        sim.release()
    _SIMS.clear()
    for f in _LOADED.values():
        f.close()
    _LOADED.clear()


#: This process's co-simulations by (plant, controller, n): their FMU instances are reset with
#: fmi2Reset and reused by the next run of the same loop instead of being instantiated again.
_SIMS: dict = {}


def _cosimulation(loop: ClosedLoop, fmus: Mapping[str, FMUSource]) -> CoSimulation:
    """This process's co-simulation of ``loop``'s FMUs and connections (made on first use)."""
    members = {inst: fmus[ident] for inst, ident in loop.members().items()}
    key = (*(s.sha256 for s in members.values()), loop.n_joints)
    sim = _SIMS.get(key)
    if sim is None:
        files = {inst: _loaded(source) for inst, source in members.items()}
        sim = _SIMS[key] = CoSimulation(files, loop.connections(), reuse_instances=True)
    return sim


def execute(case: Case, fmus: Mapping[str, FMUSource]) -> Outcome:
    """Run ``case`` (in a worker); never raises (an exception becomes an error row), except on Ctrl-C.

    A run interrupted by Ctrl-C raises :class:`KeyboardInterrupt` instead of
    returning its partial result, so it is neither a row nor cached.
    """
    sha = {k: s.sha256 for k, s in fmus.items()}
    row = _base_row(case, case.key(sha))
    wall0 = _time.perf_counter()
    try:
        res, limits, blend = _simulate(case, fmus, row)
        n = case.loop.n_joints
        row.judged(judge(res, n, case.recording.thresholds, limits, blend))
        if res.divergence is not None:
            row.divergence = res.divergence.describe()
        row.steps_done = int(res.divergence.step) if res.divergence is not None else row.n_steps
        row.joints = tuple(JointNumbers(m.rms_error, m.max_error_after, m.peak_torque, m.rms_torque_after)
                           for m in run_metrics(res, case.loop.key, n, case.t_stop / 2))
        q = np.column_stack([res[f"plant.q[{i}]"] for i in range(1, n + 1)]) if len(res) else np.zeros((0, n))
        extras = {"parameters_in_effect": res.metadata.get("parameters_in_effect", {})}
        row.wall_s = _time.perf_counter() - wall0
        return Outcome(row, res.time.copy(), q, extras)
    except Exception as e:  # a failing run is a row, never a crashed study
        row.errored(f"{type(e).__name__}: {e}", traceback.format_exc(limit=6))
        row.wall_s = _time.perf_counter() - wall0
        return Outcome(row)


def _simulate(case: Case, fmus: Mapping[str, FMUSource], row: StudyRow):
    """The co-simulation of ``case`` (the variation's names its FMUs lack noted in ``row``), the
    loop's actuator limits (:func:`cosim.studies.verdict.actuator_limits`; ``None``: none) and its
    reference blend-in time (:func:`cosim.studies.verdict.blend_in_time`; 0: none).

    Recorded: ``q, qd`` and the torque the plant received, ``plant.tau``, and the controller's
    ``tau, q_d, z1, z2``; the window statistics from the verdict's settle time on
    (:meth:`cosim.studies.verdict.Thresholds.settle_time`) count every step's torque, and the
    points at an actuator limit.
    """
    lp, n = case.loop, case.loop.n_joints
    sim = _cosimulation(lp, fmus)
    params, ignored = _run_parameters(sim, case)
    sim.parameters = {inst: {} for inst in sim.files}  # nothing of the previous case's
    sim.set_parameters(params)
    if ignored:
        row.ignored_parameters = " ".join(ignored)
    have = {f"{i}.{v}" for i in sim.files for v in sim.variables(i)}
    record = [f"plant.{b}[{i}]" for b in ("q", "qd", "tau") for i in range(1, n + 1)]
    record += [f"controller.{b}[{i}]" for b in ("tau", "q_d", "z1", "z2") for i in range(1, n + 1)
               if f"controller.{b}[{i}]" in have]
    values = _values(sim, "controller", params["controller"])
    limits, blend = actuator_limits(values, n), blend_in_time(values)
    stats_from = min(case.t_stop, case.recording.thresholds.settle_time(blend))
    res = sim.run(h=case.h, t_stop=case.t_stop, scheme=case.scheme, record=record,
                  record_every=case.recording.record_every(case.h), bound=case.recording.bound,
                  progress=False, stats_from=stats_from, events=lp.events_until(case.t_stop),
                  stats_limits={f"plant.tau[{i + 1}]": lim for i, lim in enumerate(limits)} if limits else None)
    if res.interrupted:  # Ctrl-C: the master returned a partial run; never record or cache it
        raise KeyboardInterrupt
    return res, limits, blend


def _values(sim, instance: str, overrides: Mapping[str, float]) -> dict[str, float]:
    """The parameter values ``instance`` runs with: its FMU's start values, then ``overrides``."""
    starts = {v.name: float(v.start) for v in sim.descriptions[instance].modelVariables
              if v.causality == "parameter" and v.type == "Real" and v.start is not None}
    return {**starts, **{k: float(v) for k, v in overrides.items()}}


def error_outcome(case: Case, sha: Mapping[str, str], error: BaseException) -> Outcome:
    """The row of a run whose worker failed (died, lost, or could not unpickle the task)."""
    row = _base_row(case, case.key(sha))
    row.errored(f"worker failure: {type(error).__name__}: {error}")
    return Outcome(row)


#: How often a case whose Dask future the cluster lost is submitted again.
DASK_RETRIES = 1

#: How long to wait for a Dask scheduler to answer (s).
SCHEDULER_TIMEOUT = 30.0


class SchedulerUnreachable(SweepError):
    """The Dask scheduler given does not answer (an environment error: exit status 3)."""

    exit_status = 3


class RunCache:
    """Completed runs by key: ``<folder>/<key>.json`` and ``<key>.npz`` (see the module docstring)."""

    def __init__(self, folder: str | os.PathLike | None) -> None:
        self.folder = Path(folder) if folder is not None else None

    def get(self, key: str) -> Outcome | None:
        """The cached outcome of ``key``, or ``None`` when absent or not intact (then it is run again).

        An entry is intact when its JSON parses, its own checksum matches its content and the
        ``.npz`` has the SHA-256 the JSON records: a truncated, altered or mismatched entry is never
        used.
        """
        if self.folder is None:
            return None
        j, z = self.folder / f"{key}.json", self.folder / f"{key}.npz"
        if not (j.is_file() and z.is_file()):
            return None
        try:
            entry = json.loads(j.read_text())
            body = {k: entry[k] for k in ("row", "extras", "npz_sha256", "nonfinite")}
            if entry.get("sha256") != _digest(body) or entry["row"].get("key") != key:
                return None
            data_bytes = z.read_bytes()
            if hashlib.sha256(data_bytes).hexdigest() != body["npz_sha256"]:
                return None
            row = StudyRow.from_dict({**body["row"], **{k: float(v) for k, v in body["nonfinite"].items()}})
            with np.load(io.BytesIO(data_bytes)) as data:
                return Outcome(row, data["time"], data["q"], body["extras"])
        except (OSError, ValueError, KeyError, TypeError, AttributeError, zipfile.BadZipFile, EOFError):
            return None  # a damaged entry is simply run again

    def put(self, out: Outcome) -> None:
        """Store a completed run (an error row is not stored: a restart retries it)."""
        if self.folder is None or not out.row.ok:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        key = out.row.key
        buf = io.BytesIO()
        np.savez(buf, time=out.time, q=out.q)
        atomic_write_bytes(self.folder / f"{key}.npz", buf.getvalue())
        row = out.row.to_dict()
        # strict JSON has no NaN: a non-finite row value is stored as text beside the row
        nonfinite = {k: repr(float(v)) for k, v in row.items()
                     if isinstance(v, (float, np.floating)) and not np.isfinite(v)}
        body = strict_json.clean({"row": row, "extras": out.extras, "nonfinite": nonfinite,
                                  "npz_sha256": hashlib.sha256(buf.getvalue()).hexdigest()})
        atomic_write_text(self.folder / f"{key}.json", strict_json.dumps({**body, "sha256": _digest(body)}, indent=None))


def _digest(body) -> str:
    """SHA-256 of a cache entry's content, independent of key order and formatting."""
    return hashlib.sha256(json.dumps(body, sort_keys=True, allow_nan=False).encode()).hexdigest()


class Executor:
    """Runs lists of cases on one of the back ends (see the module docstring); use as a context manager.

    Parameters
    ----------
    fmus
        Model identifier -> FMU path.
    workers
        Local processes (``None``: every core, :func:`os.cpu_count`).
    scheduler
        Dask scheduler address (``"tcp://host:port"``) or a
        :class:`distributed.Client`; overrides ``workers``.
    cache
        The run cache (skips completed runs).
    progress
        A callable ``progress(n_done_increment, n_total_increment)``, or ``None``; when it has a
        method ``outcome(case, outcome)``, that is called with every run made or read back.
    """

    def __init__(self, fmus: Mapping[str, str | os.PathLike], workers: int | None = None,
                 scheduler=None, cache: RunCache | None = None,
                 progress: Callable[[int, int], None] | None = None) -> None:
        self.scheduler = scheduler
        self.workers = int(workers) if workers else (os.cpu_count() or 1)
        if self.workers < 1:
            raise SweepError(f"workers must be >= 1, not {workers!r}")
        embed = scheduler is not None
        self.sources = {k: FMUSource.from_path(k, p, embed=embed) for k, p in fmus.items()}
        self.sha = {k: s.sha256 for k, s in self.sources.items()}
        self.cache = cache or RunCache(None)
        self.progress = progress
        self.n_cached = 0
        self.n_run = 0
        self._pool = None
        self._client = None
        self._own_client = False
        self._scattered = None

    # -- back ends -------------------------------------------------------

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._client is not None and self._own_client:
            self._client.close()
        self._client = None

    @property
    def backend(self) -> str:
        if self.scheduler is not None:
            return f"dask {self.scheduler if isinstance(self.scheduler, str) else 'client'}"
        return "in-process" if self.workers == 1 else f"{self.workers} local processes"

    def _dask(self):
        if self._client is None:
            try:
                from distributed import Client
            except ImportError as e:  # pragma: no cover
                raise SweepError(f"--scheduler needs the 'distributed' package ({e}); pip install 'dask[distributed]'") from None
            if isinstance(self.scheduler, str):
                try:
                    self._client = Client(self.scheduler, timeout=SCHEDULER_TIMEOUT)
                except (OSError, TimeoutError) as e:
                    raise SchedulerUnreachable(
                        f"cannot reach the Dask scheduler at {self.scheduler} within {SCHEDULER_TIMEOUT:g} s "
                        f"({e}); start it ('dask scheduler', then 'dask worker <address>') or drop --scheduler"
                    ) from None
                self._own_client = True
            else:
                self._client = self.scheduler
            self._scattered = self._client.scatter(dict(self.sources), broadcast=True)
        return self._client

    def _local_pool(self):
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=worker_context())
        return self._pool

    # -- running -----------------------------------------------------------

    def run(self, cases: Sequence[Case]) -> list[Outcome]:
        """Outcomes of ``cases`` in their order (cached ones read back, the others run)."""
        out: list[Outcome | None] = [None] * len(cases)
        todo = []
        for i, c in enumerate(cases):
            hit = self.cache.get(c.key(self.sha))
            if hit is not None:
                hit.row.cached = True
                out[i] = hit
                self.n_cached += 1
            else:
                todo.append(i)
        report = getattr(self.progress, "outcome", None)
        if self.progress:
            self.progress(len(cases) - len(todo), len(cases))
        if report is not None:
            for i in sorted(set(range(len(cases))) - set(todo)):
                report(cases[i], out[i])
        if todo:
            for i, o in self._run_fresh([cases[i] for i in todo], todo):
                o.row.cached = False
                self.cache.put(o)
                out[i] = o
                self.n_run += 1
                if self.progress:
                    self.progress(1, 0)
                if report is not None:
                    report(cases[i], o)
        return out  # type: ignore[return-value]

    def submit(self, fn: Callable, items: Sequence) -> list:
        """Start ``fn(item)`` for every item on this back end, beside the runs to come; the handles
        for :meth:`gather` (in this process: nothing starts before :meth:`gather`).  ``fn`` and the
        items must be picklable, and ``fn`` should not raise."""
        if self.scheduler is not None:
            return [self._dask().submit(fn, item, pure=False) for item in items]
        if self.workers == 1:
            return [(fn, item) for item in items]
        return [self._local_pool().submit(fn, item) for item in items]

    def gather(self, handles: Sequence) -> list:
        """The results of :meth:`submit`'s handles, in order; a failure is its exception object."""
        out = []
        for handle in handles:
            try:
                out.append(handle[0](handle[1]) if isinstance(handle, tuple) else handle.result())
            except Exception as e:  # a dead worker, a lost future: the caller reports it
                out.append(e)
        return out

    def _run_on_dask(self, cases: Sequence[Case], index: Sequence[int]):
        """``(index, outcome)`` as the Dask cluster completes them.

        ``execute`` never raises, so a failed future is the cluster's: a worker killed with the
        task or with the only copy of the FMU bytes it needs (the scheduler then cancels the
        task).  Such a case is submitted again, once, with the FMU bytes scattered anew; a second
        failure is an error row.
        """
        from distributed import as_completed  # the optional Dask back end

        client = self._dask()
        futures = {client.submit(execute, c, self._scattered, pure=False): (i, c, 0)
                   for i, c in _longest_first(cases, index)}
        pending = as_completed(list(futures))
        for fut in pending:
            i, c, tries = futures.pop(fut)
            try:
                yield i, fut.result()
            except Exception as e:  # the worker died or the task could not run
                if tries >= DASK_RETRIES:
                    yield i, error_outcome(c, self.sha, e)
                    continue
                self._scattered = client.scatter(dict(self.sources), broadcast=True)
                again = client.submit(execute, c, self._scattered, pure=False)
                futures[again] = (i, c, tries + 1)
                pending.add(again)

    def _run_fresh(self, cases: Sequence[Case], index: Sequence[int]):
        if self.scheduler is None and self.workers == 1:
            for i, c in zip(index, cases):
                yield i, execute(c, self.sources)
            return
        if self.scheduler is not None:
            yield from self._run_on_dask(cases, index)
            return
        pool = self._local_pool()
        futures = {pool.submit(execute, c, self.sources): (i, c) for i, c in _longest_first(cases, index)}
        broken = False
        for fut in done(futures):
            i, c = futures[fut]
            try:
                yield i, fut.result()
            except Exception as e:
                broken = broken or isinstance(e, BrokenProcessPool)
                yield i, error_outcome(c, self.sha, e)
        if broken:  # start a fresh pool for the next round
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
