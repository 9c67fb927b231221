"""Runs per second of the default step-size study with 1 and 2 local workers (parallel efficiency).

Each measurement runs the default study of ``arnn-cosim sweep`` (the four
controllers, both schemes, the default grid and bisection, ``t_stop = 2 s``)
without the cache, ``--repeat`` times per worker count, and prints the
median wall time, runs per second, the speed-up over one worker and the
parallel efficiency ``speed-up / workers``.  The runs are unequal (a
diverging ARNN run stops after a few steps, the finest ARNN run takes
512 000), so the efficiency also measures how well the longest runs are
spread.  ``--t-stop`` shortens every run for a quick look.

    .venv/bin/python benchmarks/sweep_speed.py [--workers 1 2] [--repeat 1] [--t-stop 2]
    .venv/bin/python benchmarks/sweep_speed.py --smoke   # the PD loop, 0.2 s runs, 1 and 2 workers (CI)

"sum of run walls" adds up the wall time of every run as measured inside its
worker, and "busy" is that sum over ``workers x wall``: the fraction of the
time the workers had a run to do (the scheduling efficiency).  When the sum
grows with the number of workers, the runs themselves were slowed by CPU
contention (other jobs on a shared machine), not by the study's scheduling.  The figures are only meaningful on an idle machine (the load
average is printed before and after each measurement).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--t-stop", type=float, default=2.0)
    ap.add_argument("--fmu-dir", default=os.path.join("build", "fmus"))
    ap.add_argument("--smoke", action="store_true",
                    help="the PD loop only, 0.2 s runs (the boundary search's too), a 50 %% bracket: "
                         "every part in seconds (figures not meaningful)")
    args = ap.parse_args(argv)

    from cosim.experiments.experiment import build_fmus
    from cosim.studies.sweep import default_loops, run_sweep

    print("load average:", " ".join(f"{x:.2f}" for x in os.getloadavg()), f"({os.cpu_count()} cores)")
    loops = default_loops({"pd_dist"} if args.smoke else None)
    short = {"boundary_t_stop": 0.2, "rtol": 0.5} if args.smoke else {}
    if args.smoke:
        args.t_stop = 0.2
    fmus = build_fmus(["ManipulatorPlant", *[lp.controller for lp in loops]], args.fmu_dir)
    print(f"{'workers':>7} {'runs':>5} {'median wall [s]':>16} {'runs/s':>8} {'speed-up':>9} {'efficiency':>10} "
          f"{'sum of run walls [s]':>21} {'busy':>5} {'load after':>10}")
    base = None
    for w in args.workers:
        walls, busy, n = [], [], 0
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            study = run_sweep(loops, fmus, t_stop=args.t_stop, workers=w, cache_dir=None, **short)
            walls.append(time.perf_counter() - t0)
            busy.append(sum(r.wall_s for r in study.rows))
            n = len(study.rows)
        wall = statistics.median(walls)
        if w == 1:
            base = wall
        speedup = (base / wall) if base else float("nan")
        print(f"{w:>7} {n:>5} {wall:>16.1f} {n / wall:>8.2f} {speedup:>9.2f} {speedup / w:>10.2f} "
              f"{statistics.median(busy):>21.1f} {statistics.median(busy) / (w * wall):>5.2f} "
              f"{os.getloadavg()[0]:>10.2f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
