"""Per-communication-step cost of libcosim and Ecos against the project's master, plant + ARNN.

The same two FMUs, the same closed loop, the same step (Jacobi order in every master, so each
step is one ``fmi2DoStep`` per FMU plus the exchange of 9 values); each master runs ``N``
steps, ``--repeat`` times, and the script prints the median wall time per step and its ratio
to the cheapest.  What is timed:

* ``project master``: :meth:`cosim.master.cosimulation.CoSimulation.run` (``scheme="jacobi"``), recording
  the plant's q, qd every step (its default loop, whatever it is configured to use);
* ``project master, FMI 3.0``: the same on the FMI 3.0 builds of the two FMUs (``fmi3DoStep``,
  the exchange through whole arrays);
* ``libcosim``: ``CosimExecution.step(N)`` in C, no observer;
* ``libcosim + observer``: the same with a time-series observer on 6 variables;
* ``Ecos``: ``EcosSimulation.step(N)`` in C (no Python per step; not ``step_until``, which can
  stop one step short on Ecos's accumulated clock);
* ``doStep only, Python loop``: the two FMUs' ``fmi2DoStep`` called from a Python loop through
  fmpy's ctypes wrappers, no exchange at all (the plant integrates with zero torque, the
  controller with zero inputs): the FMUs' work plus Python's per-call cost.  It is not a floor:
  the project's master steps in C (``cosim.master.fastloop``) and can be cheaper.

Set-up (loading, instantiating, initialising) is excluded where the tool allows it
(libcosim, Ecos: timed from the first step); the master's ``run`` includes its own set-up, which
is a few milliseconds.

    .venv/bin/python benchmarks/interop_overhead.py [--steps 20000] [--repeat 5] [--fmu-dir build/fmus]
    .venv/bin/python benchmarks/interop_overhead.py --smoke   # 500 steps, once: every path, for CI

A tool that is not installed here (libcosim, Ecos) is reported as such and left out.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

H = 1e-5


def _fmus(fmu_dir: Path, fmi_version: int = 2) -> dict[str, Path]:
    import controller.fmu_spec as cs
    import plant
    from fmu_src import build_fmu
    from plant.fmu_spec import manipulator_spec

    out = fmu_dir if fmi_version == 2 else fmu_dir / f"fmi{fmi_version}"
    return {"plant": Path(build_fmu(manipulator_spec(plant.paper_arm()), out, fmi_version=fmi_version)),
            "controller": Path(build_fmu(cs.arnn_spec(), out, fmi_version=fmi_version))}


def _loop() -> list[str]:
    return ([f"plant.{v}[{i}] -> controller.{v}[{i}]" for v in ("q", "qd") for i in (1, 2, 3)]
            + [f"controller.tau[{i}] -> plant.tau[{i}]" for i in (1, 2, 3)])


def time_master(fmus, n: int) -> float:
    from cosim.master.cosimulation import CoSimulation

    record = [f"plant.{v}[{i}]" for v in ("q", "qd") for i in (1, 2, 3)]
    with CoSimulation(fmus, _loop()) as sim:
        t0 = time.perf_counter()
        res = sim.run(h=H, t_stop=n * H, scheme="jacobi", record=record, progress=False)
        wall = time.perf_counter() - t0
    if res.divergence is not None:
        raise SystemExit(f"the master diverged: {res.divergence}")
    return wall


def time_libcosim(fmus, n: int, observe: bool) -> float:
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(round(H * 1e9))
    idx = {name: ex.add_local_slave(CosimLocalSlave(str(p), name)) for name, p in fmus.items()}
    vr = {name: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for name, i in idx.items()}
    for text in _loop():
        a, b = (s.strip() for s in text.split("->"))
        (sa, va), (sb, vb) = a.split(".", 1), b.split(".", 1)
        ex.connect_real_variables(idx[sa], vr[sa][va], idx[sb], vr[sb][vb])
    if observe:
        obs = CosimObserver.create_time_series(buffer_size=n + 2)
        ex.add_observer(obs)
        for v in ("q", "qd"):
            for i in (1, 2, 3):
                obs.start_time_series(idx["plant"], vr["plant"][f"{v}[{i}]"], CosimVariableType.REAL)
    ex.step(1)  # initialisation happens on the first step: keep it out of the timing
    t0 = time.perf_counter()
    ok = ex.step(n - 1)
    wall = time.perf_counter() - t0
    if not ok:
        raise SystemExit(f"libcosim failed: {ex.status()}")
    return wall * n / (n - 1)


def time_ecos(fmus, n: int) -> float:
    from interop_tools import import_ecospy

    ecospy = import_ecospy()
    ecospy.EcosLib.set_log_level("err")
    ss = ecospy.EcosSimulationStructure()
    for name, p in fmus.items():
        ss.add_model(name, str(p))
    for text in _loop():
        a, b = (s.strip() for s in text.split("->"))
        ss.make_real_connection(a.replace(".", "::", 1), b.replace(".", "::", 1))
    sim = ecospy.EcosSimulation(structure=ss, step_size=H)
    try:
        sim.init()
        t0 = time.perf_counter()
        sim.step(n)
        wall = time.perf_counter() - t0
        if abs(sim.get_real("plant::q[1]")) > 10:
            raise SystemExit("Ecos's run left the physical range (diverged?)")
        sim.terminate()
    finally:
        sim.free()
        ss.free()
    return wall


def time_dostep_only(fmus, n: int) -> float:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    slaves = []
    for name, p in fmus.items():
        md = read_model_description(str(p))
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(p)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        slaves.append(s)
    raw = [(s.fmi2DoStep, s.component) for s in slaves]
    t0 = time.perf_counter()
    for k in range(n):
        t = k * H
        for fn, c in raw:
            fn(c, t, H, 1)
    wall = time.perf_counter() - t0
    for s in slaves:
        s.terminate()
        s.freeInstance()
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--fmu-dir", type=Path, default=Path("build") / "fmus")
    ap.add_argument("--smoke", action="store_true", help="500 steps, once (every path, quickly; for CI)")
    args = ap.parse_args()
    if args.smoke:
        args.steps, args.repeat = 500, 1
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "interop"))
    from interop_tools import ToolUnavailable

    fmus = _fmus(args.fmu_dir)
    fmus3 = _fmus(args.fmu_dir, 3)
    runs = {
        "project master (jacobi)": lambda: time_master(fmus, args.steps),
        "project master, FMI 3.0": lambda: time_master(fmus3, args.steps),
        "libcosim": lambda: time_libcosim(fmus, args.steps, observe=False),
        "libcosim + observer": lambda: time_libcosim(fmus, args.steps, observe=True),
        "Ecos": lambda: time_ecos(fmus, args.steps),
        "doStep only, Python loop": lambda: time_dostep_only(fmus, args.steps),
    }
    medians = {}
    for name, fn in runs.items():
        try:
            fn()  # warm-up: page in the FMU binaries, compile caches
        except (ImportError, ToolUnavailable) as exc:  # a tool not installed here
            print(f"{name}: not installed here ({exc}); left out")
            continue
        medians[name] = statistics.median(fn() for _ in range(args.repeat)) / args.steps
    best = min(medians.values())
    print(f"plant + ARNN, h = {H:g} s, {args.steps} steps, median of {args.repeat}")
    print(f"{'master':<26} {'us/step':>9} {'x fastest':>10}")
    for name, per_step in medians.items():
        print(f"{name:<26} {per_step * 1e6:9.2f} {per_step / best:10.2f}")


if __name__ == "__main__":
    main()
