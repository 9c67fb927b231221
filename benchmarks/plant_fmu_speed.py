"""Plant FMU speed: cost of one communication step and the time to build the FMU.

Prints, for the paper arm's ``ManipulatorPlant`` FMU at its default ``max_internal_step``
(1e-4 s), the median over batches of the wall time per communication step, in microseconds, for

* ``doStep``: the FMU's ``fmi2DoStep`` alone, called through FMPy's ctypes binding;
* ``set+doStep+get``: what a master pays per step (set tau, doStep, get q and qd),

at h = 1e-5, 1e-4, 1e-3 s (so 1, 1 and 10 internal RK4 steps), and the time to derive the spec
and to build (generate + compile + zip) the FMU.

Run: ``.venv/bin/python benchmarks/plant_fmu_speed.py [--batches 7] [--steps 2000]``
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path


def time_steps(fmu_path: Path, h: float, steps: int, batches: int) -> tuple[float, float]:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu_path))
    unzipdir = extract(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    tau = [vr[f"tau[{i}]"] for i in (1, 2, 3)]
    out = [vr[f"q[{i}]"] for i in (1, 2, 3)] + [vr[f"qd[{i}]"] for i in (1, 2, 3)]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    k = 0
    bare, full = [], []
    for _ in range(batches):
        t0 = time.perf_counter()
        for _ in range(steps):
            fmu.doStep(k * h, h)
            k += 1
        bare.append((time.perf_counter() - t0) / steps)
        t0 = time.perf_counter()
        for _ in range(steps):
            fmu.setReal(tau, [1.0, 0.5, 0.1])
            fmu.doStep(k * h, h)
            fmu.getReal(out)
            k += 1
        full.append((time.perf_counter() - t0) / steps)
    fmu.terminate()
    fmu.freeInstance()
    return statistics.median(bare) * 1e6, statistics.median(full) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=7)
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()

    import plant
    from fmu_src import build_fmu
    from plant.fmu_spec import manipulator_spec

    t0 = time.perf_counter()
    spec = manipulator_spec(plant.paper_arm())
    t_spec = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        fmu = build_fmu(spec, tmp, force=True)
        t_build = time.perf_counter() - t0
        print(f"spec derivation: {t_spec:.2f} s; FMU build (generate + compile + zip): {t_build:.2f} s")
        print(f"{'h (s)':>8}  {'internal steps':>14}  {'doStep (us)':>12}  {'set+doStep+get (us)':>20}")
        for h in (1e-5, 1e-4, 1e-3):
            n_internal = max(1, round(h / spec.default_max_internal_step))
            bare, full = time_steps(fmu, h, args.steps, args.batches)
            print(f"{h:8.0e}  {n_internal:14d}  {bare:12.2f}  {full:20.2f}")


if __name__ == "__main__":
    main()
