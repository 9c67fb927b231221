"""``arnn-cosim sweep``: step-size sensitivity study (convergence order, stability boundary, table, plots).

What it writes into ``--out`` (default ``results/sweep/``)::

    table.csv, table.json        one row per run (grid and bisection), derived results per group in the JSON
    summary.txt                  the text summary printed at the end
    figures/sweep_error_vs_h.png, figures/sweep_stability_map.png
    cache/<key>.json, .npz       completed runs; a restart with the same inputs skips them

Exit status 0 when the study completed (diverged runs are results, not
failures), 1 when some runs failed with an error (they are rows of the
table), 2 on a usage error, 130 on Ctrl-C.  The Python API is
:func:`cosim.studies.sweep.run_sweep`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cosim.registry import CONTROLLERS, PLANT

CONTROLLER_KEYS = {m.cli_name: m.identifier for m in CONTROLLERS.values()}


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``sweep`` arguments (no heavy imports here)."""
    parser.add_argument("--controllers", nargs="+", choices=sorted(CONTROLLER_KEYS), default=None,
                        help="controllers to study (default: all four, with the disturbance)")
    g = parser.add_argument_group("steps")
    g.add_argument("--h", type=float, nargs="+", default=None, metavar="H",
                   help="explicit list of communication steps in s (default: 4 ms 2^-k down to 15.6 us, 3.9 us for the ARNN)")
    g.add_argument("--h-range", type=float, nargs=2, default=None, metavar=("H_MAX", "H_MIN"),
                   help="steps 4 ms 2^-k within [H_MIN, H_MAX] (successive halvings)")
    g.add_argument("--log-range", type=float, nargs=3, default=None, metavar=("H_MAX", "H_MIN", "COUNT"),
                   help="COUNT log-spaced steps from H_MAX to H_MIN (no halvings: no order estimate)")
    parser.add_argument("--t-stop", type=float, default=None, help="stop time of each run in s (default: 2)")
    parser.add_argument("--schemes", nargs="+", choices=("gauss-seidel", "jacobi"),
                        default=["gauss-seidel", "jacobi"], help="master orderings (default: both)")
    parser.add_argument("--rtol", type=float, default=None,
                        help="relative width of the bisected stability bracket (default: 0.02)")
    parser.add_argument("--no-bisect", action="store_true", help="grid only, no boundary search")
    v = parser.add_argument_group("parameter variations (crossed with every controller)")
    v.add_argument("--payload", type=float, nargs="+", default=[0.0], metavar="KG",
                   help="payload masses added to the last link (default: 0)")
    v.add_argument("--disturbance", nargs="+", choices=("on", "off"), default=None,
                   help="plant disturbance tau_d = 2 sin t on/off (default: on)")
    v.add_argument("--rbf-width", type=float, nargs="+", default=None, help="RBF widths (ARNN, RBFNN)")
    v.add_argument("--gain", action="append", default=[], metavar="NAME=V1,V2",
                   help="controller parameter values, e.g. L2=40,60 (per-joint gains set on every joint)")
    parser.add_argument("--e-tol", type=float, default=None,
                        help="tracking-error tolerance of the 'stable' verdict in rad (default: 0.05)")
    parser.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help="run on this Dask distributed scheduler instead of local processes")
    parser.add_argument("--out", type=Path, default=Path("results") / "sweep", help="output folder (default: results/sweep/)")
    parser.add_argument("--fmu-dir", type=Path, default=Path("build") / "fmus",
                        help="where the FMUs are built and cached (default: build/fmus/)")
    parser.add_argument("--no-cache", action="store_true", help="do not read or write the run cache")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def main(args: argparse.Namespace) -> int:
    """Run the study; see the module docstring for the exit status."""
    import time

    from cosim.errors import ArnnCosimError, CosimError
    from cosim.experiments.experiment import build_fmus
    from cosim.studies.sweep import DEFAULT_RTOL, DEFAULT_T_STOP, default_loops, default_steps, run_sweep
    from cosim.studies.plan import Recording, crossed_variations, halving_grid, log_grid

    try:
        loops = default_loops()
        if args.controllers:
            wanted = {CONTROLLER_KEYS[c] for c in args.controllers}
            loops = [lp for lp in loops if lp.controller in wanted]
        if args.h:
            steps = list(args.h)
        elif args.h_range:
            steps = halving_grid(*args.h_range)
        elif args.log_range:
            steps = log_grid(args.log_range[0], args.log_range[1], int(args.log_range[2]))
        else:
            steps = default_steps(loops)
        values = {}
        if args.rbf_width:
            values["rbf_width"] = args.rbf_width
        for spec in args.gain:
            name, sep, vals = spec.partition("=")
            if not sep or not vals:
                raise CosimError(f"--gain {spec!r}: write NAME=V1,V2 (for example L2=40,60)")
            values[name.strip()] = [float(x) for x in vals.split(",")]
        dist = [d == "on" for d in args.disturbance] if args.disturbance else [None]
        variations = crossed_variations(args.payload, dist, values)
        rec = Recording(e_tol=args.e_tol) if args.e_tol is not None else Recording()
    except (ArnnCosimError, ValueError) as e:
        print(f"arnn-cosim sweep: {e}")
        return 2

    t0 = time.perf_counter()
    print(f"building the FMUs (cached by spec hash) into {args.fmu_dir}/ ...", flush=True)
    fmus = build_fmus([PLANT.identifier, *[lp.controller for lp in loops]], args.fmu_dir)
    print(f"  ready in {time.perf_counter() - t0:.1f} s", flush=True)
    t_stop = args.t_stop or DEFAULT_T_STOP
    n_steps = sum(len(v) for v in steps.values()) if isinstance(steps, dict) else len(steps) * len(loops)
    n_grid = len(variations) * len(args.schemes) * n_steps
    print(f"sweep: {len(loops)} controllers x {len(variations)} variations x {len(args.schemes)} schemes, "
          f"{n_steps} (controller, h) pairs = {n_grid} grid runs, t_stop = {t_stop:g} s, then the bisection",
          flush=True)
    try:
        study = run_sweep(loops, fmus, steps=steps, t_stop=t_stop, schemes=args.schemes, variations=variations,
                          recording=rec, rtol=args.rtol or DEFAULT_RTOL, bisect=not args.no_bisect,
                          workers=args.workers, scheduler=args.scheduler,
                          cache_dir=None if args.no_cache else args.out / "cache",
                          progress=not args.no_progress)
    except KeyboardInterrupt:
        print("interrupted; completed runs are in the cache, run the same command again to continue")
        return 130
    except ArnnCosimError as e:
        print(f"arnn-cosim sweep: {e}")
        return 2
    written = study.save(args.out, figures=not args.no_figures)
    print()
    print(study.summary())
    print()
    print("written: " + ", ".join(str(p) for p in written.values()))
    return 1 if any(r["status"] == "error" for r in study.rows) else 0
