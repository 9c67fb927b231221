"""Controller FMU cost per communication step (median, microseconds), for n = 3 and n = 6.

Usage::

    python benchmarks/controller_speed.py [--steps 2000] [--repeats 7] [--h 1e-4] [--out DIR]

For each FMU it times blocks of ``--steps`` communication steps, each step being
what a master does: ``fmi2SetReal(q, qd)``, ``fmi2GetReal(tau)``, ``fmi2DoStep(h)``
(one RK4 sub-step with the default ``max_internal_step`` when ``h <= 1 ms``).
It prints the median over ``--repeats`` blocks of the time per step, through
FMPy (Python ctypes calls included) and for ``fmi2DoStep`` alone.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def _specs(n: int):
    from controller import fmu_spec

    specs = [fmu_spec.arnn_spec(n), fmu_spec.rbfnn_spec(n), fmu_spec.pd_spec(n)]
    if n == 3:
        specs.append(fmu_spec.backstepping_spec())
    return specs


def _time_fmu(path: Path, n: int, steps: int, repeats: int, h: float) -> tuple[float, float]:
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    u_refs = [vr[f"q[{i}]"] for i in range(1, n + 1)] + [vr[f"qd[{i}]"] for i in range(1, n + 1)]
    tau_refs = [vr[f"tau[{i}]"] for i in range(1, n + 1)]
    rng = np.random.default_rng(1)
    k = 0
    full, step_only = [], []
    for _ in range(repeats):
        inputs = rng.normal(0.0, 0.05, (steps, 2 * n)).tolist()
        t_step = 0.0
        start = time.perf_counter()
        for row in inputs:
            fmu.setReal(u_refs, row)
            fmu.getReal(tau_refs)
            s = time.perf_counter()
            fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            t_step += time.perf_counter() - s
            k += 1
        full.append((time.perf_counter() - start) / steps)
        step_only.append(t_step / steps)
    fmu.terminate()
    fmu.freeInstance()
    return statistics.median(full) * 1e6, statistics.median(step_only) * 1e6


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--h", type=float, default=1e-4)
    parser.add_argument("--out", type=Path, default=None, help="build folder (default: a temp dir)")
    args = parser.parse_args()

    from fmu_src import build_fmu

    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        print(f"h = {args.h:g} s, {args.repeats} blocks of {args.steps} steps; median per step")
        print(f"{'FMU':<24}{'n':>3}{'states':>8}{'set+get+doStep (us)':>22}{'doStep only (us)':>19}")
        for n in (3, 6):
            for spec in _specs(n):
                result = build_fmu(spec, out / f"n{n}")
                path = Path(result) if result else out / f"n{n}" / f"{spec.model_identifier}.fmu"
                full, step = _time_fmu(path, n, args.steps, args.repeats, args.h)
                print(f"{spec.model_identifier:<24}{n:>3}{len(spec.states):>8}{full:>22.2f}{step:>19.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
