"""The sweep's largest stable step against an independent bisection over 10 s runs.

The independent reference does not use the study machinery: for each loop (plant with the
disturbance, Gauss-Seidel) it bisects ``h`` geometrically with plain
:class:`cosim.master.cosimulation.CoSimulation` runs of 10 s that record the torque at *every*
step, and calls a step stable when the run does not diverge, every ``|tau_i|`` after 1 s stays
below 1e3 N m, and ``|e_i|`` over the last quarter stays below 0.05 rad.  It stops at a relative
bracket width of 0.2 %.  Then the default study (``run_sweep`` with its default steps,
stop times, verdict and ``rtol``, Gauss-Seidel only) runs on the same loops, and its largest
stable step is compared with the reference boundary::

    .venv/bin/python benchmarks/stable_boundary.py [--controllers pd backstepping arnn]
    .venv/bin/python benchmarks/stable_boundary.py --smoke   # PD only, 1 s runs, 50 % brackets (CI)

``--smoke`` runs every part on the PD loop with 1 s runs (torque criterion after 0.25 s), both
bisections to a 50 % bracket: the figures say nothing about the 10 s boundary.

Last line: ``max relative difference = X %`` over the loops.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass

import numpy as np

#: Brackets known to contain each loop's limit (stable, not stable), from earlier studies.
BRACKETS = {"pd": (5e-4, 2e-3), "backstepping": (5e-4, 2e-3), "arnn": (1e-5, 1e-4), "rbfnn": (2e-4, 2e-3)}
T_STOP, T_SETTLE, TAU_MAX, E_TOL, RTOL = 10.0, 1.0, 1e3, 0.05, 2e-3


@dataclass(frozen=True)
class Settings:
    """Run length, start of the torque criterion and bracket width of both boundary searches."""

    t_stop: float = T_STOP
    t_settle: float = T_SETTLE
    rtol: float = RTOL


SMOKE = Settings(t_stop=1.0, t_settle=0.25, rtol=0.5)


def stable_at(run, fmus, h: float, cfg: Settings = Settings()) -> tuple[bool, str]:
    from cosim.experiments.experiment import cosimulation_for

    t_stop = math.ceil(cfg.t_stop / h - 1e-9) * h
    with cosimulation_for(run, fmus) as sim:
        record = [f"controller.tau[{i}]" for i in (1, 2, 3)] + [f"controller.z1[{i}]" for i in (1, 2, 3)]
        res = sim.run(h=h, t_stop=t_stop, record=record, record_every=1, bound=1e6, progress=False)
    if res.diverged:
        return False, f"diverged at {res.divergence.time:.4g} s"
    after = res.time >= cfg.t_settle
    tau = max(float(np.max(np.abs(res[f"controller.tau[{i}]"][after]))) for i in (1, 2, 3))
    last = res.time >= 0.75 * res.time[-1]
    e = max(float(np.max(np.abs(res[f"controller.z1[{i}]"][last]))) for i in (1, 2, 3))
    ok = tau <= TAU_MAX and e <= E_TOL
    return ok, f"max|tau| after {cfg.t_settle:g} s = {tau:.4g} N m, max|e| last quarter = {e:.3g} rad"


def reference_boundary(run, fmus, lo: float, hi: float, cfg: Settings = Settings()) -> tuple[float, float]:
    ok_lo, _ = stable_at(run, fmus, lo, cfg)
    ok_hi, _ = stable_at(run, fmus, hi, cfg)
    if not ok_lo or ok_hi:
        raise SystemExit(f"{run.key}: the starting bracket ({lo:g}, {hi:g}) does not hold the limit")
    while hi / lo - 1 > cfg.rtol:
        mid = math.sqrt(lo * hi)
        ok, why = stable_at(run, fmus, mid, cfg)
        print(f"    {run.key:<20} h = {mid:.6g} s: {'stable' if ok else 'not stable'} ({why})", flush=True)
        lo, hi = (mid, hi) if ok else (lo, mid)
    return lo, hi


def main(argv: list[str] | None = None) -> int:
    from cosim.experiments.experiment import build_fmus
    from cosim.registry import PLANT
    from cosim.studies.plan import Recording
    from cosim.studies.sweep import default_loops, run_sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", nargs="+", default=["pd", "backstepping", "arnn"], choices=sorted(BRACKETS))
    ap.add_argument("--fmu-dir", default="build/fmus")
    ap.add_argument("--smoke", action="store_true",
                    help="PD only, 1 s runs, 50 %% brackets: every part in seconds (figures not meaningful)")
    args = ap.parse_args(argv)
    cfg = SMOKE if args.smoke else Settings()
    if args.smoke:
        args.controllers = ["pd"]
    from cosim.experiments.scenarios import ARNN_DIST, BACKSTEPPING_DIST, PD_DIST, RBFNN_DIST

    runs = {"pd": PD_DIST, "backstepping": BACKSTEPPING_DIST, "arnn": ARNN_DIST, "rbfnn": RBFNN_DIST}
    chosen = {k: runs[k] for k in args.controllers}
    fmus = build_fmus([PLANT.identifier, *[r.controller for r in chosen.values()]], args.fmu_dir)
    print(f"independent bisection: {cfg.t_stop:g} s runs, every step recorded, |tau| <= {TAU_MAX:g} N m after "
          f"{cfg.t_settle:g} s, |e| <= {E_TOL:g} rad in the last quarter, to {cfg.rtol:.1%}")
    reference = {}
    for key, run in chosen.items():
        t0 = time.perf_counter()
        reference[key] = reference_boundary(run, fmus, *BRACKETS[key], cfg)
        print(f"  {key}: limit in [{reference[key][0]:.6g}, {reference[key][1]:.6g}] s "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)
    loops = [lp for lp in default_loops() if lp.key in {r.key for r in chosen.values()}]
    t0 = time.perf_counter()
    if args.smoke:  # the study on the same short runs and wide bracket, one worker
        study = run_sweep(loops, fmus, steps=[4e-3, 2e-3, 1e-3, 5e-4], t_stop=cfg.t_stop, schemes=("gauss-seidel",),
                          recording=Recording(t_settle=cfg.t_settle), rtol=cfg.rtol,
                          boundary_t_stop=cfg.t_stop, workers=1)
    else:
        study = run_sweep(loops, fmus, schemes=("gauss-seidel",), workers=None)
    print(f"default study (Gauss-Seidel): {time.perf_counter() - t0:.0f} s")
    worst = 0.0
    for g in study.groups:
        key = next(k for k, r in chosen.items() if r.key == g.loop)
        lo, hi = reference[key]
        h_star = math.sqrt(lo * hi)
        diff = g.bracket.h_lo / h_star - 1
        worst = max(worst, abs(diff))
        print(f"  {key:<13} sweep largest stable h = {g.bracket.h_lo:.6g} s (bracket to {g.bracket.h_hi:.6g}), "
              f"reference {h_star:.6g} s: {diff:+.2%}")
    print(f"max relative difference = {worst:.2%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
