"""The sweep's guaranteed stable step against an independent bisection with the same verdict.

The independent reference does not use the study machinery (no runner, no stable set, no
search): for each loop (plant with the disturbance, Gauss-Seidel) it bisects ``h`` geometrically
with plain :class:`cosim.master.cosimulation.CoSimulation` runs of 10 s that record every step and
keep no statistics window, and judges each run with the project's one verdict,
:func:`cosim.studies.verdict.judge` (the study's default thresholds: after ``t_settle`` = 1 s, or
after the reference blend-in for a loop that has one, the servo ARNN's 1.5 s, the torque within 1e3 N m, or within the actuator limits and at them at most 1 % of the time for a
saturated loop; ``|e| <= 0.05`` rad over the whole rest of the run; no growing envelope).  It
stops at a relative bracket width of 0.2 %.  Then the study (``run_sweep`` with its default
steps, stop times, verdict, density and ``rtol``, Gauss-Seidel only) runs on the same loops, and
its guaranteed limit (the largest sampled step below which every sampled step is stable; the
geometric mean of its bracket) is compared with the reference's::

    .venv/bin/python benchmarks/stable_boundary.py [--controllers pd backstepping arnn arnn-servo]
    .venv/bin/python benchmarks/stable_boundary.py --smoke   # PD only, 1 s runs, 50 % brackets (CI)

``--smoke`` runs every part on the PD loop with 1 s runs (``t_settle`` 0.25 s) and both searches
to a 50 % bracket: the figures say nothing about the 10 s boundary.

Last line: ``max relative difference = X %`` over the loops.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass

#: Brackets known to contain each loop's limit (stable, not stable), from earlier studies.
BRACKETS = {"pd": (5e-4, 2e-3), "backstepping": (5e-4, 2e-3), "arnn": (1e-5, 1e-4), "rbfnn": (2e-4, 2e-3),
            "arnn-servo": (2e-3, 2.6e-3)}
T_STOP, T_SETTLE, RTOL = 10.0, 1.0, 2e-3
N = 3
RECORD = ([f"plant.{b}[{i}]" for b in ("q", "tau") for i in range(1, N + 1)]
          + [f"controller.{b}[{i}]" for b in ("tau", "q_d") for i in range(1, N + 1)])


@dataclass(frozen=True)
class Settings:
    """Run length, the verdict's ``t_settle`` and the bracket width of both searches."""

    t_stop: float = T_STOP
    t_settle: float = T_SETTLE
    rtol: float = RTOL


SMOKE = Settings(t_stop=1.0, t_settle=0.25, rtol=0.5)


def stable_at(run, fmus, h: float, cfg: Settings = Settings()) -> tuple[bool, str]:
    """The verdict of one plain co-simulation of ``run`` at ``h`` (every step recorded)."""
    from cosim.experiments.experiment import cosimulation_for
    from cosim.studies.verdict import Thresholds, actuator_limits, blend_in_time, judge

    t_stop = math.ceil(cfg.t_stop / h - 1e-9) * h
    with cosimulation_for(run, fmus) as sim:
        res = sim.run(h=h, t_stop=t_stop, record=RECORD, record_every=1, bound=1e6, progress=False)
    values = run.parameters()["controller"]
    verdict = judge(res, N, Thresholds(t_settle=cfg.t_settle), actuator_limits(values, N), blend_in_time(values))
    values = ", ".join(f"{c.name} {c.value:.4g} (threshold {c.threshold:g})" for c in verdict.criteria
                       if c.applies and c.value is not None and c.threshold is not None)
    return verdict.stable, f"{verdict.label}: {values}"


def reference_boundary(run, fmus, lo: float, hi: float, cfg: Settings = Settings()) -> tuple[float, float]:
    """Geometric bisection from a stable ``lo`` to a not stable ``hi`` (both checked) to ``cfg.rtol``."""
    ok_lo, why_lo = stable_at(run, fmus, lo, cfg)
    ok_hi, why_hi = stable_at(run, fmus, hi, cfg)
    if not ok_lo or ok_hi:
        raise SystemExit(f"{run.key}: the starting bracket ({lo:g}, {hi:g}) does not hold the limit "
                         f"({lo:g} s: {why_lo}; {hi:g} s: {why_hi}); widen BRACKETS")
    while hi / lo - 1 > cfg.rtol:
        mid = math.sqrt(lo * hi)
        ok, why = stable_at(run, fmus, mid, cfg)
        print(f"    {run.key:<20} h = {mid:.6g} s: {'stable' if ok else 'not stable'} ({why})", flush=True)
        lo, hi = (mid, hi) if ok else (lo, mid)
    return lo, hi


def main(argv: list[str] | None = None) -> int:
    from cosim.experiments.experiment import build_fmus
    from cosim.experiments.scenarios import ARNN_DIST, ARNN_SERVO, BACKSTEPPING_DIST, PD_DIST, RBFNN_DIST
    from cosim.registry import PLANT
    from cosim.studies.plan import Recording
    from cosim.studies.sweep import default_loops, run_sweep
    from cosim.studies.verdict import Thresholds

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", nargs="+", default=["pd", "backstepping", "arnn"], choices=sorted(BRACKETS))
    ap.add_argument("--fmu-dir", default="build/fmus")
    ap.add_argument("--smoke", action="store_true",
                    help="PD only, 1 s runs, 50 %% brackets: every part in seconds (figures not meaningful)")
    args = ap.parse_args(argv)
    cfg = SMOKE if args.smoke else Settings()
    if args.smoke:
        args.controllers = ["pd"]
    runs = {"pd": PD_DIST, "backstepping": BACKSTEPPING_DIST, "arnn": ARNN_DIST, "rbfnn": RBFNN_DIST,
            "arnn-servo": ARNN_SERVO}
    chosen = {k: runs[k] for k in args.controllers}
    fmus = build_fmus([PLANT.identifier, *[r.controller for r in chosen.values()]], args.fmu_dir)
    print(f"independent bisection: {cfg.t_stop:g} s runs, every step recorded, cosim.studies.verdict.judge "
          f"with t_settle = {cfg.t_settle:g} s, to {cfg.rtol:.1%}")
    reference = {}
    for key, run in chosen.items():
        t0 = time.perf_counter()
        reference[key] = reference_boundary(run, fmus, *BRACKETS[key], cfg)
        print(f"  {key}: limit in [{reference[key][0]:.6g}, {reference[key][1]:.6g}] s "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)
    loops = [lp for lp in default_loops() if lp.key in {r.key for r in chosen.values()}]
    t0 = time.perf_counter()
    if args.smoke:  # the study on the same short runs and wide brackets, one worker
        study = run_sweep(loops, fmus, steps=[4e-3, 2e-3, 1e-3, 5e-4], t_stop=cfg.t_stop, schemes=("gauss-seidel",),
                          recording=Recording(thresholds=Thresholds(t_settle=cfg.t_settle)), rtol=cfg.rtol,
                          boundary_t_stop=cfg.t_stop, density=2, workers=1)
    else:
        study = run_sweep(loops, fmus, schemes=("gauss-seidel",), workers=None)
    print(f"study (Gauss-Seidel): {time.perf_counter() - t0:.0f} s")
    worst = 0.0
    for g in study.groups:
        key = next(k for k, r in chosen.items() if r.key == g.loop)
        lo, hi = reference[key]
        h_star = math.sqrt(lo * hi)
        limit = g.stable_set.guaranteed()
        if limit is None or limit[1] is None:
            print(f"  {key:<13} study guaranteed limit {g.stable_set.guaranteed_text()} s: no bracket to compare")
            worst = math.inf
            continue
        h_study = math.sqrt(limit[0] * limit[1])
        diff = h_study / h_star - 1
        worst = max(worst, abs(diff))
        print(f"  {key:<13} study guaranteed limit in [{limit[0]:.6g}, {limit[1]:.6g}] s, "
              f"reference {h_star:.6g} s: {diff:+.2%}")
    print(f"max relative difference = {worst:.2%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
