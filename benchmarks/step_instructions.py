"""Instructions per communication step of the paper's closed loops (callgrind), and the wall time
per step of the co-simulation beside the monolithic reference.

Usage::

    python benchmarks/step_instructions.py [--steps 2000] [--wall-steps 20000] [--repeat 3]
                                           [--no-n6] [--fmu-dir DIR] [--smoke]

``--smoke``: the same measurements, short (200 steps under callgrind, 2000 for the wall time,
one repeat, no n = 6 loop): every code path runs and the figures print, for CI.

Instruction counts.  The closed loops of the scenarios (plant FMU ``ManipulatorPlant`` against
a controller FMU, disturbance on, Gauss-Seidel, ``h = 1e-5 s``, the scenario record list and
``record_every = 100``) run on the master's compiled stepping loop (``stepper="fast"``) in one
Python process under ``valgrind --tool=callgrind``, with collection switched on only inside
``ffi_call`` (every call from Python into C: the loop ``fl_advance`` with its exchange, its
``fmi2GetReal``/``fmi2SetReal``/``fmi2DoStep`` calls and everything the FMUs do in them, and the
few FMI calls of a run's set-up) and a profile dump (a callgrind client request, from a
one-line C library compiled on the fly) before and after each run.  Every loop runs twice,
``--steps`` and ``2 * --steps`` communication steps (each one ``fl_advance`` call, since both
are below the master's chunk of 20 000 steps); the difference of the two counts divided by
``--steps`` is the cost per communication step of the whole loop (plant, controller, master),
without the fixed cost of a run.  Loops:

* ``arnn``: the ARNN controller (``ARNNController``, 120 weights), default integrator (RK4);
* ``pd``: the PD controller (stateless);
* ``arnn_euler``: the ARNN loop with ``integrator = 1`` (explicit Euler) in both FMUs;
* ``arnn6`` (unless ``--no-n6``): the ARNN loop for ``n = 6`` (``plant.examples.example_arm(6)``,
  ``controller.fmu_spec.arnn_spec(6)``, 420 weights), reported beside ``arnn`` as a ratio;
* ``arnn_fmi3``, ``pd_fmi3``: the ``arnn`` and ``pd`` loops with the FMI 3.0 FMUs of the same
  models (the compiled loop then calls ``fmi3GetFloat64``, ``fmi3SetFloat64``, ``fmi3DoStep``),
  reported as a ratio to the FMI 2.0 loop.

Wall time.  In this process (no valgrind), the default ARNN loop (``stepper="fast"``) and the
project's monolithic sampled reference (:class:`cosim.master.reference.SampledReference`, CasADi JIT)
of the same run, each timed over ``--wall-steps`` and ``2 * --wall-steps`` steps after a warm-up
run (so the reference's JIT compilation is not counted), alternately ``--repeat`` times; the
per-step time is the median of the differences, and the line printed is their ratio.  The wall
time on a shared machine varies; the ratio of two loops measured side by side varies less.

The last line is::

    arnn = X instr/step, pd = Y instr/step, arnn_euler = Z instr/step
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
H = 1e-5
RECORD_EVERY = 100


def _loops(n6: bool) -> dict[str, dict]:
    loops = {
        "arnn": {"controller": "ARNNController", "n": 3, "integrator": None, "fmi": 2},
        "pd": {"controller": "PDController", "n": 3, "integrator": None, "fmi": 2},
        "arnn_euler": {"controller": "ARNNController", "n": 3, "integrator": 1, "fmi": 2},
        "arnn_fmi3": {"controller": "ARNNController", "n": 3, "integrator": None, "fmi": 3},
        "pd_fmi3": {"controller": "PDController", "n": 3, "integrator": None, "fmi": 3},
    }
    if n6:
        loops["arnn6"] = {"controller": "ARNNController", "n": 6, "integrator": None, "fmi": 2}
    return loops


def _specs(controller: str, n: int):
    from cosim.experiments.experiment import model_spec

    if n == 3:
        return model_spec("ManipulatorPlant"), model_spec(controller)
    from controller import fmu_spec
    from plant.examples import example_arm
    from plant.fmu_spec import manipulator_spec

    if controller != "ARNNController":
        raise ValueError("n != 3 is benchmarked for the ARNN controller only")
    return (manipulator_spec(example_arm(n), model_identifier=f"ManipulatorPlant{n}"),
            fmu_spec.arnn_spec(n))


def build(loops: dict[str, dict], fmu_dir: Path) -> dict[str, dict[str, str]]:
    """FMU paths per loop (built, or reused by spec hash)."""
    from fmu_src import build_fmu

    out = {}
    for key, cfg in loops.items():
        plant, ctrl = _specs(cfg["controller"], cfg["n"])
        version = cfg.get("fmi", 2)
        sub = fmu_dir / f"n{cfg['n']}" / f"fmi{version}"
        out[key] = {"plant": str(build_fmu(plant, sub, fmi_version=version)),
                    "controller": str(build_fmu(ctrl, sub, fmi_version=version))}
    return out


def _simulation(cfg: dict, fmus: dict[str, str]):
    from cosim.master.cosimulation import CoSimulation
    from cosim.experiments.scenarios import disturbance_parameters, loop_connections

    n = cfg["n"]
    params = {"plant": disturbance_parameters(True, n=n), "controller": {}}
    if cfg["integrator"] is not None:
        params["plant"]["integrator"] = int(cfg["integrator"])
        params["controller"]["integrator"] = int(cfg["integrator"])
    return CoSimulation({"plant": fmus["plant"], "controller": fmus["controller"]},
                        loop_connections(n), params, stepper="fast"), n


def _record(sim, n: int) -> list[str]:
    from cosim.experiments.experiment import record_for

    return record_for(sim, n)


#: A function the child calls (through ctypes) between runs: a callgrind client request that
#: dumps the counters, so each run gets a profile of its own.
_DUMP_C = """
#include <valgrind/callgrind.h>
void step_instructions_dump(void) { CALLGRIND_DUMP_STATS; }
"""


def child(plan: dict) -> None:
    """Under callgrind: each loop for ``steps`` then ``2 * steps`` steps, a dump before and after."""
    import ctypes

    marker = ctypes.CDLL(plan["dump_library"]).step_instructions_dump
    steps = plan["steps"]
    for key, cfg in plan["loops"].items():
        sim, n = _simulation(cfg, plan["fmus"][key])
        with sim:
            record = _record(sim, n)
            marker()
            for length in (steps, 2 * steps):
                res = sim.run(h=H, t_stop=length * H, record=record, record_every=RECORD_EVERY,
                              progress=False)
                marker()
                if not res.complete or res.metadata["stepper"] != "fast":
                    raise SystemExit(f"{key}: the run did not complete on the compiled loop")


def _dump_totals(prefix: Path) -> list[int]:
    """Instruction totals of the callgrind dumps ``prefix.1, prefix.2, ...`` in order."""
    files = sorted(prefix.parent.glob(prefix.name + ".*"), key=lambda p: int(p.suffix[1:]))
    totals = []
    for f in files:
        m = re.search(r"^(?:summary|totals):\s+(\d+)", f.read_text(), re.M)
        totals.append(int(m.group(1)) if m else 0)
    return totals


def instructions(loops: dict[str, dict], fmus: dict, steps: int) -> dict[str, float]:
    """Instructions per communication step of each loop (callgrind, differenced)."""
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not installed (apt-get install valgrind)")
    with tempfile.TemporaryDirectory(prefix="step-instructions-") as tmp:
        dump_c, dump_so = Path(tmp) / "dump.c", Path(tmp) / "dump.so"
        dump_c.write_text(_DUMP_C)
        subprocess.run(["gcc", "-O2", "-fPIC", "-shared", str(dump_c), "-o", str(dump_so)], check=True)
        plan_file = Path(tmp) / "plan.json"
        plan_file.write_text(json.dumps({"steps": steps, "loops": loops, "fmus": fmus,
                                         "dump_library": str(dump_so)}))
        prefix = Path(tmp) / "cg.out"
        cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={prefix}",
               "--collect-atstart=no", "--toggle-collect=ffi_call",
               sys.executable, str(Path(__file__).resolve()), "--child", str(plan_file)]
        proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(f"callgrind run failed:\n{proc.stderr[-4000:]}")
        totals = _dump_totals(prefix)
    # per loop: a dump of its setup, of the short run, of the long run; then the one at exit
    if len(totals) < 3 * len(loops):
        raise SystemExit(f"expected {3 * len(loops) + 1} callgrind dumps, found {len(totals)}")
    return {key: (totals[3 * i + 2] - totals[3 * i + 1]) / steps for i, key in enumerate(loops)}


def wall_ratio(fmus: dict[str, str], steps: int, repeat: int) -> tuple[float, float, float]:
    """(co-simulation s/step, reference s/step, ratio) for the default ARNN loop."""
    from cosim.experiments.experiment import reference_for
    from cosim.experiments.scenarios import ARNN_DIST

    sim, n = _simulation({"n": 3, "integrator": None}, fmus)
    ref = reference_for(ARNN_DIST, jit=True)
    cos_t, ref_t = [], []
    with sim:
        record = _record(sim, n)

        def timed(obj, length: int) -> float:
            t0 = time.perf_counter()
            kw = {"progress": False} if obj is sim else {}
            obj.run(h=H, t_stop=length * H, record=record, record_every=RECORD_EVERY, **kw)
            return time.perf_counter() - t0

        timed(sim, steps)
        timed(ref, steps)  # JIT compilation
        for _ in range(repeat):
            cos_t.append((timed(sim, 2 * steps) - timed(sim, steps)) / steps)
            ref_t.append((timed(ref, 2 * steps) - timed(ref, steps)) / steps)
    c, r = statistics.median(cos_t), statistics.median(ref_t)
    return c, r, c / r


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--wall-steps", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-n6", action="store_true", help="skip the n = 6 ARNN loop")
    parser.add_argument("--fmu-dir", type=Path, default=ROOT / "build" / "bench-fmus")
    parser.add_argument("--smoke", action="store_true",
                        help="short: 200 steps, 2000 wall-time steps, one repeat, no n = 6")
    parser.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.smoke:
        args.steps, args.wall_steps, args.repeat, args.no_n6 = 200, 2000, 1, True
    sys.path.insert(0, str(ROOT))
    if args.child is not None:
        child(json.loads(args.child.read_text()))
        return 0
    if 2 * args.steps + 1 > 20000:
        parser.error("--steps must be at most 9999 (one fl_advance call per run)")
    if shutil.which("gcc") is None:
        parser.error("gcc is needed (the FMUs, the compiled loop and the dump library)")
    loops = _loops(not args.no_n6)
    fmus = build(loops, args.fmu_dir)
    c, r, ratio = wall_ratio(fmus["arnn"], args.wall_steps, args.repeat)
    print(f"wall time per step, default ARNN loop: co-simulation {c * 1e6:.3f} us, monolithic "
          f"reference {r * 1e6:.3f} us, ratio {ratio:.2f}")
    per = instructions(loops, fmus, args.steps)
    if "arnn6" in per:
        print(f"n = 6: arnn6 = {per['arnn6']:.0f} instr/step, {per['arnn6'] / per['arnn']:.2f} x n = 3")
    print(f"FMI 3.0: arnn_fmi3 = {per['arnn_fmi3']:.0f} instr/step ({per['arnn_fmi3'] / per['arnn']:.3f} x FMI 2.0), "
          f"pd_fmi3 = {per['pd_fmi3']:.0f} instr/step ({per['pd_fmi3'] / per['pd']:.3f} x FMI 2.0)")
    print(f"arnn = {per['arnn']:.0f} instr/step, pd = {per['pd']:.0f} instr/step, "
          f"arnn_euler = {per['arnn_euler']:.0f} instr/step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
