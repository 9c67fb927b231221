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
    import json
    import time

    from cosim.atomic import atomic_write_text
    from cosim.errors import CosimError
    from cosim.experiment import build_fmus, identifiers_of, run_cosim
    from cosim.metrics import format_table, metrics_json, run_metrics
    from cosim.scenarios import SCENARIOS, get_scenario

    try:
        scenarios = [get_scenario(n) for n in (args.scenarios or list(SCENARIOS))]
    except CosimError as e:
        print(f"arnn-cosim run: {e}")
        return 2
    out: Path = args.out
    progress = False if args.no_progress else None

    t_build = time.perf_counter()
    print(f"building the FMUs (cached by spec hash) into {args.fmu_dir}/ ...", flush=True)
    fmus = build_fmus(identifiers_of(scenarios), args.fmu_dir)
    print(f"  {', '.join(p.name for p in fmus.values())} ready in {time.perf_counter() - t_build:.1f} s", flush=True)

    results = {}
    status = 0
    for sc in scenarios:
        for run in sc.runs:
            if run.key in results:
                continue
            h = args.h or sc.h
            t_stop = args.t_stop or sc.t_stop
            print(f"run {run.key}: {run.label} against the plant, h = {h:g} s, t_stop = {t_stop:g} s, "
                  f"{args.scheme} ...", flush=True)
            res = run_cosim(run, sc, fmus, h=h, t_stop=t_stop, scheme=args.scheme, progress=progress,
                            loop=args.loop)
            res.save(out / "runs", run.key)
            results[run.key] = res
            wall = res.metadata["wall_time_s"]
            if res.diverged:
                print(f"  DIVERGED: {res.divergence.describe()}", flush=True)
                status = 1
            elif res.interrupted:
                print(f"  interrupted at t = {res.time[-1]:.6g} s; partial result saved", flush=True)
                break
            else:
                print(f"  done in {wall:.1f} s ({wall / res.metadata['n_steps'] * 1e6:.1f} us per step, "
                      f"{res.metadata['loop']} loop)", flush=True)
        else:
            continue
        status = 130
        break

    lines, table_rows = [], []
    for sc in scenarios:
        rows = []
        for run in sc.runs:
            if run.key in results:
                rows += run_metrics(results[run.key], run.label, sc.n_joints, sc.transient)
        if not rows:
            continue
        table_rows.append({"scenario": sc.name, "title": sc.title, "transient": sc.transient,
                           "rows": metrics_json(rows)})
        lines += [f"== {sc.name}: {sc.title} (transient T_tr = {sc.transient:g} s) ==", format_table(rows), ""]
    text = "\n".join(lines)
    print()
    print(text)
    atomic_write_text(out / "metrics.txt", text + "\n")
    atomic_write_text(out / "metrics.json", json.dumps(table_rows, indent=2) + "\n")

    if not args.no_figures:
        from cosim.plots import scenario_figures

        written = []
        for sc in scenarios:
            rs = {run.label: results[run.key] for run in sc.runs if run.key in results}
            if rs:
                written += scenario_figures(rs, sc.name, sc.title, sc.n_joints, out / "figures",
                                            t_max=args.t_stop or sc.t_stop)
        print(f"figures: {len(written)} PNG files in {out / 'figures'}/")
    print(f"results: {out}/runs/ (npz, json, csv per run), {out}/metrics.txt, {out}/metrics.json")
    return status
