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
   Each run gets a verdict (:func:`cosim.studies.stability.classify`).
2. **Deviation and order.** Per group (loop, variation, scheme), every grid
   run's ``q`` is compared with the finest grid run's
   (:func:`cosim.studies.convergence.deviation`, max and RMS per joint), and the
   observed order is taken from successive halvings among the *stable*
   grid runs (:func:`cosim.studies.convergence.observed_orders`,
   :func:`~cosim.studies.convergence.asymptotic_range`).
3. **Boundary.** Per group, the grid verdicts bracket the largest stable
   step; the bracket is bisected (one run per group per round, all groups
   of a round in parallel) to the relative tolerance ``rtol``
   (:mod:`cosim.studies.stability`).  Which steps are run depends only on
   verdicts, never on timing or the number of workers, so the study is
   the same whatever runs it.
4. **Prediction.** For the PD and exact-backstepping loops, the limit of the
   linearised sampled loop along the finest run's trajectory
   (:func:`cosim.studies.stability.predicted_limit`), beside the measured one.

Rows: one per run (grid and bisection), the columns listed in
:data:`~cosim.studies.row.COLUMNS` plus per-joint metrics (``rms_error[i]``,
``max_error_after[i]`` with the transient ``t_stop/2``, ``peak_torque[i]``,
``rms_torque_after[i]``) and deviations (``dev_max[i]``, ``dev_rms[i]``).

Defaults (:data:`DEFAULT_STEPS`, :data:`DEFAULT_T_STOP`, :data:`DEFAULT_BOUNDARY_T_STOP`, :data:`DEFAULT_RTOL`)
---------------------------------------------------------------------------------------------------------------
``t_stop = 2 s`` (grid runs)
    Long enough for every controller's start transient (errors decay with
    ``exp(-L1 t)`` and the PD's slower mode in well under a second), so the
    deviations between halvings measure the step's effect on the whole motion; short enough
    that the grid takes well under a minute on two cores.
``boundary_t_stop = 10 s`` (boundary search)
    Just above the true limit the sampled loop grows slowly (a limit cycle whose amplitude
    doubles in seconds): 2 s runs call such steps stable, and put the PD and backstepping limits
    6-8 % too high.  The stable end of the grid's bracket is run again for 10 s, and so is every
    bisection step; with the verdict's torque criterion and growth check
    (:mod:`cosim.studies.stability`) the bisected limit is the 10 s limit.
steps ``4 ms 2^-k`` (:func:`default_steps`)
    From 4 ms, past every limit (PD and backstepping about 1 ms, RBFNN
    0.9 ms, ARNN 36 us with Gauss-Seidel), down to 15.6 us (``k = 8``) for
    PD, backstepping and RBFNN, and to 3.9 us (``k = 10``) for the ARNN,
    whose stable region is two decades lower: every controller gets a
    bracket for the bisection and at least two stable halvings for the
    order (four or more for all but the ARNN).
``rtol = 0.01``
    The bracket's relative width: seven rounds from a factor-2 grid bracket, so the reported
    largest stable step is within 1 % of the limit.

Both schemes, the four controllers with the disturbance on.
"""

from __future__ import annotations

import csv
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
from cosim.studies.plan import NOMINAL, Case, Recording, SweepError, Variation, halving_grid, plan_grid, with_step
from cosim.studies.plots import error_figure, stability_figure
from cosim.studies.row import COLUMNS, Deviation, StudyRow
from cosim.studies.runner import Executor, Outcome, RunCache
from cosim.studies.stability import Bracket, Prediction, initial_bracket, mass_matrix_function, predicted_limit

#: Default stop time of every run (s); see the module docstring.
DEFAULT_T_STOP = 2.0
#: Largest default grid step (s): past every controller's limit.
DEFAULT_H_MAX = 4e-3
#: Smallest default grid step per loop key (s); others: ``DEFAULT_H_MIN_OTHERS``.
DEFAULT_H_MIN: Mapping[str, float] = MappingProxyType({"arnn_dist": 3.9e-6})
DEFAULT_H_MIN_OTHERS = 1.5e-5
#: The default grid of a controller without an entry in DEFAULT_H_MIN: 4 ms 2^-k, k = 0..8.
DEFAULT_STEPS: tuple[float, ...] = tuple(halving_grid(DEFAULT_H_MAX, DEFAULT_H_MIN_OTHERS))


def default_steps(loops: Sequence[ClosedLoop]) -> dict[str, list[float]]:
    """``{loop key: grid}``: ``4 ms 2^-k`` down to the controller's :data:`DEFAULT_H_MIN` (module docstring)."""
    return {lp.key: halving_grid(DEFAULT_H_MAX, DEFAULT_H_MIN.get(lp.key, DEFAULT_H_MIN_OTHERS))
            for lp in loops}
#: Default stop time of the boundary search's runs (s); see the module docstring.
DEFAULT_BOUNDARY_T_STOP = 10.0
#: Default relative tolerance of the stability-boundary bisection.
DEFAULT_RTOL = 0.01
#: Controllers with a linearised prediction.
PREDICTABLE = ("PDController", "BacksteppingController")

def default_loops(keys: Collection[str] | None = None) -> list[ClosedLoop]:
    """The four controllers of the scenarios against the paper arm, with the disturbance (``tau_d = 2 sin t``),
    and the ARNN's servo-rate design for 1 ms (its largest stable step beside the paper law's).

    ``keys`` (loop keys such as ``"pd_dist"``) keeps only those loops, in this order.
    """
    runs = (ARNN_DIST, RBFNN_DIST, BACKSTEPPING_DIST, PD_DIST, ARNN_SERVO)
    return [r for r in runs if keys is None or r.key in keys]


@dataclass
class GroupResult:
    """The derived results of one (loop, variation, scheme) group."""

    loop: str
    label: str
    controller: str
    variation: str
    scheme: str
    order: OrderRange
    bracket: Bracket
    prediction: Prediction | None = None
    reference_h: float | None = None
    n_errors: int = 0

    def to_json(self) -> dict:
        b = self.bracket
        d = {
            "loop": self.loop, "label": self.label, "controller": self.controller, "variation": self.variation,
            "scheme": self.scheme, "reference_h": self.reference_h, "n_errors": self.n_errors,
            "order": {"p": _finite(self.order.p), "h_min": _finite(self.order.h_min), "h_max": _finite(self.order.h_max),
                      "n_halvings": self.order.n_halvings,
                      "halvings": [{"h": o.h, "e_h": o.e_h, "e_half": o.e_half, "p": _finite(o.p)}
                                   for o in self.order.orders]},
            "stable_limit": {"h_lo": b.h_lo, "h_hi": b.h_hi, "relative_width": _finite(b.width()),
                             "bisection_rounds": b.rounds, "nonmonotone_stable_steps": b.nonmonotone},
            "prediction": None,
        }
        if self.prediction is not None:
            p = self.prediction
            d["prediction"] = {"h_limit": _finite(p.h_limit), "lambda_max_Minv": p.lambda_max_Minv,
                               "q_worst": list(p.q_worst), "n_poses": p.n_poses, "closed_form": p.closed_form}
        return d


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
        """A short text summary: per group the order, the limit, the prediction; then failures.

        One line per group when ``width`` is ``None`` (the layout of ``summary.txt``) or that
        table fits in it; else one block per group, one line per result.
        """
        s = self.settings
        lines = [wrap(f"step-size study: {len(self.rows)} runs; grid runs t_stop = {s['t_stop']:g} s, boundary "
                      f"search {s['boundary_t_stop']:g} s runs to rtol = {s['rtol']:g}; stable: e <= "
                      f"{s['e_tol']:g} rad in the last quarter, |tau| <= {s['tau_max']:g} N m after "
                      f"{s['t_settle']:g} s, no growth", width), ""]
        head = ["loop", "variation", "scheme", "observed order (stable halvings)", "largest stable h [s]",
                "predicted (linearised) [s]"]
        body = [[g.label, g.variation, g.scheme, _order_text(g), _limit_text(g), _prediction_text(g)]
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


def _limit_text(g: GroupResult) -> str:
    b = g.bracket
    if b.h_hi is None:
        lim = f">= {b.h_lo:.4g} (all grid steps stable)"
    elif b.h_lo is None:
        lim = f"< {b.h_hi:.4g} (no grid step stable)"
    else:
        lim = f"{b.h_lo:.4g} .. {b.h_hi:.4g}"
    if b.nonmonotone:
        lim += f"; NON-MONOTONE: stable again at {', '.join(f'{h:.3g}' for h in b.nonmonotone)}"
    return lim


def _prediction_text(g: GroupResult) -> str:
    if g.prediction is None:
        return "-"
    b = g.bracket
    pred = f"{g.prediction.h_limit:.4g}"
    if b.h_lo is not None and b.h_hi is not None and math.isfinite(g.prediction.h_limit):
        pred += f" (measured/predicted {math.sqrt(b.h_lo * b.h_hi) / g.prediction.h_limit:.2f})"
    return pred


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
    """A tqdm bar whose total grows as bisection rounds are planned (tqdm shows the time left)."""

    def __init__(self, enabled: bool | None) -> None:
        self.bar = None
        if enabled is None:
            enabled = stderr_is_terminal()  # piped to a file: no carriage-return trail
        if enabled:
            from tqdm import tqdm  # only when a bar is shown: tqdm costs about 30 ms to import

            self.bar = tqdm(total=0, unit="run", desc="sweep", file=sys.stderr, dynamic_ncols=True, smoothing=0.1)

    def __call__(self, done: int, total: int) -> None:
        if self.bar is None:
            return
        if total:
            self.bar.total += total
            self.bar.refresh()
        if done:
            self.bar.update(done)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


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
    predict: bool = True,
    boundary_t_stop: float = DEFAULT_BOUNDARY_T_STOP,
    workers: int | None = None,
    scheduler=None,
    cache_dir: str | Path | None = None,
    progress: bool | None = False,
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
        Stop time of the boundary search's runs (s, rounded up to whole steps): the stable end of
        the grid's bracket is confirmed with it, then bisected.
    schemes, variations
        Crossed with every loop.
    recording
        Sampling, divergence bound and verdict tolerance.
    rtol
        Relative width of the final stability bracket.
    bisect, predict
        Whether to search the boundary / compute the linearised prediction.
    workers, scheduler
        Local processes (default all cores) or a Dask scheduler address / client.
    cache_dir
        Run cache folder (``None``: no cache).
    progress
        Show a progress bar with the estimated time left (``None``: when stderr is a terminal).

    Notes
    -----
    Local workers are forked from a fork server that has imported the
    study's modules and nothing else (no inherited FMU library or CasADi
    state; :mod:`cosim.studies.runner`), or started with ``spawn`` where there
    is no fork server (Windows).  Either way each worker imports the calling
    script (as ``__mp_main__``): call ``run_sweep`` from under
    ``if __name__ == "__main__":`` in a script, or every run becomes an error
    row ("worker failure: BrokenProcessPool").
    """
    if not (0 < rtol < 1):
        raise SweepError(f"rtol must be in (0, 1), not {rtol!r}")
    used = _models_of(loops, fmus)
    if steps is None:
        steps = default_steps(loops)
    grid = plan_grid(loops, steps, t_stop, schemes, variations, recording)
    wall0 = _time.perf_counter()
    executor = Executor({k: fmus[k] for k in used}, workers=workers, scheduler=scheduler, cache=RunCache(cache_dir))
    groups, brackets, bis_out = _run_study(executor, grid, rtol, boundary_t_stop if bisect else None, progress)
    backend, n_cached, n_run = executor.backend, executor.n_cached, executor.n_run
    results = [_group_result(members, brackets[g], [o for c, o in bis_out if c.group == g], predict)
               for g, members in groups.items()]
    rows = [o.row for _, members in groups.items() for _, o in members]
    rows += [o.row for _, o in sorted(bis_out, key=lambda co: (list(groups).index(co[0].group), -co[0].h))]
    settings = {"t_stop": t_stop, "boundary_t_stop": boundary_t_stop, "schemes": list(schemes), "rtol": rtol,
                "steps": _json_steps(steps), **_recording_json(recording),
                "variations": [v.label for v in variations], "loops": [lp.key for lp in loops],
                "fmus": {k: str(v) for k, v in fmus.items() if k in used}}
    outcomes = {o.row.key: o for _, members in groups.items() for _, o in members}
    return SweepResult(rows, results, settings, _time.perf_counter() - wall0, n_cached, n_run, outcomes, backend)


def _recording_json(recording: Recording) -> dict[str, float]:
    return {name: getattr(recording, name) for name in ("sample", "bound", "e_tol", "tau_max", "t_settle", "growth")}


def _run_study(ex: Executor, grid: Sequence[Case], rtol: float, boundary_t_stop: float | None,
               progress: bool | None):
    """The grid's groups, their brackets and the boundary search's runs (none for
    ``boundary_t_stop=None``), run on ``ex`` (closed after) with a progress bar (:class:`_Progress`)."""
    ex.progress = _Progress(progress)
    try:
        with ex:
            groups = _groups(grid, ex.run(grid))
            brackets = {g: initial_bracket([c.h for c, o in members], [o.row.stable for c, o in members])
                        for g, members in groups.items()}
            bis_out = _bisect(ex, groups, brackets, rtol, boundary_t_stop) if boundary_t_stop is not None else []
    finally:
        ex.progress.close()
    return groups, brackets, bis_out


def _models_of(loops: Sequence[ClosedLoop], fmus: Mapping[str, object]) -> set[str]:
    """The model identifiers the loops use, each with a file in ``fmus`` (a :class:`SweepError` otherwise)."""
    used = {ident for lp in loops for ident in lp.members().values()}
    missing = used - set(fmus)
    if missing:
        raise SweepError(f"no FMU given for {sorted(missing)}; pass fmus={{identifier: path}} (arnn-cosim build)")
    return used


def _group_result(members: list[tuple[Case, Outcome]], bracket: Bracket, bisection: Sequence[Outcome],
                  predict: bool) -> GroupResult:
    """One group's deviations (written into its rows), order, limit and prediction."""
    case0 = members[0][0]
    ref = _deviations(members)
    order = asymptotic_range(observed_orders(*_successive(members)))
    n_err = sum(not o.row.ok for _, o in members) + sum(not o.row.ok for o in bisection)
    gr = GroupResult(case0.loop.key, case0.loop.label, case0.loop.controller, case0.variation.label,
                     case0.scheme, order, bracket, reference_h=ref, n_errors=n_err)
    if predict and case0.loop.controller in PREDICTABLE:
        gr.prediction = _prediction(members)
    return gr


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


def _confirm(ex: Executor, groups: _Groups, brackets: dict[tuple, Bracket], t_stop: float
             ) -> list[tuple[Case, Outcome]]:
    """Run each bracket's stable end again for the boundary search's ``t_stop``.

    A step stable for the grid's short runs may not be for long ones (a slow limit cycle has not
    grown yet): while the lower end is not stable at ``t_stop`` it becomes the upper end and the
    next stable grid step below takes its place.
    """
    done: list[tuple[Case, Outcome]] = []
    pending = {g: b for g, b in brackets.items() if b.h_lo is not None and b.h_hi is not None}
    while pending:
        cases = [with_step(groups[g][0][0], b.h_lo, t_stop, "confirm") for g, b in pending.items()]
        outs = ex.run(cases)
        again = {}
        for (g, b), c, o in zip(pending.items(), cases, outs):
            done.append((c, o))
            if not o.row.stable:
                b.h_hi = b.h_lo
                lower = [cc.h for cc, oo in groups[g] if cc.h < b.h_lo and oo.row.stable]
                b.h_lo = max(lower) if lower else None
                if b.h_lo is not None:
                    again[g] = b
        pending = again
    return done


def _bisect(ex: Executor, groups: _Groups, brackets: dict[tuple, Bracket], rtol: float, t_stop: float):
    """Bisection rounds, one run per unfinished group per round, all groups of a round together."""
    done: list[tuple[Case, Outcome]] = _confirm(ex, groups, brackets, t_stop)
    for _ in range(60):
        todo = [(g, b) for g, b in brackets.items() if not b.done(rtol)]
        if not todo:
            break
        cases = [with_step(groups[g][0][0], b.next_step(), t_stop, "bisection") for g, b in todo]
        outs = ex.run(cases)
        for (g, b), c, o in zip(todo, cases, outs):
            b.update(c.h, o.row.stable)
            done.append((c, o))
    return done


_M_CACHE: dict = {}


def _prediction(members: list[tuple[Case, Outcome]]) -> Prediction | None:
    """The linearised limit along the finest completed run's recorded ``q`` (at most 40 poses)."""
    usable = [(c, o) for c, o in members if o.row.ok and len(o.time) > 1 and o.extras]
    if not usable:
        return None
    c, o = min(usable, key=lambda co: co[0].h)
    n = c.loop.n_joints
    eff = o.extras.get("parameters_in_effect", {})
    pv, cv = eff.get("plant", {}), eff.get("controller", {})
    try:
        L1 = [cv[f"L1[{i}]"] for i in range(1, n + 1)]
        L2 = [cv[f"L2[{i}]"] for i in range(1, n + 1)]
        key = tuple(sorted(pv.items()))
        if key not in _M_CACHE:
            _M_CACHE[key] = mass_matrix_function(pv)
    except (KeyError, ValueError):
        return None  # not a ManipulatorPlant-like FMU (plant.ConfigurationError): no prediction
    idx = np.unique(np.linspace(0, len(o.time) - 1, min(40, len(o.time))).astype(int))
    return predicted_limit(c.loop.controller, c.scheme, _M_CACHE[key], o.q[idx], L1, L2)
