"""``arnn-cosim sweep``: step-size sensitivity study (convergence order, stability boundary, table, plots).

What it writes into ``--out`` (default ``results/sweep/``)::

    table.csv, table.json        one row per run (grid, dense sampling, bisection), derived results per group in the JSON
    summary.txt                  the text summary printed at the end
    timing.json                  how it ran: back end, wall times, runs made and read from the cache
    figures/sweep_error_vs_h.png, figures/sweep_stability_map.png
    cache/<key>.json, .npz       completed runs (cache/predictions/: the predictions); a restart with the same inputs skips them

Parameter variations use the vocabulary of :mod:`cosim.experiments.parameters`; each ``--vary`` is
one axis, crossed with the others, with ``--payload`` and with ``--disturbance``::

    arnn-cosim sweep --controllers pd --vary controller.L2 40 60 --vary plant.m[3] 1.6 3.2

Every value is checked (name, count, range) before any run, as are the steps, the stop time, the
tolerances and the output folder.  Exit status 0 when the study completed (diverged runs are
results, not failures), 1 when some runs failed with an error (they are rows of the table), 2 for
a usage or configuration error, 3 for an output or environment error (an unwritable folder, an
unreachable scheduler), 130 on Ctrl-C.  The Python API is :func:`cosim.studies.sweep.run_sweep`.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from cosim.commands.run import positive_seconds
from cosim.registry import CONTROLLERS, PLANT

#: ``--controllers`` names -> the loop keys of :func:`cosim.studies.sweep.default_loops`.
LOOP_KEYS = {**{m.cli_name: f"{m.cli_name}_dist" for m in CONTROLLERS.values()
                if not m.identifier.endswith("ServoController")}, "arnn-servo": "arnn_servo"}


def _number(text: str, what: str, lower: float, strict: bool, upper: float | None = None) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    ok = math.isfinite(x) and (x > lower if strict else x >= lower) and (upper is None or x < upper)
    if not ok:
        bound = f"{'>' if strict else '>='} {lower:g}" + (f" and < {upper:g}" if upper is not None else "")
        raise argparse.ArgumentTypeError(f"{text!r}: {what} must be a finite number {bound}")
    return x


def _rtol(text: str) -> float:
    return _number(text, "the relative bracket width", 0.0, True, 1.0)


def _tolerance(text: str) -> float:
    return _number(text, "the tracking-error tolerance (rad)", 0.0, True)


def _torque(text: str) -> float:
    return _number(text, "the torque criterion (N m)", 0.0, True)


def _settle(text: str) -> float:
    return _number(text, "the settling time (s)", 0.0, False)


def _fraction(text: str) -> float:
    return _number(text, "the fraction of the time at an actuator limit", 0.0, False, 1.0)


def _mass(text: str) -> float:
    return _number(text, "a payload mass (kg)", 0.0, False)


def _count(text: str) -> int:
    try:
        k = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if k < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return k


class LogRange(argparse.Action):
    """``--log-range H_MAX H_MIN COUNT``: two step sizes (s, > 0) and a whole number >= 2."""

    def __call__(self, parser, namespace, values, option_string=None):
        try:
            h_max, h_min = (positive_seconds(v) for v in values[:2])
            count = _count(values[2])
            if count < 2:
                raise argparse.ArgumentTypeError(f"COUNT {values[2]!r} must be >= 2")
        except argparse.ArgumentTypeError as e:
            parser.error(f"argument {option_string}: {e}")
        setattr(namespace, self.dest, (h_max, h_min, count))


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``sweep`` arguments (no heavy imports here)."""
    parser.add_argument("--controllers", nargs="+", choices=sorted(LOOP_KEYS), default=None,
                        help="controllers to study (default: all four with the disturbance, and arnn-servo, "
                             "the ARNN's servo-rate design for 1 ms)")
    g = parser.add_argument_group("steps")
    g.add_argument("--h", type=positive_seconds, nargs="+", default=None, metavar="H",
                   help="explicit list of communication steps in s (default: 4 ms 2^-k down to 15.6 us, 3.9 us for the ARNN)")
    g.add_argument("--h-range", type=positive_seconds, nargs=2, default=None, metavar=("H_MAX", "H_MIN"),
                   help="steps 4 ms 2^-k within [H_MIN, H_MAX] (successive halvings)")
    g.add_argument("--log-range", nargs=3, action=LogRange, default=None, metavar=("H_MAX", "H_MIN", "COUNT"),
                   help="COUNT log-spaced steps from H_MAX to H_MIN (no halvings: no order estimate)")
    parser.add_argument("--t-stop", type=positive_seconds, default=None,
                        help="stop time of the grid runs in s (default: 2)")
    parser.add_argument("--boundary-t-stop", type=positive_seconds, default=None,
                        help="stop time of the boundary search's runs in s (default: 10)")
    parser.add_argument("--schemes", nargs="+", choices=("gauss-seidel", "jacobi"),
                        default=["gauss-seidel", "jacobi"], help="master orderings (default: both)")
    parser.add_argument("--rtol", type=_rtol, default=None,
                        help="relative width of the bisected stability bracket, in (0, 1) (default: 0.01)")
    parser.add_argument("--no-bisect", action="store_true", help="grid only, no dense sampling of the stable set")
    parser.add_argument("--density", type=_count, default=None,
                        help="samples per octave of h where the verdict changes (default: 8, a 9 %% spacing)")
    parser.add_argument("--predict", action="store_true",
                        help="also predict each limit from the linearised communication step (minutes on two cores; "
                             "cached in --out/cache/predictions/)")
    v = parser.add_argument_group("parameter variations (crossed with every controller)")
    v.add_argument("--payload", type=_mass, nargs="+", default=[0.0], metavar="KG",
                   help="payload masses added to the last link (default: 0)")
    v.add_argument("--disturbance", nargs="+", choices=("on", "off"), default=None,
                   help="plant disturbance tau_d = 2 sin t on/off (default: on)")
    v.add_argument("--vary", nargs="+", action="append", default=[], metavar=("INSTANCE.NAME", "VALUE"),
                   help="one axis of values of a parameter, e.g. --vary controller.L2 40 60 (every joint), "
                        "--vary controller.L2 40,60,60 80,60,60 (each joint), --vary arnn.rbf_width 0.8 1.2, "
                        "--vary plant.m[3] 1.6 3.2; repeatable, the axes are crossed")
    parser.add_argument("--e-tol", type=_tolerance, default=None,
                        help="tracking-error tolerance of the 'stable' verdict in rad, > 0 (default: 0.05)")
    parser.add_argument("--tau-max", type=_torque, default=None,
                        help="torque criterion of the 'stable' verdict for a loop without actuator limits: |tau| "
                             "after --t-settle in N m, > 0 (default: 1000)")
    parser.add_argument("--saturation-tolerance", type=_fraction, default=None,
                        help="largest fraction of the steps after --t-settle at an actuator limit of a 'stable' "
                             "saturated loop, in [0, 1) (default: 0.01)")
    parser.add_argument("--t-settle", type=_settle, default=None,
                        help="start of everything the verdict judges in s, >= 0 (default: 1)")
    parser.add_argument("--workers", type=_count, default=None, help="local worker processes (default: all cores)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help="run on this Dask distributed scheduler instead of local processes")
    parser.add_argument("--out", type=Path, default=Path("results") / "sweep", help="output folder (default: results/sweep/)")
    parser.add_argument("--fmu-dir", type=Path, default=Path("build") / "fmus",
                        help="where the FMUs are built and cached (default: build/fmus/)")
    parser.add_argument("--no-cache", action="store_true", help="do not read or write the run cache")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--wide", action="store_true",
                        help="print the summary one line per group, however wide (the layout of summary.txt), "
                             "instead of fitting it to the terminal")
    bars = parser.add_mutually_exclusive_group()
    bars.add_argument("--progress", action="store_true", default=None,
                      help="a progress bar even when stderr is not a terminal")
    bars.add_argument("--no-progress", action="store_true", help="no progress bar")


def variation_axes(vary: list[list[str]], loops) -> tuple[dict, list[str]]:
    """The ``--vary`` axes resolved on the studied loops: ``{axis: [(label, values), ...]}`` and notes.

    Raises
    ------
    ParameterError
        A bad name, count or value (with the closest known names), or an axis without values.
    """
    from cosim.errors import ParameterError
    from cosim.experiments.parameters import parse, resolve

    axes: dict[str, list] = {}
    notes: list[str] = []
    for item in vary:
        target, values = item[0], item[1:]
        if not values:
            raise ParameterError(f"--vary {target}: give the values after the name, e.g. --vary controller.L2 40 60")
        if "=" in target:
            raise ParameterError(f"--vary {target!r}: write the name and its values apart, e.g. "
                                 "--vary controller.L2 40 60")
        if target in axes:
            raise ParameterError(f"--vary {target} is given twice; give all its values in one --vary")
        axis = []
        for value in values:
            resolved, axis_notes = resolve([parse(f"{target}={value}")], loops)
            merged_values: dict[str, dict[str, float]] = {"plant": {}, "controller": {}}
            for per_loop in resolved.values():
                for inst in merged_values:
                    merged_values[inst].update(per_loop[inst])
            axis.append((value, merged_values))
            notes += [n for n in axis_notes if n not in notes]
        axes[target] = axis
    return axes, notes


def main(args: argparse.Namespace) -> int:
    """Run the study; see the module docstring for the exit status."""
    import time

    from cosim.studies.runner import start_workers

    if args.scheduler is None and (args.workers or os.cpu_count() or 1) > 1:
        start_workers()  # the workers' imports run beside this process's imports and set-up below
    from cosim.experiments.experiment import build_fmus
    from cosim.results.output import OutputFolder
    from cosim.studies.plan import Recording, crossed_variations, halving_grid, log_grid
    from cosim.studies.stable_set import DEFAULT_DENSITY
    from cosim.studies.sweep import (
        DEFAULT_BOUNDARY_T_STOP, DEFAULT_RTOL, DEFAULT_T_STOP, default_loops, default_steps, run_sweep,
    )
    from cosim.studies.verdict import Thresholds

    loops = default_loops({LOOP_KEYS[c] for c in args.controllers} if args.controllers else None)
    if args.h:
        steps = list(args.h)
    elif args.h_range:
        steps = halving_grid(*args.h_range)
    elif args.log_range:
        steps = log_grid(*args.log_range)
    else:
        steps = default_steps(loops)
    from cosim.experiments.text import terminal_width, wrap

    width = None if args.wide else terminal_width()
    say = lambda text: print(wrap(text, width), flush=True)  # noqa: E731 - every line fits the terminal
    axes, notes = variation_axes(args.vary, loops)
    for note in notes:
        say(note)
    dist = [d == "on" for d in args.disturbance] if args.disturbance else [None]
    variations = crossed_variations(args.payload, dist, axes)
    rec = Recording(thresholds=Thresholds(**{k: v for k, v in (
        ("e_tol", args.e_tol), ("tau_max", args.tau_max), ("t_settle", args.t_settle),
        ("saturation_tolerance", args.saturation_tolerance)) if v is not None}))
    t_stop = DEFAULT_T_STOP if args.t_stop is None else args.t_stop
    rtol = DEFAULT_RTOL if args.rtol is None else args.rtol
    progress = False if args.no_progress else (True if args.progress else None)

    with OutputFolder(args.out, "sweep") as folder:
        t0 = time.perf_counter()
        say(f"building the FMUs (cached by spec hash) into {args.fmu_dir}/ ...")
        fmus = build_fmus([PLANT.identifier, *[lp.controller for lp in loops]], args.fmu_dir)
        say(f"  ready in {time.perf_counter() - t0:.1f} s")
        n_steps = sum(len(v) for v in steps.values()) if isinstance(steps, dict) else len(steps) * len(loops)
        n_grid = len(variations) * len(args.schemes) * n_steps
        say(f"sweep: {len(loops)} controllers x {len(variations)} variations x {len(args.schemes)} schemes, "
            f"{n_steps} (controller, h) pairs = {n_grid} grid runs, t_stop = {t_stop:g} s, then the stable sets"
            + (" and the predictions" if args.predict else ""))
        try:
            study = run_sweep(loops, fmus, steps=steps, t_stop=t_stop, schemes=args.schemes, variations=variations,
                              recording=rec, rtol=rtol, bisect=not args.no_bisect, predict=args.predict,
                              density=DEFAULT_DENSITY if args.density is None else args.density,
                              boundary_t_stop=DEFAULT_BOUNDARY_T_STOP if args.boundary_t_stop is None
                              else args.boundary_t_stop,
                              workers=args.workers, scheduler=args.scheduler,
                              cache_dir=None if args.no_cache else args.out / "cache",
                              progress=progress)
        except KeyboardInterrupt:
            say("interrupted; completed runs are in the cache, run the same command again to continue")
            return 130
        written = study.save(args.out, figures=not args.no_figures)
        folder.commit({str(p.relative_to(args.out)): p for p in _flat(written)})
    say("\n" + study.summary(width))
    say(study.timing() + "\n")
    say("written: " + ", ".join(str(p) for p in _flat(written)))
    return 1 if any(not r.ok for r in study.rows) else 0


def _flat(written) -> list[Path]:
    out = []
    for v in written.values():
        out += [Path(x) for x in v] if isinstance(v, (list, tuple)) else [Path(v)]
    return out

