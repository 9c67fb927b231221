"""Measure the largest communication step at which each scenario run is stable.

For every run of every scenario (cosim.experiments.scenarios) and every h of a grid, run
the monolithic sampled reference (cosim.master.reference.SampledReference: the same
CasADi functions as the FMUs, the same zero-order hold and RK4 stepping, no
FMU overhead) for the scenario's t_stop and print: diverged (and when), the
max tracking error after the transient, and the peak torque.  A run counts as
stable at h when it does not diverge (bound 1e6 on every recorded value) and
its max |e| after the transient is below 0.05 rad.

    .venv/bin/python benchmarks/cosim_stable_step.py [--t-stop 10] [--h 1e-3 5e-4 ...]
    .venv/bin/python benchmarks/cosim_stable_step.py --smoke   # 0.1 s runs at 1 ms and 0.1 ms (CI)
"""

from __future__ import annotations

import argparse
import time

from cosim.experiments.experiment import record_for, reference_for, specs_for
from cosim.experiments.metrics import run_metrics
from cosim.experiments.scenarios import SCENARIOS

GRID = (1e-3, 5e-4, 2e-4, 1e-4, 5e-5, 4e-5, 2.5e-5, 2e-5, 1e-5)  # each divides t_stop = 10 s
STABLE_ERROR = 0.05  # rad


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-stop", type=float, default=10.0)
    ap.add_argument("--h", type=float, nargs="*", default=list(GRID))
    ap.add_argument("--runs", nargs="*", default=None, help="run keys (default: all)")
    ap.add_argument("--smoke", action="store_true",
                    help="every run for 0.1 s at h = 1 ms and 0.1 ms: every part in seconds")
    args = ap.parse_args(argv)
    if args.smoke:
        args.t_stop, args.h = 0.1, [1e-3, 1e-4]
    runs = {}
    for sc in SCENARIOS.values():
        for r in sc.runs:
            if not r.one_fmu:  # a one-FMU loop is its two-FMU run's loop, whose rows it would repeat
                runs.setdefault(r.key, (r, sc))
    print(f"{'run':<20} {'h [s]':>8} {'status':<26} {'max|e| t>=T_tr [rad]':>19} {'peak|tau| [N m]':>16} {'wall [s]':>8}")
    largest = {}
    for key, (run, sc) in runs.items():
        if args.runs and key not in args.runs:
            continue
        for h in sorted(args.h, reverse=True):
            n_steps = round(args.t_stop / h)
            ref = reference_for(run, jit=n_steps > 100_000)
            every = max(1, int(round(1e-3 / h)))
            t0 = time.perf_counter()
            res = ref.run(h=h, t_stop=args.t_stop, record=record_for(specs_for(run)), record_every=every, bound=1e6)
            wall = time.perf_counter() - t0
            if len(res) > 2:
                m = run_metrics(res, key, sc.n_joints, min(sc.transient, args.t_stop / 2))
                emax = max(x.max_error_after for x in m)
                tmax = max(x.peak_torque for x in m)
            else:
                emax = tmax = float("nan")
            stable = not res.diverged and emax < STABLE_ERROR
            status = "stable" if stable else (f"diverged t={res.divergence.time:.4g}s" if res.diverged else "unstable/large error")
            print(f"{key:<20} {h:>8.2g} {status:<26} {emax:>19.4g} {tmax:>16.4g} {wall:>8.1f}", flush=True)
            if stable:
                largest.setdefault(key, h)  # grid is walked from large to small h
    print()
    measured = [k for k in runs if not args.runs or k in args.runs]
    for key in measured:
        print(f"largest stable h of {key}: {largest.get(key, 'none in the grid')}")
    if measured and all(k in largest for k in measured):
        print(f"largest h stable for every run: {min(largest[k] for k in measured):g} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
