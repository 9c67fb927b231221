"""Step-size sensitivity studies: the Python API behind ``arnn-cosim sweep``.

Usage::

    from cosim.studies.sweep import default_loops, run_sweep

    study = run_sweep(default_loops(), fmus={"ManipulatorPlant": "build/fmus/ManipulatorPlant.fmu", ...},
                      t_stop=2.0, workers=None, cache_dir="results/sweep/cache")
    print(study.summary())
    study.save("results/sweep")          # table.csv, table.json, summary.txt, figures/*.png

What a study does, in order:

1. **Grid.** Every (loop, variation, scheme, h) of the grid
   (:func:`cosim.studies.plan.plan_grid`) is run once, in parallel
   (:class:`cosim.studies.runner.Executor`: local processes by default, all cores;
   a Dask cluster with ``scheduler=``), completed runs read from the cache.
   Each run gets a verdict (:func:`cosim.studies.verdict.judge`: five named criteria and the
   rule that combines them; the row holds each criterion's value).
2. **Deviation and order.** Per group (loop, variation, scheme), every grid
   run's ``q`` is compared with the finest grid run's
   (:func:`cosim.studies.convergence.deviation`, max and RMS per joint), and the
   observed order is taken from successive halvings among the *stable*
   grid runs (:func:`cosim.studies.convergence.observed_orders`,
   :func:`~cosim.studies.convergence.asymptotic_range`).
3. **Stable set.** Per group, ``h`` is sampled densely (``density`` samples per octave) over
   the region where the grid's verdict changes, with runs of ``boundary_t_stop``, and every
   transition between neighbouring samples is bisected to ``rtol``
   (:mod:`cosim.studies.search`): the stable set as intervals, and the guaranteed limit, the
   largest sampled ``h`` below which every sampled step is stable
   (:mod:`cosim.studies.stable_set`).  Which steps are run depends only on verdicts, never on
   timing or the number of workers, so the study is the same whatever runs it.
4. **Prediction** (``predict=True``). Per group, the step where the growth of perturbations of the linearised
   communication step, along the converged trajectory, crosses 0
   (:mod:`cosim.studies.prediction`), beside the guaranteed limit, with its relative error.
   It runs beside the stable set's runs, on the same workers, and is cached as they are.

Rows: one per run (grid, dense and bisection), the columns listed in
:data:`~cosim.studies.row.COLUMNS` plus per-joint metrics (``rms_error[i]``,
``max_error_after[i]`` with the transient ``t_stop/2``, ``peak_torque[i]``,
``rms_torque_after[i]``) and deviations (``dev_max[i]``, ``dev_rms[i]``).

Defaults (:data:`DEFAULT_STEPS`, :data:`DEFAULT_T_STOP`, :data:`DEFAULT_BOUNDARY_T_STOP`, :data:`DEFAULT_RTOL`)
---------------------------------------------------------------------------------------------------------------
``t_stop = 2 s`` (grid runs)
    Long enough for every controller's start transient (errors decay with
    ``exp(-L1 t)`` and the PD's slower mode in well under a second), so the
    deviations between halvings measure the step's effect on the whole motion; short enough
    that the grid takes seconds on two cores.
``boundary_t_stop = 10 s`` (stable set)
    Just above a limit the sampled loop grows slowly (a limit cycle whose amplitude
    doubles in seconds): 2 s runs call such steps stable, and put the PD and backstepping limits
    6-8 % too high.  Every dense sample and every bisection step runs 10 s.
steps ``4 ms 2^-k`` (:func:`default_steps`)
    From 4 ms (8 ms for the servo design, whose stable region reaches past 4 ms), past every
    limit (PD and backstepping about 1 ms, RBFNN 0.9 ms, ARNN 36 us with Gauss-Seidel), down to
    15.6 us (``k = 8``) for PD, backstepping, RBFNN and the servo design, and to 3.9 us
    (``k = 10``) for the ARNN, whose stable region is two decades lower: every controller gets
    a region to sample densely and at least two stable halvings for the order (four or more
    for all but the ARNN).
``density = 8`` samples per octave
    A spacing of 9 %: narrower than the narrowest band of the other verdict a study must find
    (the servo ARNN's unstable band at 5.0-5.6 ms is 12 % wide), :mod:`cosim.studies.stable_set`.
``rtol = 0.01``
    Every transition bracketed to 1 %: four bisection rounds from a 9 % spacing.

Both schemes, the four controllers with the disturbance on, and the ARNN's servo design.

Workers
-------
Local workers are forked from a fork server that has imported the study's modules and nothing
else (no inherited FMU library or CasADi state; :mod:`cosim.studies.runner`), or started with
``spawn`` where there is no fork server (Windows).  Either way each worker imports the calling
script (as ``__mp_main__``): call :func:`run_sweep` from under ``if __name__ == "__main__":`` in a
script, or every run becomes an error row ("worker failure: BrokenProcessPool").
"""

from __future__ import annotations

import csv
import functools
import io
import math
import sys
import time as _time
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from cosim.experiments.closed_loop import ClosedLoop
from cosim.experiments.scenarios import ARNN_DIST, ARNN_SERVO, BACKSTEPPING_DIST, PD_DIST, RBFNN_DIST
from cosim.experiments.text import wrap
from cosim.master.drive import stderr_is_terminal
from cosim.results import strict_json
from cosim.results.atomic import atomic_write_text
from cosim.studies.convergence import OrderRange, asymptotic_range, deviation, observed_orders
from cosim.studies.plan import NOMINAL, Case, Recording, SweepError, Variation, halving_grid, plan_grid
from cosim.studies.plots import error_figure, stability_figure
from cosim.studies.prediction import Prediction, PredictionCache, matching_specs, predict, prediction_task
from cosim.studies.row import COLUMNS, Deviation, StudyRow
from cosim.studies.runner import Executor, Outcome, RunCache
from cosim.studies.search import grid_sets, search
from cosim.studies.stable_set import DEFAULT_DENSITY, StableSet

#: Default stop time of every run (s); see the module docstring.
DEFAULT_T_STOP = 2.0
#: Largest default grid step (s): past every controller's limit; per loop key, see DEFAULT_H_MAX_OF.
DEFAULT_H_MAX = 4e-3
#: Largest default grid step of the loops whose stable region reaches past DEFAULT_H_MAX (s).
DEFAULT_H_MAX_OF: Mapping[str, float] = MappingProxyType({"arnn_servo": 8e-3})
#: Smallest default grid step per loop key (s); others: ``DEFAULT_H_MIN_OTHERS``.
DEFAULT_H_MIN: Mapping[str, float] = MappingProxyType({"arnn_dist": 3.9e-6})
DEFAULT_H_MIN_OTHERS = 1.5e-5
#: The default grid of a controller without an entry in DEFAULT_H_MIN: 4 ms 2^-k, k = 0..8.
DEFAULT_STEPS: tuple[float, ...] = tuple(halving_grid(DEFAULT_H_MAX, DEFAULT_H_MIN_OTHERS))


def default_steps(loops: Sequence[ClosedLoop]) -> dict[str, list[float]]:
    """``{loop key: grid}``: ``4 ms 2^-k`` (from 8 ms for the servo design) down to the controller's
    :data:`DEFAULT_H_MIN` (module docstring)."""
    return {lp.key: halving_grid(DEFAULT_H_MAX_OF.get(lp.key, DEFAULT_H_MAX),
                                 DEFAULT_H_MIN.get(lp.key, DEFAULT_H_MIN_OTHERS))
            for lp in loops}
#: Default stop time of the boundary search's runs (s); see the module docstring.
DEFAULT_BOUNDARY_T_STOP = 10.0
#: Default relative tolerance of the bisection of every transition.
DEFAULT_RTOL = 0.01

def default_loops(keys: Collection[str] | None = None) -> list[ClosedLoop]:
    """The four controllers of the scenarios against the paper arm, with the disturbance (``tau_d = 2 sin t``),
    and the ARNN's servo-rate design for 1 ms (its largest stable step beside the paper law's).

    ``keys`` (loop keys such as ``"pd_dist"``) keeps only those loops, in this order.
    """
    runs = (ARNN_DIST, RBFNN_DIST, BACKSTEPPING_DIST, PD_DIST, ARNN_SERVO)
    return [r for r in runs if keys is None or r.key in keys]


@dataclass
class GroupResult:
    """The derived results of one (loop, variation, scheme) group: order, stable set, prediction."""

    loop: str
    label: str
    controller: str
    variation: str
    scheme: str
    order: OrderRange
    stable_set: StableSet
    prediction: Prediction | None = None
    reference_h: float | None = None
    n_errors: int = 0
    #: The settle time (s) its runs were judged from (:meth:`cosim.studies.verdict.Thresholds.settle_time`):
    #: ``t_settle``, or the end of the loop's reference blend-in if later.
    t_settle: float | None = None

    def prediction_error(self) -> float | None:
        """``h_predicted / h_guaranteed - 1``, the guaranteed limit taken at the middle of its bracket."""
        g = self.stable_set.guaranteed()
        if self.prediction is None or self.prediction.h_limit is None or g is None or g[1] is None:
            return None
        return self.prediction.h_limit / math.sqrt(g[0] * g[1]) - 1.0

    def to_json(self) -> dict:
        return {
            "loop": self.loop, "label": self.label, "controller": self.controller, "variation": self.variation,
            "scheme": self.scheme, "reference_h": self.reference_h, "n_errors": self.n_errors,
            "t_settle": self.t_settle,
            "order": {"p": _finite(self.order.p), "h_min": _finite(self.order.h_min), "h_max": _finite(self.order.h_max),
                      "n_halvings": self.order.n_halvings,
                      "halvings": [{"h": o.h, "e_h": o.e_h, "e_half": o.e_half, "p": _finite(o.p)}
                                   for o in self.order.orders]},
            "stable_set": self.stable_set.to_json(),
            "prediction": None if self.prediction is None else {**self.prediction.to_json(),
                                                                "relative_error": self.prediction_error()},
        }


def _finite(x):
    return x if isinstance(x, (int, float)) and math.isfinite(x) else None


@dataclass
class SweepResult:
    """Rows (one per run) and the derived results per group.

    The table (``to_csv``, ``to_json``) and the ``summary`` depend on the study's inputs only,
    never on the machine, the number of workers, the order in which runs completed or the cache;
    how the study was run (``wall_s``, ``backend``, ``n_run``, ``n_cached``, each row's wall time
    and cache hit) is in ``timing_json`` and ``timing``.
    """

    rows: list[StudyRow]
    groups: list[GroupResult]
    settings: dict
    wall_s: float = 0.0
    n_cached: int = 0
    n_run: int = 0
    outcomes: dict = field(default_factory=dict, repr=False)
    backend: str = ""

    # -- table -------------------------------------------------------------

    def columns(self) -> list[str]:
        names = {k for r in self.rows for k in r.to_dict(timing=False)}
        return [*COLUMNS, *sorted(names - set(COLUMNS) - {"traceback"}, key=_column_order)]

    def to_csv(self) -> str:
        buf = io.StringIO()
        columns = self.columns()
        w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for r in self.rows:
            d = r.to_dict(timing=False)
            w.writerow({k: strict_json.csv_cell(d.get(k)) for k in columns})
        return buf.getvalue()

    def to_json(self) -> dict:
        return {"settings": self.settings, "groups": [g.to_json() for g in self.groups],
                "rows": [{k: _json_value(v) for k, v in r.to_dict(timing=False).items()} for r in self.rows]}

    def timing_json(self) -> dict:
        """How the study was run: back end, wall time, runs made and read from the cache, and per row."""
        return {"backend": self.backend, "wall_s": self.wall_s, "n_run": self.n_run, "n_cached": self.n_cached,
                "rows": [{"key": r.key, "phase": r.phase, "wall_s": _json_value(r.wall_s), "cached": r.cached}
                         for r in self.rows]}

    def timing(self) -> str:
        """One line: the runs made and read from the cache, the wall time and the back end."""
        return (f"{len(self.rows)} runs ({self.n_run} run, {self.n_cached} from the cache) in {self.wall_s:.1f} s "
                f"on {self.backend}")

    def save(self, out: str | Path, figures: bool = True) -> dict[str, Path]:
        """Write ``table.csv``, ``table.json``, ``summary.txt``, ``timing.json`` and (optionally)
        ``figures/*.png`` into ``out``."""
        out = Path(out)
        written = {
            "csv": atomic_write_text(out / "table.csv", self.to_csv()),
            "json": atomic_write_text(out / "table.json", strict_json.dumps(self.to_json(), indent=1)),
            "summary": atomic_write_text(out / "summary.txt", self.summary() + "\n"),
            "timing": atomic_write_text(out / "timing.json", strict_json.dumps(self.timing_json(), indent=1)),
        }
        if figures:
            written["errors"] = error_figure(self, out / "figures" / "sweep_error_vs_h.png")
            written["stability"] = stability_figure(self, out / "figures" / "sweep_stability_map.png")
        return written

    # -- summary -------------------------------------------------------------

    def summary(self, width: int | None = None) -> str:
        """A short text summary: per group the order, the guaranteed limit, the stable set, what is
        not stable above the limit, the prediction; then the verdict counts and failures.

        One line per group when ``width`` is ``None`` (the layout of ``summary.txt``) or that
        table fits in it; else one block per group, one line per result.
        """
        s, th = self.settings, self.settings["thresholds"]
        lines = [wrap(f"step-size study: {len(self.rows)} runs; grid runs t_stop = {s['t_stop']:g} s, stable set "
                      f"from {s['boundary_t_stop']:g} s runs, {s['density']} per octave, transitions to rtol = "
                      f"{s['rtol']:g}; stable (cosim.studies.verdict): finite; after {th['t_settle']:g} s (or the end of "
                      f"the loop's reference blend-in if later: 'judged after') |tau| <= "
                      f"{th['tau_max']:g} N m (no actuator limits) or its limit, at the limit <= "
                      f"{th['saturation_tolerance']:.0%} of the time, |e| <= {th['e_tol']:g} rad, no growing "
                      "envelope", width), ""]
        head = ["loop", "variation", "scheme", "judged after [s]", "observed order (stable halvings)",
                "guaranteed stable h [s]", "stable set [s]", "not stable above (verdict h [s])", "predicted [s] (error)"]
        body = [[g.label, g.variation, g.scheme, "-" if g.t_settle is None else f"{g.t_settle:g}", _order_text(g),
                 g.stable_set.guaranteed_text(),
                 g.stable_set.intervals_text(), g.stable_set.above_text(), _prediction_text(g)]
                for g in self.groups]
        widths = [max(len(x) for x in col) for col in zip(head, *body)]
        fmt = lambda cells: "  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip()  # noqa: E731
        table = [fmt(head), fmt(["-" * w for w in widths]), *[fmt(b) for b in body]]
        if width is None or max(len(t) for t in table) <= width:
            lines += table
        else:
            for b in body:
                lines += [wrap(" / ".join(b[:3]), width),
                          *(wrap(f"    {name}: {value}", width, indent="        ")
                            for name, value in zip(head[3:], b[3:]))]
        counts: dict[str, int] = {}
        for r in self.rows:
            counts[r.verdict] = counts.get(r.verdict, 0) + 1
        lines += ["", wrap("verdicts: " + ", ".join(f"{v} {n}" for v, n in sorted(counts.items())), width)]
        errors = [r for r in self.rows if not r.ok]
        for r in errors[:5]:
            lines.append(wrap(f"  ERROR {r.loop} {r.scheme} h={r.h:.4g}: {r.error}", width))
        if len(errors) > 5:
            lines.append(f"  ... and {len(errors) - 5} more error rows (see the table)")
        return "\n".join(lines)


def _order_text(g: GroupResult) -> str:
    return g.order.describe() if math.isfinite(g.order.p) else "-"


def _prediction_text(g: GroupResult) -> str:
    p = g.prediction
    if p is None:
        return "-"
    if p.h_limit is None:
        return f"- ({p.note})" if p.note else "-"
    err = g.prediction_error()
    return f"{p.h_limit:.4g}" + (f" ({err:+.1%})" if err is not None else "")


def _column_order(name: str):
    base, _, idx = name.partition("[")
    order = ["dev_max", "dev_rms", "rms_error", "max_error_after", "peak_torque", "rms_torque_after"]
    return (order.index(base) if base in order else len(order), base, idx)


def _json_value(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return v


# ---------------------------------------------------------------------------
# The study
# ---------------------------------------------------------------------------


class _Progress:
    """The study's progress on stderr: a tqdm bar whose total grows as bisection rounds are
    planned (tqdm shows the time left), or, with ``enabled="lines"``, one line per run as it
    completes (for a log file: no carriage returns) and one per prediction.

    A line: runs done of those planned so far, the elapsed time, the phase, the loop, the scheme,
    ``h``, the run's length, its verdict and its wall time (``cached`` when read back); at most
    :data:`PROGRESS_WIDTH` characters.
    """

    def __init__(self, enabled: bool | str | None) -> None:
        self.bar = None
        self.lines = enabled == "lines"
        self.done = self.total = 0
        self.t0 = _time.perf_counter()
        if enabled is None:
            enabled = stderr_is_terminal()  # piped to a file: no carriage-return trail
        if enabled and not self.lines:
            from tqdm import tqdm  # only when a bar is shown: tqdm costs about 30 ms to import

            self.bar = tqdm(total=0, unit="run", desc="sweep", file=sys.stderr, dynamic_ncols=True, smoothing=0.1)

    def __call__(self, done: int, total: int) -> None:
        self.done += done
        self.total += total
        if self.bar is None:
            return
        if total:
            self.bar.total += total
            self.bar.refresh()
        if done:
            self.bar.update(done)

    def outcome(self, case: Case, outcome: Outcome) -> None:
        """One line for a completed run (``lines`` mode)."""
        if not self.lines:
            return
        r = outcome.row
        took = "cached" if r.cached else f"{r.wall_s:.1f} s"
        scheme = {"gauss-seidel": "GS"}.get(case.scheme, case.scheme)
        self.note(f"{case.phase:<9} {case.loop.key} {scheme} h = {case.h:.5g} s, {case.t_stop:.3g} s: "
                  f"{r.verdict or r.status} ({took})")

    def note(self, text: str) -> None:
        """A line of text (``lines`` mode), after the runs done and the elapsed time."""
        if self.lines:
            head = f"{self.done:>4}/{self.total:<4} {_time.perf_counter() - self.t0:5.0f} s  "
            print((head + text)[:PROGRESS_WIDTH], file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


#: Widest progress line (the ``progress="lines"`` mode of :func:`run_sweep`).
PROGRESS_WIDTH = 100


# A group of a study, (loop key, variation label, scheme), and its (case, outcome) pairs, largest h first.
_Groups = dict[tuple[str, str, str], list[tuple[Case, Outcome]]]


def run_sweep(
    loops: Sequence[ClosedLoop],
    fmus: Mapping[str, str | Path],
    steps: Sequence[float] | Mapping[str, Sequence[float]] | None = None,
    t_stop: float = DEFAULT_T_STOP,
    schemes: Sequence[str] = ("gauss-seidel", "jacobi"),
    variations: Sequence[Variation] = (NOMINAL,),
    recording: Recording = Recording(),
    rtol: float = DEFAULT_RTOL,
    bisect: bool = True,
    predict: bool = False,
    boundary_t_stop: float = DEFAULT_BOUNDARY_T_STOP,
    density: int = DEFAULT_DENSITY,
    workers: int | None = None,
    scheduler=None,
    cache_dir: str | Path | None = None,
    progress: bool | str | None = False,
    specs: Mapping[str, object] | None = None,
) -> SweepResult:
    """Run a step-size study (see the module docstring) and return its rows and derived results.

    Parameters
    ----------
    loops
        The closed loops (:func:`default_loops`, or :class:`~cosim.experiments.closed_loop.ClosedLoop` objects).
    fmus
        Model identifier -> FMU path, for every plant and controller the loops name.
    steps
        Grid steps (s), one list or ``{loop key: list}``; default :func:`default_steps`.
    t_stop
        Stop time of the grid runs (s), which give the deviations and the observed order.
    boundary_t_stop
        Stop time of the stable set's runs (s, rounded up to whole steps): every dense sample
        and every bisection step.
    schemes, variations
        Crossed with every loop.
    recording
        Sampling, divergence bound and the verdict's thresholds.
    rtol
        Relative width to which every transition of a stable set is bisected.
    bisect, predict
        Whether to sample the stable set densely (else it is the grid's) / to compute the
        linearised prediction.
    density
        Samples per octave of the dense sampling (:mod:`cosim.studies.stable_set`).
    workers, scheduler
        Local processes (default all cores) or a Dask scheduler address / client.
    cache_dir
        Run cache folder (``None``: no cache); predictions are cached in its ``predictions/``.
    progress
        Show a progress bar with the estimated time left (``None``: when stderr is a terminal;
        ``"lines"``: one line per run and per prediction, for a log).
    specs
        Model identifier -> :class:`fmu_src.spec.ModelSpec` for the prediction, for models that
        are not the registry's (a spec is used only when its FMU was built from it: same GUID);
        default the registry's models.

    Notes
    -----
    Call it from under ``if __name__ == "__main__":`` in a script (module docstring, *Workers*).
    """
    if not (0 < rtol < 1):
        raise SweepError(f"rtol must be in (0, 1), not {rtol!r}")
    used = _models_of(loops, fmus)
    if steps is None:
        steps = default_steps(loops)
    grid = plan_grid(loops, steps, t_stop, schemes, variations, recording)
    StableSet(density)  # checks the density before anything runs
    wall0 = _time.perf_counter()
    executor = Executor({k: fmus[k] for k in used}, workers=workers, scheduler=scheduler, cache=RunCache(cache_dir))
    study = _Study(executor, grid, rtol, boundary_t_stop if bisect else None, density)
    start = (lambda sets: {}) if not predict else functools.partial(
        _predictions, executor, study, matching_specs({k: fmus[k] for k in used}, specs), boundary_t_stop, rtol,
        PredictionCache(None if cache_dir is None else Path(cache_dir) / "predictions"))
    study.run(progress, start)
    settings = {"t_stop": t_stop, "boundary_t_stop": boundary_t_stop, "schemes": list(schemes), "rtol": rtol,
                "density": density, "steps": _json_steps(steps), **_recording_json(recording),
                "variations": [v.label for v in variations], "loops": [lp.key for lp in loops],
                "fmus": {k: str(v) for k, v in fmus.items() if k in used}}
    return _sweep_result(study, settings, _time.perf_counter() - wall0)


def _sweep_result(study: _Study, settings: dict, wall_s: float) -> SweepResult:
    """The rows (grid runs by group, then the boundary runs by group, largest ``h`` first) and the
    groups' results of a study that has run."""
    results = [_group_result(members, study.sets[g], study.predicted.get(g),
                             [o for c, o in study.boundary if c.group == g])
               for g, members in study.groups.items()]
    rows = [o.row for _, members in study.groups.items() for _, o in members]
    order = list(study.groups)
    rows += [o.row for _, o in sorted(study.boundary, key=lambda co: (order.index(co[0].group), -co[0].h))]
    outcomes = {o.row.key: o for _, members in study.groups.items() for _, o in members}
    ex = study.ex
    return SweepResult(rows, results, settings, wall_s, ex.n_cached, ex.n_run, outcomes, ex.backend)


def _recording_json(recording: Recording) -> dict:
    return {"sample": recording.sample, "bound": recording.bound, "thresholds": recording.thresholds.to_json()}


class _Study:
    """The runs of one study on an executor: the grid, then the stable sets (and the predictions
    beside them); :meth:`run` fills ``groups``, ``sets``, ``boundary`` and ``predicted``."""

    def __init__(self, ex: Executor, grid: Sequence[Case], rtol: float, boundary_t_stop: float | None,
                 density: int) -> None:
        self.ex, self.grid, self.rtol, self.boundary_t_stop, self.density = ex, grid, rtol, boundary_t_stop, density
        self.groups: _Groups = {}
        self.sets: dict = {}
        self.boundary: list[tuple[Case, Outcome]] = []
        self.predicted: dict = {}

    def run(self, progress: bool | None, start_predictions) -> None:
        """Run everything with a progress bar (:class:`_Progress`); the executor is closed after.

        ``start_predictions(sets)`` submits the predictions once the grid is known and returns a
        function that collects them (``{group: Prediction}``), called after the stable sets' runs.
        """
        self.ex.progress = _Progress(progress)
        try:
            with self.ex:
                self.groups = _groups(self.grid, self.ex.run(self.grid))
                self.sets = grid_sets(self.groups, self.density)
                collect = start_predictions(self.sets)
                if self.boundary_t_stop is not None:
                    self.boundary = search(self.ex, self.groups, self.sets, self.rtol, self.boundary_t_stop)
                self.predicted = collect() if callable(collect) else {}
        finally:
            self.ex.progress.close()


def _predictions(ex: Executor, study: _Study, specs, t_stop: float, rtol: float, cache: PredictionCache,
                 sets: Mapping):
    """Submit the prediction of every group of ``study`` that has a stable grid step in ``sets`` and
    matching model specs (cached ones read back); return the function that collects them."""
    tasks, done = {}, {}
    fmu_sha = ex.sha
    for g, members in study.groups.items():
        case = members[0][0]
        r = StableSet.dense_range(sets[g].ordered())
        task = prediction_task(case, specs or {}, r[0], t_stop, rtol, fmu_sha) if r is not None else None
        if task is None:
            continue
        hit = cache.get(task.key)
        if hit is not None:
            done[g] = hit
        else:
            tasks[g] = task
    note = getattr(ex.progress, "note", None)
    for g, hit in done.items():
        if note is not None:
            note(f"prediction {g[0]} {g[2]}: {_predicted_text(hit)} (cached)")
    handles = ex.submit(predict, list(tasks.values()))
    for (g, task), handle in zip(tasks.items(), handles):
        if hasattr(handle, "add_done_callback"):  # a future: cache and announce it when done
            handle.add_done_callback(functools.partial(_prediction_done, g, task.key, cache, note))

    def collect() -> dict:
        for (g, task), out in zip(tasks.items(), ex.gather(handles)):
            if isinstance(out, Exception):
                done[g] = Prediction(None, None, None, None, None,
                                     note=f"prediction failed: {type(out).__name__}: {out}")
            else:
                cache.put(task.key, out)
                done[g] = out
        return done

    return collect


def _prediction_done(g, key: str, cache: PredictionCache, note, future) -> None:
    """A finished prediction future: cached at once (an interrupted study keeps it), and announced."""
    ok = not future.cancelled() and future.exception() is None
    if ok:
        cache.put(key, future.result())
    if note is not None:
        note(f"prediction {g[0]} {g[2]}: {_future_text(future)}")


def _predicted_text(p: Prediction) -> str:
    if p.h_limit is None:
        return f"no limit ({p.note})"
    return f"h = {p.h_limit:.4g} s ({p.wall_s:.0f} s)"


def _future_text(future) -> str:
    """A finished prediction future's line text (it never raises)."""
    if future.cancelled():
        return "cancelled"
    if future.exception() is not None:
        return f"failed ({future.exception()!r})"
    return _predicted_text(future.result())


def _group_result(members: list[tuple[Case, Outcome]], stable_set: StableSet, prediction: Prediction | None,
                  boundary: Sequence[Outcome]) -> GroupResult:
    """One group's deviations (written into its rows), order, stable set and prediction."""
    case0 = members[0][0]
    ref = _deviations(members)
    order = asymptotic_range(observed_orders(*_successive(members)))
    n_err = sum(not o.row.ok for _, o in members) + sum(not o.row.ok for o in boundary)
    settle = next((o.row.t_settle for o in (*(o for _, o in members), *boundary) if o.row.t_settle is not None), None)
    return GroupResult(case0.loop.key, case0.loop.label, case0.loop.controller, case0.variation.label,
                       case0.scheme, order, stable_set, prediction, reference_h=ref, n_errors=n_err, t_settle=settle)


def _models_of(loops: Sequence[ClosedLoop], fmus: Mapping[str, object]) -> set[str]:
    """The model identifiers the loops use, each with a file in ``fmus`` (a :class:`SweepError` otherwise)."""
    used = {ident for lp in loops for ident in lp.members().values()}
    missing = used - set(fmus)
    if missing:
        raise SweepError(f"no FMU given for {sorted(missing)}; pass fmus={{identifier: path}} (arnn-cosim build)")
    return used


def _json_steps(steps):
    if isinstance(steps, Mapping):
        return {k: [float(h) for h in v] for k, v in steps.items()}
    return [float(h) for h in steps]


def _groups(cases: Sequence[Case], outs: Sequence[Outcome]) -> _Groups:
    groups: _Groups = {}
    for c, o in zip(cases, outs):
        groups.setdefault(c.group, []).append((c, o))
    for g in groups:
        groups[g].sort(key=lambda co: -co[0].h)
    return groups


def _deviations(members: list[tuple[Case, Outcome]]) -> float | None:
    """Fill the rows' deviations against the finest completed grid run; return its h."""
    usable = [(c, o) for c, o in members if o.row.ok and len(o.time)]
    if not usable:
        return None
    c_ref, o_ref = min(usable, key=lambda co: co[0].h)
    n = c_ref.loop.n_joints
    for c, o in members:
        if not o.row.ok or not len(o.time):
            continue
        dmax, drms, _ = deviation(o.time, o.q, o_ref.time, o_ref.q)
        o.row.deviations = tuple(Deviation(float(dmax[i]), float(drms[i])) for i in range(n))
        o.row.reference_h = c_ref.h
    return c_ref.h


def _successive(members: list[tuple[Case, Outcome]]) -> tuple[list[float], list[float]]:
    """``e_h = max |q_h - q_{h/2}|`` for stable grid runs whose half step is stable too (also put in the rows)."""
    stable = {round(math.log2(c.h), 9): (c, o) for c, o in members if o.row.stable}
    hs, es = [], []
    for k, (c, o) in stable.items():
        half = stable.get(round(k - 1, 9))
        if half is None:
            continue
        dmax, _, n = deviation(o.time, o.q, half[1].time, half[1].q)
        if n == 0:
            continue
        e = float(np.max(dmax))
        o.row.e_successive = e
        hs.append(c.h)
        es.append(e)
    return hs, es
