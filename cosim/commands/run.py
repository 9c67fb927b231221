"""``arnn-cosim run``: build the FMUs if needed, run the paper's scenarios, write results, table, figures.

What it writes into ``--out`` (default ``results/``)::

    runs/<run>.npz, runs/<run>.json, runs/<run>.plant.csv, runs/<run>.controller.csv
    metrics.txt, metrics.json          the table printed at the end, per scenario, run and joint
    figures/<scenario>_{tracking,errors,torques,robust,yhat}.png

Each run is simulated once even when several scenarios show it (the ARNN
with the disturbance is in Figures 4 and 5).  A run that diverges is saved
as the partial result it is, flagged in the table, and makes the exit
status 1; Ctrl-C saves the run in progress and stops (exit status 130).
"""

from __future__ import annotations

import argparse
from pathlib import Path


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``run`` arguments (no heavy imports here)."""
    parser.add_argument("--scenarios", nargs="+", default=None, metavar="NAME",
                        help="scenarios to run (default: all: fig4 fig5 baselines)")
    parser.add_argument("--out", type=Path, default=Path("results"), help="results folder (default: results/)")
    parser.add_argument("--fmu-dir", type=Path, default=Path("build") / "fmus",
                        help="where the FMUs are built and cached (default: build/fmus/)")
    parser.add_argument("--h", type=float, default=None,
                        help="communication step in s (default: the scenarios' measured default, 1e-5)")
    parser.add_argument("--t-stop", type=float, default=None, help="stop time in s (default: the scenarios', 10)")
    parser.add_argument("--scheme", choices=("gauss-seidel", "jacobi"), default="gauss-seidel",
                        help="master ordering (default: gauss-seidel, sampled-data control with a zero-order hold)")
    parser.add_argument("--loop", choices=("auto", "python", "fast"), default="auto",
                        help="stepping loop: the compiled one (fast), the Python one, or auto (default: the "
                             "compiled loop when gcc can build it; both give bit-identical results)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def main(args: argparse.Namespace) -> int:
    """Run the scenarios; return 0 when every run completed, 1 when one diverged, 130 on Ctrl-C."""
    from cosim.errors import ScenarioError
    from cosim.experiments.experiment import run_scenarios

    try:
        campaign = run_scenarios(
            args.scenarios, out=args.out, fmu_dir=args.fmu_dir, h=args.h, t_stop=args.t_stop,
            scheme=args.scheme, loop=args.loop, figures=not args.no_figures,
            progress=False if args.no_progress else None,
        )
    except ScenarioError as e:
        print(f"arnn-cosim run: {e}")
        return 2
    print()
    print(campaign.table())
    out = args.out
    if not args.no_figures:
        print(f"figures: {len(campaign.files.get('figures', []))} PNG files in {out / 'figures'}/")
    print(f"results: {out}/runs/ (npz, json, csv per run), {out}/metrics.txt, {out}/metrics.json")
    if campaign.diverged:
        print(f"diverged: {', '.join(campaign.diverged)} (see the table; partial results saved)")
    return campaign.status
