"""``arnn-cosim claims``: the paper's claims under every defensible reading, and what each verdict depends on.

Runs the claims' scenarios (``fig4``, ``fig5``, ``payload``, ``mismatch``) under every combination
of the readings the paper leaves open (:mod:`cosim.experiments.readings`; ``--list`` prints them
with their evidence) and writes into ``--out`` (default ``results/claims/``)::

    sensitivity.json     the record: settings, readings, per reading the verdicts and metric values,
                         per claim the counts and what it depends on, the learned model, timing
    sensitivity-summary.json   the same without the values of readings that change more than
                         one reading from the project's (what docs/_data/claims/ keeps)
    sensitivity.txt      the summary, the verdict grid and every reading's claims table
    figures/claims_by_reading.png, claims_metrics.png, learned_model.png
    cache/<key>.json     completed runs; a restart with the same inputs skips them
    manifest.json        every file above with its SHA-256, written last

The full grid is 384 readings and 456 distinct runs of 10 s at h = 1e-5 s (about 12 minutes on
two cores); ``--readings`` varies only some readings (the others at the project's choice) and
``--t-stop`` shortens the runs::

    arnn-cosim claims --readings width baseline --t-stop 2 --workers 2

``arnn-cosim run`` quotes the record of ``results/claims/`` under its claims table.  Exit status 0
when every run completed (a diverged run is a result), 1 when some runs failed with an error
(their claims are not evaluated), 2 for a usage or configuration error, 3 for an output or
environment error, 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.commands.arguments import add_force_option, add_progress_options, positive_seconds, whole_number

#: The readings' names, for --readings (kept here so that --help imports nothing heavy).
READING_NAMES = ("width", "xi", "lambda2", "rates", "rows", "plant", "baseline")


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``claims`` arguments (no heavy imports here)."""
    parser.add_argument("--list", action="store_true",
                        help="print the readings, their choices and the evidence for each, and stop")
    parser.add_argument("--readings", nargs="+", choices=READING_NAMES, default=None, metavar="READING",
                        help=f"the readings to vary (default: all: {' '.join(READING_NAMES)}); the others keep "
                             "the project's choice")
    parser.add_argument("--t-stop", type=positive_seconds, default=None,
                        help="stop time of every run in s (default: the scenarios' 10; below 10 s the payload "
                             "step at 5 s may fall outside the runs)")
    parser.add_argument("--h", type=positive_seconds, default=None,
                        help="communication step in s (default: the scenarios' 1e-5)")
    parser.add_argument("--workers", type=whole_number, default=None, help="local worker processes (default: all cores)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help="run on this Dask distributed scheduler instead of local processes")
    parser.add_argument("--out", type=Path, default=Path("results") / "claims",
                        help="output folder (default: results/claims/)")
    parser.add_argument("--fmu-dir", type=Path, default=Path("build") / "fmus",
                        help="where the FMUs are built and cached (default: build/fmus/)")
    add_force_option(parser)
    parser.add_argument("--no-cache", action="store_true", help="do not read or write the run cache")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--wide", action="store_true",
                        help="print the summary and the grid one line per row, with every reading's metric "
                             "values, however wide (the layout of sensitivity.txt)")
    add_progress_options(parser)


def _list(width: int | None) -> str:
    from cosim.experiments.readings import READINGS
    from cosim.experiments.text import wrap

    lines = []
    for r in READINGS:
        lines.append(wrap(f"{r.name}: {r.question} (the paper: {r.paper})", width))
        for i, c in enumerate(r.choices):
            tag = " [default]" if i == 0 else ""
            how = " ".join(c.assignments) or f"the plant's {c.link_model} links"
            if c.arnn_model:
                how += f" (the ARNN's runs on the {c.arnn_model} FMU)"
            lines.append(wrap(f"  {c.name}{tag}: {c.label}; {how}", width, indent="      "))
            lines.append(wrap(f"      evidence: {c.evidence}", width, indent="    "))
    return "\n".join(lines)


def _bar(enabled: bool | None):
    """A progress callback ``(done, total)`` on stderr (``None``: on a terminal only)."""
    if enabled is False or (enabled is None and not sys.stderr.isatty()):
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(total=0, unit="run", file=sys.stderr, leave=False)

    def update(done: int, total: int) -> None:
        if total:
            bar.total += total
            bar.refresh()
        bar.update(done)

    return update, bar.close


def main(args: argparse.Namespace) -> int:
    """Run the study; see the module docstring for the exit status."""
    import shlex

    from cosim.experiments.text import terminal_width, wrap

    width = None if args.wide else terminal_width()
    if args.list:
        print(_list(width))
        return 0
    import os

    from cosim.studies.runner import start_workers

    if args.scheduler is None and (args.workers or os.cpu_count() or 1) > 1:
        start_workers()  # the workers' imports overlap this process's set-up
    from cosim.experiments.scenarios import DEFAULT_H, T_STOP
    from cosim.studies.claims import run_sensitivity
    from cosim.results.output import OutputFolder

    def say(text: str, **_) -> None:
        print(wrap(text, width), flush=True)

    progress, close_bar = _bar(False if args.no_progress else (True if args.progress else None))
    command = "arnn-cosim claims " + " ".join(shlex.quote(a) for a in sys.argv[2:]) if len(sys.argv) > 1 else ""
    # the run cache outlives an invocation (a restart skips the completed runs), as the sweep's does
    with OutputFolder(args.out, "claims", say, force=args.force, fmu_dir=args.fmu_dir, keep=("cache/",)) as folder:
        try:
            study = run_sensitivity(args.readings, t_stop=args.t_stop or T_STOP, h=args.h or DEFAULT_H,
                                    fmu_dir=args.fmu_dir, workers=args.workers, scheduler=args.scheduler,
                                    cache_dir=None if args.no_cache else args.out / "cache",
                                    progress=progress, log=say)
        except KeyboardInterrupt:
            close_bar()
            say("interrupted; " + ("nothing was kept (--no-cache)" if args.no_cache else
                                   "completed runs are in the cache, run the same command again to continue"))
            return 130
        close_bar()
        written = study.save(args.out, figures=not args.no_figures, command=command)
        folder.commit(written, {"status": "complete"})
    print(study.grid(width))
    print()
    print(study.summary(width))
    t = study.timing
    say(f"\n{t['runs']} runs ({t['run_now']} run now, {t['cached']} from the cache) in {t['wall_s']:.0f} s on "
        f"{t['backend']} ({t['run_s']:.0f} s of runs)")
    say("written: " + ", ".join(str(p) for p in written.values()))
    failed = sorted({o.loop for o in study.outcomes if o.error})
    if failed:
        say(f"runs failed with an error: {', '.join(failed)}; see sensitivity.json")
        return 1
    return 0
