"""The measured figures of the step-size and servo pages, all from the verdict's output.

``.venv/bin/python -m cosim.studies.record [--out FILE] [--smoke] [--workers N]`` runs

1. the default step-size study with the predictions (:func:`cosim.studies.sweep.run_sweep` over
   :func:`~cosim.studies.sweep.default_loops`, both schemes, ``predict=True``): per loop and
   scheme the guaranteed limit's bracket, the stable set, what is not stable above it, the
   predicted limit and its error;
2. the servo ARNN's start-up at its 1 ms design step, 10 s, every step recorded
   (:func:`cosim.studies.startup.startup_metrics`): the design, and the design without its
   start-up blend-in (``blend_time = 0`` and the adaptation rates of the damping 0.5, the design
   before the blend);

prints every figure on ``figures:`` lines (``name = value``, the documentation's record format)
and writes them, with the summaries and the machine it ran on, as one record
(``docs/_data/step_size_stability.json`` by default) the documentation quotes.  ``--smoke``: the
PD loop alone, Gauss-Seidel, 2 s runs, and 2 s start-ups (seconds; what CI runs).

Progress goes to stderr, one line per run and per prediction as each completes
(:func:`cosim.studies.sweep.run_sweep`'s ``progress="lines"``) and one per start-up.  The
study's runs and predictions are cached in ``--cache`` (default ``results/record/cache``): a
second invocation reads back what the first completed, so an interrupted run resumes and a
change to one part reruns only that part (the cache keys hold every input of a run,
:mod:`cosim.studies.runner`).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

#: Where the record goes by default (relative to the repository root).
DEFAULT_RECORD = Path("docs") / "_data" / "step_size_stability.json"
#: The study's run and prediction cache by default (module docstring).
DEFAULT_CACHE = Path("results") / "record" / "cache"
SCHEME_TAG = {"gauss-seidel": "gs", "jacobi": "jacobi"}


def study_figures(study) -> dict[str, str]:
    """``name -> value`` of every group of a study: guaranteed bracket, prediction and its error
    (in % of the guaranteed limit)."""
    out = {}
    for g in study.groups:
        tag = f"{g.loop}_{SCHEME_TAG[g.scheme]}"
        lim = g.stable_set.guaranteed()
        if lim is not None:
            out[f"{tag}_guaranteed_lo"] = f"{lim[0]:.4g}"
            if lim[1] is not None:
                out[f"{tag}_guaranteed_hi"] = f"{lim[1]:.4g}"
        if g.prediction is not None and g.prediction.h_limit is not None:
            out[f"{tag}_predicted"] = f"{g.prediction.h_limit:.4g}"
            err = g.prediction_error()
            if err is not None:
                out[f"{tag}_prediction_error_pct"] = f"{100 * err:+.1f}"
    return out


def servo_figures(study, loop: str = "arnn_servo", scheme: str = "gauss-seidel") -> dict[str, str]:
    """``name -> value`` of the servo loop's stable set under ``scheme``, as the step-size page quotes
    them: its guaranteed limit in ms, the largest error after the blend-in of its stable runs (rad),
    the share of the steps at a limit (%) of the first run above the limit and of the largest
    sampled step's run, and that step (ms); the paper law's limit (us) and the ratio of the two.
    Empty when the study has no such group."""
    group = next((g for g in study.groups if g.loop == loop and g.scheme == scheme), None)
    lim = group.stable_set.guaranteed() if group is not None else None
    if lim is None:
        return {}
    tag = f"{loop}_{SCHEME_TAG[scheme]}"
    rows = [r for r in study.rows if r.loop == loop and r.scheme == scheme and r.ok]
    out = {f"{tag}_limit_lo_ms": f"{1e3 * lim[0]:.4g}"}
    if lim[1] is not None:
        out[f"{tag}_limit_hi_ms"] = f"{1e3 * lim[1]:.4g}"
    errors = [r.error_after for r in rows if r.stable and r.error_after is not None]
    if errors:
        out[f"{tag}_stable_error_max"] = f"{max(errors):.2g}"
    long = [r for r in rows if r.time_at_limit is not None and r.t_stop >= 0.99 * study.settings["boundary_t_stop"]]
    above = [r for r in long if lim[1] is not None and r.h >= lim[1] * (1 - 1e-9)]
    if above:
        first = min(above, key=lambda r: r.h)
        out[f"{tag}_first_above_ms"] = f"{1e3 * first.h:.4g}"
        out[f"{tag}_first_above_at_limit_pct"] = f"{100 * first.time_at_limit:.2g}"
    paper = next((g for g in study.groups if g.loop == "arnn_dist" and g.scheme == scheme), None)
    paper_lim = paper.stable_set.guaranteed() if paper is not None else None
    if paper_lim is not None:  # the servo design's limit over the paper law's
        out[f"arnn_dist_{SCHEME_TAG[scheme]}_limit_lo_us"] = f"{1e6 * paper_lim[0]:.4g}"
        if paper_lim[1] is not None:
            out[f"arnn_dist_{SCHEME_TAG[scheme]}_limit_hi_us"] = f"{1e6 * paper_lim[1]:.4g}"
        out[f"{tag}_over_paper_limit"] = f"{lim[0] / paper_lim[0]:.0f}"
    top = max((r for r in rows if r.time_at_limit is not None), key=lambda r: (r.h, r.t_stop), default=None)
    if top is not None:
        out[f"{tag}_largest_ms"] = f"{1e3 * top.h:.4g}"
        out[f"{tag}_largest_at_limit_pct"] = f"{100 * top.time_at_limit:.2g}"
    return out


def startup_runs(fmus, t_stop: float, h: float = 1e-3) -> dict[str, list]:
    """The servo design's start-up and the design without its blend-in (module docstring)."""
    from controller.servo import ADAPTATION_DAMPING, BLENDED_DAMPING
    from cosim.experiments.experiment import cosimulation_for
    from cosim.experiments.scenarios import ARNN_SERVO
    from cosim.studies.startup import startup_metrics
    from cosim.studies.verdict import actuator_limits

    design = ARNN_SERVO.parameters()["controller"]
    rates = (BLENDED_DAMPING / ADAPTATION_DAMPING) ** 2  # k = L2^2 / (4 zeta^2 ...): the unblended rates
    before = {"blend_time": 0.0, **{k: design[k] * rates for k in ("k_C", "k_G", "k_F")}}
    record = ([f"plant.{b}[{i}]" for b in ("q", "tau") for i in (1, 2, 3)]
              + [f"controller.q_d[{i}]" for i in (1, 2, 3)])
    out = {}
    for name, changes in (("design", {}), ("without_blend", before)):
        loop = replace(ARNN_SERVO, controller_parameters=tuple(changes.items()))
        wall0 = time.perf_counter()
        with cosimulation_for(loop, fmus) as sim:
            res = sim.run(h=h, t_stop=round(t_stop / h) * h, record=record, progress=False)
        limits = actuator_limits(loop.parameters()["controller"], 3)
        out[name] = startup_metrics(res, limits, window=(min(5.0, t_stop / 2), t_stop))
        print(f"start-up {name}: h = {h:g} s, {t_stop:g} s ({time.perf_counter() - wall0:.1f} s)",
              file=sys.stderr, flush=True)
    return out


def startup_figures(runs: dict[str, list]) -> dict[str, str]:
    """``name -> value`` of the start-ups (:func:`startup_runs`): per joint the steps at a limit after
    0.2 s, the switches between the limits, the RMS error over 5-10 s and the peak torque, and the
    ratio of the RMS errors with and without the blend-in."""
    out = {}
    for name, joints in runs.items():
        for i, m in enumerate(joints, start=1):
            out.update({f"startup_{name}_j{i}_at_limit_after_0_2": str(m.at_limit_after),
                        f"startup_{name}_j{i}_sign_changes": str(m.sign_changes),
                        f"startup_{name}_j{i}_rms_5_10": f"{m.rms_error:.4g}",
                        f"startup_{name}_j{i}_peak": f"{m.peak_torque:.4g}"})
    for i, (a, b) in enumerate(zip(runs["design"], runs["without_blend"]), start=1):
        out[f"startup_j{i}_rms_ratio"] = f"{a.rms_error / b.rms_error:.3f}"
    return out


def _machine() -> dict:
    return {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
            "python": platform.python_version(), "load": list(os.getloadavg())}


def _commit() -> tuple[str, bool]:
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain"], capture_output=True, text=True).stdout.strip())
    except (OSError, subprocess.CalledProcessError):
        return "", True
    return commit, dirty


def main(argv: list[str] | None = None) -> int:
    """Run the study and the start-ups, print every figure and write the record (module docstring);
    the exit status."""
    from cosim.experiments.experiment import build_fmus
    from cosim.registry import PLANT
    from cosim.results import strict_json
    from cosim.results.atomic import atomic_write_text
    from cosim.studies.sweep import default_loops, run_sweep

    ap = argparse.ArgumentParser(prog="python -m cosim.studies.record", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_RECORD, help=f"the record file (default: {DEFAULT_RECORD})")
    ap.add_argument("--smoke", action="store_true", help="the PD loop alone, short runs (seconds)")
    ap.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    ap.add_argument("--fmu-dir", type=Path, default=Path("build") / "fmus")
    ap.add_argument("--cache", type=Path, default=DEFAULT_CACHE,
                    help=f"the study's run and prediction cache (default: {DEFAULT_CACHE}; 'none': no cache)")
    args = ap.parse_args(argv)
    wall0 = time.perf_counter()
    commit, dirty = _commit()  # the code that runs, before anything can change it
    loops = default_loops({"pd_dist"} if args.smoke else None)
    fmus = build_fmus([PLANT.identifier, "ARNNServoController", *[lp.controller for lp in loops]], args.fmu_dir)
    kw = dict(schemes=("gauss-seidel",), t_stop=1.0, boundary_t_stop=2.0, steps=[4e-3, 2e-3, 1e-3, 5e-4]) \
        if args.smoke else {}
    cache = None if str(args.cache) == "none" else args.cache
    study = run_sweep(loops, fmus, predict=True, workers=args.workers, cache_dir=cache, progress="lines", **kw)
    runs = startup_runs(fmus, 2.0 if args.smoke else 10.0)
    figures = {**study_figures(study), **servo_figures(study), **startup_figures(runs)}
    summary = study.summary()
    print(summary)
    print("figures: " + " ".join(f"{k} = {v}" for k, v in figures.items()), flush=True)
    record = {"format": "arnn-cosim figures", "version": 1, "name": args.out.stem,
              "command": [sys.executable, "-m", "cosim.studies.record", *(argv if argv is not None else sys.argv[1:])],
              "commit": commit, "dirty": dirty,
              "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "machine": _machine(), "wall_s": round(time.perf_counter() - wall0, 1),
              "files": {"summary.txt": summary},
              "study": {"groups": [g.to_json() for g in study.groups], "settings": study.settings,
                        "timing": study.timing()},
              "startup": {name: [m.to_json() for m in joints] for name, joints in runs.items()},
              "figures": figures}
    atomic_write_text(args.out, strict_json.dumps(record, indent=1))
    print(f"written: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
