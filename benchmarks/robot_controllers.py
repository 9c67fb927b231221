"""The controllers on 6- and 7-axis arms at 1 kHz: tracking, torque limits, the largest stable step,
and instructions per communication step (callgrind).

Usage::

    python benchmarks/robot_controllers.py [--robots ur5 panda] [--smoke] [--fmu-dir DIR]
                                           [--steps 1000] [--no-bisection] [--no-callgrind]

For each arm, the scenario of :func:`controller.robot_tracking.tracking_scenario` (the reference
inside the joint limits, the servo designs for h = 1 ms with the URDF's effort limits, a 2 kg
payload at the tool at 5 s, no disturbance, 10 s) runs as a co-simulation of FMUs
(:class:`cosim.master.cosimulation.CoSimulation`, Gauss-Seidel, every sample recorded):

1. build times of the plant and controller FMUs (reused from ``--fmu-dir`` when their spec is
   unchanged, then printed as ``cached``);
2. per controller (ARNN servo design, PD and exact-model backstepping re-tuned for 1 ms): its
   verdict (:func:`cosim.studies.verdict.judge`, the project's one meaning of "stable": the run
   completes, every torque sample within the URDF's effort limit, at most 1 % of the samples at
   it, ``max |e_i| <= 0.05 rad`` on every joint and no growing envelope, all after 1 s or the
   end of the ARNN's 1.5 s blend-in), the RMS tracking error of each joint over t >= 2 s, the
   ARNN's ratio to PD per joint, the largest ``|tau_i| / tau_max_i`` over every sample, and the
   largest error after the payload step; and the ARNN with the command filter on (the paper
   arm's choice, ``L2`` then by the PD rule), which the arm design leaves off;
3. the largest stable communication step of the ARNN servo design and of that variant (designed
   for 1 ms, run at larger h, without the payload step, whose 5 s a bisected step would not land
   on): a grid, then geometric bisection to 2 %; stable = the verdict of part 2;
4. instructions per communication step of the ARNN servo loop and of the PD loop (plant +
   controller + master's compiled loop), by callgrind with collection on only inside ``ffi_call``
   (every call from Python into C), each loop run for ``--steps`` and ``2 --steps`` steps and the
   counts differenced, so the fixed cost of a run cancels.

``--smoke`` (for CI) runs every part on a small arm so that it takes seconds once its FMUs are
built: the UR5 with its elbow and wrist locked at 0 (:data:`SMOKE_LOCK`; two joints, the
shoulder's pan and lift, carrying the rest of the arm as one rigid body), 1 s runs without the
payload, the bisection to 50 % on 1 s runs, 100 callgrind steps.  Its figures mean nothing about
the 6- and 7-joint arms.  Building its four FMUs from nothing takes about 50 s on 2 shared cores
(30 s of it the servo ARNN's RK4 step; the 6-joint arm's takes 2.5-3.5 minutes, which is why the
smoke does not use it); they are reused from ``--fmu-dir`` afterwards.  The last line is::

    ur5: arnn_servo = X instr/step, pd = Y instr/step; panda: arnn_servo = Z instr/step, pd = W instr/step

(``ur5_shoulder: ...`` alone with ``--smoke``), after the line ``figures: ...`` of the
``name = value`` pairs the documentation's record keeps (``docs/_data/robot_controllers.json``,
written by ``docs/_ext/figures.py record``): per arm, whether the ARNN and PD are stable (1/0),
the ARNN's largest ``|tau| / tau_max``, the range of its RMS ratio to PD over the joints, the
joints it beats PD on, and the bracket of each largest stable step (ms).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
LABELS = {"ARNNServoController": "ARNN servo", "PDServoController": "PD re-tuned",
          "BacksteppingServoController": "backstepping re-tuned"}
#: Start (s) of what the verdict judges: its default settle time (the servo ARNN's 1.5 s blend-in
#: then moves it later, cosim.studies.verdict).
SETTLE = 1.0
GRID = (1e-3, 2e-3, 4e-3)
RTOL = 0.02
SMOKE_RTOL = 0.5
#: The joints ``--smoke`` locks (rad): the UR5 keeps its shoulder's pan and lift.
SMOKE_LOCK = {"elbow_joint": 0.0, "wrist_1_joint": 0.0, "wrist_2_joint": 0.0, "wrist_3_joint": 0.0}
SMOKE_ARM = "ur5_shoulder"


def scenario(name: str):
    """The robot scenario of the named arm, or of :data:`SMOKE_ARM` (the UR5 with :data:`SMOKE_LOCK`)."""
    import plant
    from controller.robot_tracking import tracking_scenario
    from plant.robots import ROBOTS, urdf_path

    if name == SMOKE_ARM:
        ur5 = ROBOTS["ur5"]
        return tracking_scenario(plant.from_urdf(urdf_path(ur5.name), tool=ur5.tool, lock=SMOKE_LOCK, name=SMOKE_ARM))
    return tracking_scenario(plant.robot(name))


def build(sc, fmu_dir: Path) -> tuple[dict[str, Path], dict[str, str]]:
    """FMU paths by role (``plant`` and the controllers' identifiers) and the build time of each."""
    from fmu_src import build_fmu
    from fmu_src.package import fmu_guid, guid_of_hash, spec_hash

    folder = fmu_dir / sc.chain.name
    paths, times = {}, {}
    for role, spec in sc.specs().items():
        target = folder / f"{spec.model_identifier}.fmu"
        cached = target.is_file() and fmu_guid(target) == guid_of_hash(spec_hash(spec))
        t0 = time.perf_counter()
        paths[role] = Path(build_fmu(spec, folder))
        times[role] = "cached" if cached else f"{time.perf_counter() - t0:.1f} s"
    return paths, times


def simulation(n: int, parameters: dict, fmus: dict[str, Path], controller: str):
    """The plant and ``controller`` of an ``n``-joint arm coupled, with ``parameters`` per instance."""
    from cosim.master.cosimulation import CoSimulation
    from cosim.master.connections import connect_vectors

    connections = (connect_vectors("plant", "controller", ("q", "qd"), n)
                   + connect_vectors("controller", "plant", ("tau",), n))
    return CoSimulation({"plant": fmus["plant"], "controller": fmus[controller]}, connections,
                        parameters, stepper="fast")


def payload_events(sc, on: bool) -> list:
    """The payload step as the master's event (the one place this script names the event class)."""
    from cosim.master.cosimulation import ParameterEvent

    time_, instance, name, value = sc.payload_event
    return [ParameterEvent(time_, instance, name, value)] if on else []


def filtered_variant(sc) -> dict[str, float]:
    """The ARNN design with the command filter on, and L2 then by the PD rule (``controller.servo``)."""
    from controller.parameters import parameter_values

    design = dict(sc.designs["ARNNServoController"])
    design.update(command_filter=1.0, L2=sc.designs["PDServoController"]["L2"])
    return parameter_values("ARNNServoController", sc.n, 5, **design)


def run(sc, fmus, controller: str, h: float, t_stop: float, payload: bool = True, values=None):
    n = sc.n
    record = [f"controller.{b}[{i}]" for b in ("tau", "z1") for i in range(1, n + 1)]
    with simulation(n, sc.parameters(controller), fmus, controller) as sim:
        if values is not None:
            sim.set_parameters({"controller": values})
        res = sim.run(h=h, t_stop=t_stop, record=record, progress=False, events=payload_events(sc, payload))
    res.metadata["controller_key"] = controller
    return res


def verdict_of(sc, res, t_stop: float, values=None):
    """The run's :class:`cosim.studies.verdict.Verdict`: the project's one meaning of "stable", at
    the controller's actuator limits (the URDF's effort limits) and after its reference blend-in,
    judged from :data:`SETTLE` s on (half a shorter run)."""
    from cosim.studies.verdict import Thresholds, actuator_limits, blend_in_time, judge

    values = values if values is not None else sc.controllers[res.metadata["controller_key"]]
    th = Thresholds(t_settle=min(SETTLE, 0.5 * t_stop))
    return judge(res, sc.n, th, actuator_limits(values, sc.n), blend_in_time(values))


def figures(sc, res, t_stop: float, values=None) -> dict:
    """The run's tracking figures (RMS per joint after the transient, peak torque over its limit per
    joint over every sample, the largest error after the payload step) and its verdict."""
    n = sc.n
    t = np.asarray(res.time)
    z1 = np.column_stack([res[f"controller.z1[{i}]"] for i in range(1, n + 1)])
    tau = np.column_stack([res[f"controller.tau[{i}]"] for i in range(1, n + 1)])
    lim = np.asarray(sc.tau_max)
    # the windows of a 10 s run; a run shorter than twice a window's start uses its second half
    window = t >= min(sc.transient, 0.5 * t_stop) - 1e-9
    after = t >= sc.payload_event[0] - 1e-9
    verdict = verdict_of(sc, res, t_stop, values)
    return {
        "verdict": verdict, "stable": verdict.stable,
        "rms": np.sqrt(np.mean(z1[window] ** 2, axis=0)) if window.any() else np.full(n, np.nan),
        "peak": np.max(np.abs(tau), axis=0) / lim,
        "emax_payload": float(np.max(np.abs(z1[after]))) if after.any() else float("nan"),
    }


def vector(v, fmt="{:.2e}") -> str:
    return "(" + ", ".join(fmt.format(x) for x in v) + ")"


def largest_stable(sc, fmus, t_stop: float, values=None, rtol: float = RTOL) -> tuple[dict[float, bool], float, float]:
    """Grid verdicts, then geometric bisection between the last stable and the first unstable step."""
    verdicts: dict[float, bool] = {}

    def stable(h: float) -> bool:
        # the stop time rounded to a whole number of steps (so every h of the bisection is allowed)
        steps = max(1, round(t_stop / h))
        if h not in verdicts:
            res = run(sc, fmus, "ARNNServoController", h, steps * h, payload=False, values=values)
            verdicts[h] = verdict_of(sc, res, steps * h, values).stable
        return verdicts[h]

    grid = list(GRID)
    for h in grid:
        stable(h)
    while all(verdicts.values()):
        grid.append(grid[-1] * 2.0)
        stable(grid[-1])
    lo = max([h for h in verdicts if verdicts[h]], default=None)
    if lo is None:
        return verdicts, 0.0, min(verdicts)
    hi = min(h for h in verdicts if not verdicts[h] and h > lo)
    while hi / lo > 1 + rtol:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return verdicts, lo, hi


# ---------------------------------------------------------------- instructions (callgrind)

_DUMP_C = """
#include <valgrind/callgrind.h>
void robot_controllers_dump(void) { CALLGRIND_DUMP_STATS; }
"""


def child(plan: dict) -> None:
    """Under callgrind: each loop for ``steps`` then ``2 steps`` steps, a dump before and after each.

    The plan carries each loop's joint count, step and parameter values, so nothing is derived
    here: under callgrind the scenario's design would take minutes."""
    import ctypes

    marker = ctypes.CDLL(plan["dump_library"]).robot_controllers_dump
    steps = plan["steps"]
    for loop in plan["loops"]:
        n, h = loop["n"], loop["h"]
        fmus = {k: Path(v) for k, v in loop["fmus"].items()}
        with simulation(n, loop["parameters"], fmus, loop["controller"]) as sim:
            record = [f"controller.tau[{i}]" for i in range(1, n + 1)]
            marker()
            for length in (steps, 2 * steps):
                res = sim.run(h=h, t_stop=length * h, record=record, record_every=100, progress=False)
                marker()
                if not res.complete or res.metadata["stepper"] != "fast":
                    raise SystemExit(f"{loop['robot']} {loop['controller']}: the run did not complete on the "
                                     "compiled stepper")


def _dump_totals(prefix: Path) -> list[int]:
    files = sorted(prefix.parent.glob(prefix.name + ".*"), key=lambda p: int(p.suffix[1:]))
    totals = []
    for f in files:
        m = re.search(r"^(?:summary|totals):\s+(\d+)", f.read_text(), re.M)
        totals.append(int(m.group(1)) if m else 0)
    return totals


def instructions(loops: list[dict], steps: int) -> list[float]:
    """Instructions per communication step of each loop (differenced callgrind counts)."""
    with tempfile.TemporaryDirectory(prefix="robot-controllers-") as tmp:
        dump_c, dump_so = Path(tmp) / "dump.c", Path(tmp) / "dump.so"
        dump_c.write_text(_DUMP_C)
        subprocess.run(["gcc", "-O2", "-fPIC", "-shared", str(dump_c), "-o", str(dump_so)], check=True)
        plan_file = Path(tmp) / "plan.json"
        plan_file.write_text(json.dumps({"steps": steps, "loops": loops, "dump_library": str(dump_so)}))
        prefix = Path(tmp) / "cg.out"
        cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={prefix}", "--collect-atstart=no",
               "--toggle-collect=ffi_call", sys.executable, str(Path(__file__).resolve()), "--child", str(plan_file)]
        proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(f"callgrind run failed:\n{proc.stderr[-4000:]}")
        totals = _dump_totals(prefix)
    if len(totals) < 3 * len(loops):
        raise SystemExit(f"expected {3 * len(loops) + 1} callgrind dumps, found {len(totals)}")
    return [(totals[3 * i + 2] - totals[3 * i + 1]) / steps for i in range(len(loops))]


# ---------------------------------------------------------------- main

def study(name: str, fmu_dir: Path, smoke: bool, bisection: bool) -> tuple[object, dict[str, str], dict]:
    """Parts 1-3 of the module docstring for one arm; its FMUs and its ``figures:`` pairs."""
    t0 = time.perf_counter()
    sc = scenario(name)
    print(f"\n{name}: {sc.n} joints, tau_max = {vector(sc.tau_max, '{:g}')} N.m, design {time.perf_counter() - t0:.1f} s")
    print(f"  reference: offset {vector(sc.trajectory['traj_offset'], '{:.3f}')} rad, amplitude "
          f"{vector(sc.trajectory['traj_amplitude'], '{:.3f}')} rad, omega {vector(sc.trajectory['traj_omega'], '{:.3f}')} rad/s")
    arnn = sc.designs["ARNNServoController"]
    print(f"  ARNN design: L2 = {vector(arnn['L2'], '{:.3g}')}, k_joint = {vector(arnn['k_joint'], '{:.3g}')}, "
          f"k_M, k_C, k_G, k_F = {arnn['k_M']:.4g}, {arnn['k_C']:.4g}, {arnn['k_G']:.4g}, {arnn['k_F']:.4g}")
    fmus, times = build(sc, fmu_dir)
    print("  FMU builds: " + ", ".join(f"{role} {t}" for role, t in times.items()))
    t_stop = 1.0 if smoke else sc.t_stop
    payload = not smoke
    print(f"  closed loop, h = {sc.h:g} s, {t_stop:g} s" + (f", +{sc.payload_event[3]:g} kg at the tool at "
                                                         f"{sc.payload_event[0]:g} s" if payload else "")
          + f"; RMS z1 over t >= {min(sc.transient, 0.5 * t_stop):g} s (rad); verdict (cosim.studies.verdict):")
    results = {}
    for c in ("ARNNServoController", "PDServoController", "BacksteppingServoController"):
        t0 = time.perf_counter()
        f = results[c] = figures(sc, run(sc, fmus, c, sc.h, t_stop, payload), t_stop)
        print(f"    {LABELS[c]:<22} {describe(f['verdict'])}, wall {time.perf_counter() - t0:.2f} s; RMS {vector(f['rms'])}; "
              f"peak |tau|/tau_max {vector(f['peak'], '{:.2f}')}"
              + (f"; max |z1| after the payload {f['emax_payload']:.2e}" if payload else ""))
    ratio = results["ARNNServoController"]["rms"] / results["PDServoController"]["rms"]
    print(f"    ARNN / PD RMS per joint: {vector(ratio, '{:.2f}')} ({int(np.sum(ratio < 1))} of {sc.n} joints better)")
    variant = filtered_variant(sc)
    f = figures(sc, run(sc, fmus, "ARNNServoController", sc.h, t_stop, payload, variant), t_stop, variant)
    print(f"    ARNN, command filter on (L2 by the PD rule): {describe(f['verdict'])}; RMS {vector(f['rms'])}; ARNN / PD "
          f"{vector(f['rms'] / results['PDServoController']['rms'], '{:.2f}')}")
    arnn_f = results["ARNNServoController"]
    found = {f"{name}_arnn_stable": int(arnn_f["stable"]), f"{name}_pd_stable": int(results["PDServoController"]["stable"]),
             f"{name}_arnn_peak_torque": f"{np.max(arnn_f['peak']):.2f}",
             f"{name}_ratio_min": f"{np.min(ratio):.2f}", f"{name}_ratio_max": f"{np.max(ratio):.2f}",
             f"{name}_joints_better": int(np.sum(ratio < 1)), f"{name}_joints": sc.n}
    if bisection:
        for label, key, values in (("the ARNN servo design", "arnn", None), ("with the command filter on", "filtered", variant)):
            verdicts, lo, hi = largest_stable(sc, fmus, t_stop, values, SMOKE_RTOL if smoke else RTOL)
            grid = ", ".join(f"{h * 1e3:g} ms {'stable' if verdicts[h] else 'not'}" for h in sorted(verdicts) if h in GRID)
            print(f"  largest stable step, {label} (designed for {sc.h * 1e3:g} ms, no payload): "
                  f"{lo * 1e3:.3g}-{hi * 1e3:.3g} ms ({grid}; {len(verdicts)} runs of {t_stop:g} s)")
            found[f"{name}_{key}_h_stable_ms"], found[f"{name}_{key}_h_unstable_ms"] = f"{lo * 1e3:.3g}", f"{hi * 1e3:.3g}"
    return sc, {k: str(v) for k, v in fmus.items()}, found


def describe(verdict) -> str:
    """The verdict's label, its largest error after the settle time and its time at a limit."""
    c = verdict.columns()
    if verdict.label == "diverged":
        return f"diverged at t = {c['t_diverged']:g} s"
    sat = "" if c["time_at_limit"] is None else f", at a limit {100 * c['time_at_limit']:.2g} % of the time"
    return (f"{verdict.label} (max |e| after {verdict.t_settle:g} s {c['error_after']:.2e} rad{sat}"
            + (f"; also {', '.join(verdict.failed[1:])}" if len(verdict.failed) > 1 else "") + ")")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["ur5", "panda"])
    parser.add_argument("--smoke", action="store_true",
                        help="every part on the UR5's shoulder (2 joints), 1 s runs: seconds once built (for CI)")
    parser.add_argument("--fmu-dir", type=Path, default=ROOT / "build" / "bench-fmus" / "robots")
    parser.add_argument("--steps", type=int, default=1000, help="callgrind: communication steps per run")
    parser.add_argument("--no-bisection", action="store_true")
    parser.add_argument("--no-callgrind", action="store_true")
    parser.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    if args.child is not None:
        child(json.loads(args.child.read_text()))
        return 0
    if shutil.which("gcc") is None:
        parser.error("gcc is needed (the FMUs, the compiled loop)")
    robots = [SMOKE_ARM] if args.smoke else args.robots
    steps = 100 if args.smoke else args.steps
    if 2 * steps + 1 > 20000:
        parser.error("--steps must be at most 9999 (one call of the compiled loop per run)")
    studies = {name: study(name, args.fmu_dir, args.smoke, not args.no_bisection) for name in robots}
    print("\nfigures: " + ", ".join(f"{k} = {v}" for _, _, found in studies.values() for k, v in found.items()))
    if args.no_callgrind:
        return 0
    if shutil.which("valgrind") is None:
        print("instructions: valgrind is not installed (apt-get install valgrind)")
        return 0
    loops = [{"robot": name, "controller": c, "fmus": fmus, "n": sc.n, "h": sc.h, "parameters": sc.parameters(c)}
             for name, (sc, fmus, _) in studies.items() for c in ("ARNNServoController", "PDServoController")]
    per = instructions(loops, steps)
    parts = []
    for i, name in enumerate(robots):
        arnn, pd = per[2 * i], per[2 * i + 1]
        parts.append(f"{name}: arnn_servo = {arnn:.0f} instr/step, pd = {pd:.0f} instr/step")
    print("\ninstructions per communication step (callgrind; plant + controller + master):")
    print("; ".join(parts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
