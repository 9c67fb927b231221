"""The ARNN at a servo rate: what limits the sampled loop, and the servo design that removes it.

Every run is the monolithic sampled reference (cosim.master.reference.SampledReference:
the FMUs' own CasADi functions, zero-order hold, Gauss-Seidel exchange, the
runtime's RK4 stepping), 10 s, the paper's trajectory and initial state, the
disturbance tau_d = 2 sin(t) on every joint.  Printed:

1. the servo design (controller.servo.servo_parameters) at h = 1 ms;
2. what limits the paper's law at h = 1 ms: the design with one technique (or
   one design rule) taken back at a time;
3. at h = 1 ms: the variant, the re-tuned PD and exact-model backstepping
   (same h and limits), against the paper's law at h = 1e-5 s: RMS tracking
   error over 5-10 s per joint, peak |tau_i| / tau_max_i over every sample;
4. the largest stable communication step (bisection to 2 %) of the variant
   (designed for 1 ms), the re-tuned baselines and the paper's law;
5. the same (no target) for the rod arm, plant.paper_arm(link_model="rod").

Every "stable" is the project's one verdict, cosim.studies.verdict.judge with its
default thresholds (after t_settle = 1 s, or after its blend-in, 1.5 s, for the
servo ARNN whose reference is blended in: the torque within the actuator limits
and at them at most 1 % of the steps, or within 1e3 N m for the unsaturated
paper's law; |e_i| <= 0.05 rad over the whole rest of the run; no growing
envelope), on every step recorded (every 10th for the paper's law at 1e-5 s,
whose torque criterion then reads those rows).  Beside it: the start-up of each
run (cosim.studies.startup.startup_metrics: steps at a limit after 0.2 s, sign
changes between the limits).

The servo designs run in the servo variants (``ARNNServoController``, ``PDServoController``,
``BacksteppingServoController`` of :mod:`cosim.registry`: the same laws with the techniques compiled
in); the paper's law runs in ``ARNNController``.

    .venv/bin/python benchmarks/servo_study.py [--arms tip rod] [--skip-paper-limit]
    .venv/bin/python benchmarks/servo_study.py --smoke    # every part, 0.6 s runs, tip arm (CI)

``--smoke`` shortens every run to 0.6 s (the verdict's t_settle and the RMS window start at
0.3 s) and bisects to 50 %: it checks that every part runs, its figures mean nothing about the
10 s study.
"""

from __future__ import annotations

import argparse
import functools
import math
import time
from dataclasses import dataclass

import numpy as np

import plant
from controller.fmu_spec import backstepping_spec, controller_spec
from controller.parameters import ParameterSet
from controller.servo import servo_parameters
from cosim.experiments.scenarios import loop_connections, record_names
from cosim.master.reference import SampledReference
from cosim.studies.startup import startup_metrics
from cosim.studies.verdict import Thresholds, actuator_limits, blend_in_time, judge
from plant.fmu_spec import manipulator_spec

T_STOP = 10.0
WINDOW = 5.0           # RMS over t >= 5 s
T_SETTLE = 1.0         # s: the verdict's t_settle (its default)
STARTUP_AFTER = 0.2    # s: steps at a limit counted from here (startup_metrics)
H_DESIGN = 1e-3
H_PAPER = 1e-5
GRID = (5e-4, 1e-3, 2e-3)
RTOL = 0.02
#: The servo variant of each design, and how the tables name it.
SERVO = {"ARNNController": "ARNNServoController", "PDController": "PDServoController",
         "BacksteppingController": "BacksteppingServoController"}
NAMES = {"ARNNController": "ARNN servo", "PDController": "PD re-tuned",
         "BacksteppingController": "backstepping re-tuned"}


@dataclass(frozen=True)
class Settings:
    """How long each run is, where the verdict and the RMS window start, how fine the bisection is."""

    t_stop: float = T_STOP
    window: float = WINDOW
    t_settle: float = T_SETTLE
    rtol: float = RTOL


SMOKE = Settings(t_stop=0.6, window=0.3, t_settle=0.3, rtol=0.5)


@functools.lru_cache(maxsize=None)
def arm_model(link: str):
    return plant.paper_arm(link_model=link)


@functools.lru_cache(maxsize=None)
def specs(controller: str, link: str):
    """The plant of the ``link`` arm and the controller FMU ``controller`` (a model identifier)."""
    arm = arm_model(link)
    if controller.startswith("Backstepping"):  # its exact model is the arm's
        ctrl = backstepping_spec(arm, servo=controller.endswith("ServoController"))
    else:
        ctrl = controller_spec(controller)
    return {"plant": manipulator_spec(arm), "controller": ctrl}


def run(controller: str, changes: dict, h: float, link: str = "tip", cfg: Settings = Settings()):
    """One closed loop of ``cfg.t_stop`` (rounded to a multiple of h): the result, its wall time,
    the loop's actuator limits (:func:`cosim.studies.verdict.actuator_limits`, ``None`` unsaturated)
    and its reference blend-in time (:func:`cosim.studies.verdict.blend_in_time`, 0 without)."""
    sp = specs(controller, link)
    have = {f"{i}.{v.name}" for i, s in sp.items() for v in (*s.outputs, *s.states, *s.inputs)}
    record = [r for r in record_names(3) if r in have]
    m = 5 if controller.startswith("ARNN") else 1
    values = ParameterSet.default(controller, 3, m).replace(**changes).flat()
    n = max(1, round(cfg.t_stop / h))
    ref = SampledReference(sp, loop_connections(), {"controller": values}, jit=n > 50_000,
                           chunk=min(2000, n))
    t0 = time.perf_counter()
    res = ref.run(h=h, t_stop=n * h, record=record, record_every=max(1, round(1e-4 / h)), bound=1e6)
    return res, time.perf_counter() - t0, actuator_limits(values, 3), blend_in_time(values)


def figures(res, limits, arm_limits, cfg: Settings = Settings(), blend: float = 0.0) -> dict:
    """The verdict (:func:`~cosim.studies.verdict.judge`), RMS of ``e_i`` over ``t >= cfg.window``,
    peak ``|tau_i|`` / the arm's limit, and the start-up (steps at a limit after 0.2 s, sign
    changes between the limits; against the arm's limits for an unsaturated loop)."""
    verdict = judge(res, 3, Thresholds(t_settle=cfg.t_settle), limits, blend)
    t = res.time
    win = t >= cfg.window - 1e-12
    out = {"verdict": verdict, "stable": verdict.stable, "rms": [], "peak": [], "at_limit": [], "switches": []}
    start = startup_metrics(res, limits or arm_limits, t_after=min(STARTUP_AFTER, cfg.t_settle),
                            window=(cfg.window, cfg.t_stop))
    for i, (lim, m) in enumerate(zip(arm_limits, start), start=1):
        if res.diverged or not win.any():
            out["rms"].append(math.nan)
        else:
            out["rms"].append(m.rms_error)
        out["peak"].append(m.peak_torque / lim)
        out["at_limit"].append(m.at_limit_after)
        out["switches"].append(m.sign_changes)
    return out


def fmt(v, spec=".3e"):
    return "nan" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def line(label, f, wall=None):
    v = f["verdict"]
    status = v.label if v.t_diverged is None else f"{v.label} t={v.t_diverged:.3g}s"
    rms = " ".join(fmt(x) for x in f["rms"])
    peak = " ".join(fmt(x, ".2f") for x in f["peak"])
    sat = " ".join(str(x) for x in f["at_limit"])
    sw = " ".join(str(x) for x in f["switches"])
    w = f" {wall:6.1f}" if wall is not None else ""
    print(f"  {label:<44} {status:<24} rms {rms} | peak/limit {peak} | at limit t>={STARTUP_AFTER:g}s {sat} "
          f"| +-limit switches {sw}{w}", flush=True)


def largest_stable(controller, changes, link, arm_limits, cfg: Settings, grid=GRID, known=None):
    """Grid verdicts, then geometric bisection between the last stable and first non-stable step
    (one boundary assumed: the study's stable set, :mod:`cosim.studies.stable_set`, does not)."""
    def stable(h):
        res, _, limits, blend = run(controller, changes, h, link, cfg)
        return figures(res, limits, arm_limits, cfg, blend)["stable"]

    verdicts = dict(known or {})
    for h in grid:
        if h not in verdicts:
            verdicts[h] = stable(h)
    hs = sorted(verdicts)
    bad = [h for h in hs if not verdicts[h]]
    if not bad:  # extend upwards until a step is not stable (at most a tenth of the run)
        h = hs[-1]
        while verdicts[h] and 2.0 * h <= min(0.1, cfg.t_stop / 10):
            h *= 2.0
            verdicts[h] = stable(h)
        hs = sorted(verdicts)
        bad = [h for h in hs if not verdicts[h]]
        if not bad:
            return verdicts, hs[-1], None
    hi = bad[0]
    below = [h for h in hs if h < hi and verdicts[h]]
    if not below:
        return verdicts, None, hi
    lo = below[-1]
    while hi / lo - 1 > cfg.rtol:
        mid = math.sqrt(lo * hi)
        ok = stable(mid)
        verdicts[mid] = ok
        lo, hi = (mid, hi) if ok else (lo, mid)
    return verdicts, lo, hi


def ablation(arm_limits, link, cfg: Settings):
    """The design with one piece taken back: which limit each technique removes (h = 1 ms).

    The paper's law runs in ``ARNNController``; everything with a technique on runs in
    ``ARNNServoController`` (whose defaults, every technique off, are the paper's law).
    """
    d = servo_parameters(H_DESIGN, arm=arm_model(link))
    paper = ParameterSet.default("ARNNController")
    rates = {k: float(paper[k][0]) for k in ("k_M", "k_C", "k_G", "k_F", "eta_M", "eta_C", "eta_G", "eta_F")}
    servo = SERVO["ARNNController"]
    cases = [
        ("paper's law", "ARNNController", {}),
        ("paper's law + saturation", servo, {"saturation": 1.0}),
        ("design", servo, d),
        ("design, no start-up blend-in", servo, {**d, "blend_time": 0.0}),
        ("design, no command filter", servo, {**d, "command_filter": 0.0}),
        ("design, paper's L2 = 60", servo, {**d, "L2": 60.0}),
        ("design, paper's k_M = 15", servo, {**d, "k_M": 15.0}),
        ("design, k_M x 10", servo, {**d, "k_M": 10 * d["k_M"]}),
        ("design, k_M x 10, no command filter", servo, {**d, "k_M": 10 * d["k_M"], "command_filter": 0.0}),
        ("design, paper's rates and e-modification", servo, {**d, **rates}),
        ("design, e-modification eta = 0.5 kept", servo,
         {**d, **{k: 0.5 for k in ("eta_M", "eta_C", "eta_G", "eta_F")}}),
        ("design, no projection", servo, {**d, "projection": 0.0}),
        ("design, no boundary layer", servo, {**d, "boundary_layer": 0.0}),
        ("design, no saturation", servo, {**d, "saturation": 0.0}),
    ]
    print(f"\n2. What limits the sampled loop at h = {H_DESIGN:g} s ({link} arm): the design with one piece "
          "taken back")
    for label, controller, ch in cases:
        res, wall, limits, blend = run(controller, ch, H_DESIGN, link, cfg)
        line(label, figures(res, limits, arm_limits, cfg, blend), wall)


def study(link: str, paper_limit: bool, cfg: Settings = Settings()) -> None:
    arm = arm_model(link)
    arm_limits = arm.manipulator.tau_max
    print(f"\n=== {arm.manipulator.name}, torque limits {arm_limits} N m, {cfg.t_stop:g} s runs, verdict "
          f"after t_settle = {cfg.t_settle:g} s ===")
    designs = {c: servo_parameters(H_DESIGN, arm=arm, controller=c) for c in NAMES}
    print(f"\n1. Servo design at h = {H_DESIGN:g} s (controller.servo.servo_parameters):")
    for c, d in designs.items():
        shown = {k: (round(v, 4) if isinstance(v, float) else v) for k, v in d.items()}
        print(f"  {NAMES[c]} ({SERVO[c]}): {shown}")
    ablation(arm_limits, link, cfg)

    print(f"\n3. At h = {H_DESIGN:g} s against the paper's law at h = {H_PAPER:g} s "
          f"(RMS of e_i over t >= {cfg.window:g} s, rad; columns: joints 1 2 3)")
    res, wall, limits, blend = run("ARNNController", {}, H_PAPER, link, cfg)
    ref = figures(res, limits, arm_limits, cfg, blend)
    line(f"paper's law, h = {H_PAPER:g} s", ref, wall)
    late = res.time >= cfg.t_settle
    print(f"    paper's law peak |tau_i| after {cfg.t_settle:g} s: "
          + " ".join(f"{np.max(np.abs(res[f'controller.tau[{i}]'][late])):.1f}" for i in (1, 2, 3)) + " N m")
    rows = {}
    for c, d in designs.items():
        res, wall, limits, blend = run(SERVO[c], d, H_DESIGN, link, cfg)
        rows[c] = figures(res, limits, arm_limits, cfg, blend)
        line(f"{NAMES[c]}, h = {H_DESIGN:g} s", rows[c], wall)
    v, pd = rows["ARNNController"], rows["PDController"]
    figs = {"servo_verdict": v["verdict"].label,
            **{f"servo_at_limit_after_0_2_j{j}": str(x) for j, x in enumerate(v["at_limit"], start=1)},
            **{f"servo_switches_j{j}": str(x) for j, x in enumerate(v["switches"], start=1)},
            **{f"servo_over_paper_{j + 1}": fmt(a / b, ".2f") for j, (a, b) in enumerate(zip(v["rms"], ref["rms"]))},
            **{f"servo_over_pd_{j + 1}": fmt(a / b, ".2f") for j, (a, b) in enumerate(zip(v["rms"], pd["rms"]))}}
    print("    ARNN servo / paper's law (target <= 2): "
          + " ".join(fmt(a / b, ".2f") for a, b in zip(v["rms"], ref["rms"])))
    print("    ARNN servo / PD re-tuned (target < 1):   "
          + " ".join(fmt(a / b, ".2f") for a, b in zip(v["rms"], pd["rms"])))
    print("    ARNN servo / backstepping re-tuned:       "
          + " ".join(fmt(a / b, ".2f") for a, b in zip(v["rms"], rows["BacksteppingController"]["rms"])))

    print(f"\n4. Largest stable communication step (Gauss-Seidel, {cfg.t_stop:g} s, bisection to "
          f"{cfg.rtol:.0%}; designs for h = {H_DESIGN:g} s)")
    variant_lo = None
    for c, d in designs.items():
        verdicts, lo, hi = largest_stable(SERVO[c], d, link, arm_limits, cfg)
        if c == "ARNNController":
            variant_lo = lo
        grid = ", ".join(f"{h * 1e3:g} ms {'stable' if verdicts[h] else 'not'}" for h in GRID)
        print(f"  {NAMES[c]:<24} {grid}; limit in [{fmt(lo, '.4g')}, {fmt(hi, '.4g')}] s", flush=True)
        key = c.replace("Controller", "").lower()
        figs[f"{key}_limit_lo_ms"] = fmt(lo * 1e3 if lo else None, ".4g")
        figs[f"{key}_limit_hi_ms"] = fmt(hi * 1e3 if hi else None, ".4g")
    d = designs["ARNNController"]
    for label, ch in (("ARNN servo, no cmd filter", {**d, "command_filter": 0.0}),
                      ("ARNN servo, eta = 0.5", {**d, **{k: 0.5 for k in ("eta_M", "eta_C", "eta_G", "eta_F")}})):
        verdicts, lo, hi = largest_stable(SERVO["ARNNController"], ch, link, arm_limits, cfg)
        grid = ", ".join(f"{h * 1e3:g} ms {'stable' if verdicts[h] else 'not'}" for h in GRID)
        print(f"  {label:<24} {grid}; limit in [{fmt(lo, '.4g')}, {fmt(hi, '.4g')}] s", flush=True)
    if paper_limit:
        _, lo, hi = largest_stable("ARNNController", {}, link, arm_limits, cfg, grid=(2.5e-5, 4e-5),
                                   known={H_PAPER: ref["stable"]})
        ratio = variant_lo / lo if variant_lo and lo else None
        print(f"  {'paper law':<24} limit in [{fmt(lo, '.4g')}, {fmt(hi, '.4g')}] s "
              f"(ARNN servo / paper law: {fmt(ratio, '.0f')}x)", flush=True)
        figs["paper_limit_lo_us"] = fmt(lo * 1e6 if lo else None, ".3g")
        figs["paper_limit_hi_us"] = fmt(hi * 1e6 if hi else None, ".3g")
        figs["servo_over_paper_limit"] = fmt(ratio, ".0f")
    print("figures: " + ", ".join(f"{link}_{k} = {val}" for k, val in figs.items() if val != "nan"), flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", nargs="*", default=["tip", "rod"], choices=["tip", "rod"])
    ap.add_argument("--skip-paper-limit", action="store_true",
                    help="do not bisect the paper law's limit (about 36 us; several minutes)")
    ap.add_argument("--smoke", action="store_true",
                    help="0.6 s runs, tip arm, bisection to 50 %%, no paper-law limit: every part in "
                         "minutes (the figures mean nothing about the 10 s study)")
    args = ap.parse_args(argv)
    if args.smoke:
        study("tip", paper_limit=False, cfg=SMOKE)
        return 0
    for link in args.arms:
        study(link, paper_limit=not args.skip_paper_limit)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
