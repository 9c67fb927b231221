"""Plant FMU speed: cost of one communication step and the time to build the FMU.

Prints, for the paper arm's ``ManipulatorPlant`` FMU at its default ``max_internal_step``
(1e-4 s), the median over batches of the wall time per communication step, in microseconds, for

* ``doStep``: the FMU's ``fmi2DoStep`` alone, called through FMPy's ctypes binding;
* ``set+doStep+get``: what a master pays per step (set tau, doStep, get q and qd);
* ``C loop``: set + doStep + get from a plain C loop (dlopen of the same binary), the cost of
  the FMU itself without Python's per-call overhead,

at h = 1e-5, 1e-4, 1e-3 s (so 1, 1 and 10 internal RK4 steps), and the time to derive the spec
and to build (generate + compile + zip) the FMU.

Run: ``.venv/bin/python benchmarks/plant_fmu_speed.py [--batches 7] [--steps 2000]``
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

_C_LOOP = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fmi2Functions.h"
static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c,
                   fmi2String m, ...) { (void)e; (void)n; (void)s; (void)c; fprintf(stderr, "%s\n", m); }
int main(int argc, char **argv) {
    void *lib = dlopen(argv[1], RTLD_NOW);
    double h = atof(argv[3]);
    long steps = atol(argv[4]), batches = atol(argv[5]), b, k, kk = 0;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference tau[3], out[6];
    fmi2Real tv[3] = {1.0, 0.5, 0.1}, ov[6];
    int i;
    fmi2InstantiateTYPE *inst_f = (fmi2InstantiateTYPE *)dlsym(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)dlsym(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)dlsym(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_f = (fmi2ExitInitializationModeTYPE *)dlsym(lib, "fmi2ExitInitializationMode");
    fmi2DoStepTYPE *step = (fmi2DoStepTYPE *)dlsym(lib, "fmi2DoStep");
    fmi2SetRealTYPE *set = (fmi2SetRealTYPE *)dlsym(lib, "fmi2SetReal");
    fmi2GetRealTYPE *get = (fmi2GetRealTYPE *)dlsym(lib, "fmi2GetReal");
    fmi2Component c;
    for (i = 0; i < 3; i++) tau[i] = (fmi2ValueReference)atoi(argv[6 + i]);
    for (i = 0; i < 6; i++) out[i] = (fmi2ValueReference)atoi(argv[9 + i]);
    c = inst_f("bench", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
    setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    enter(c);
    exit_f(c);
    for (b = 0; b < batches; b++) {
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (k = 0; k < steps; k++, kk++) {
            set(c, tau, 3, tv);
            if (step(c, kk * h, h, fmi2True) != fmi2OK) return 1;
            get(c, out, 6, ov);
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        printf("%.6f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / 1e3 / steps);
    }
    return 0;
}
"""


def time_c_loop(fmu_path: Path, work: Path, h: float, steps: int, batches: int) -> float:
    """Median microseconds per set + doStep + get from a C loop over the same binary."""
    import zipfile

    from fmpy import read_model_description

    from fmu_src.fmi_headers import headers_dir

    exe = work / "c_loop"
    if not exe.exists():
        (work / "c_loop.c").write_text(_C_LOOP)
        subprocess.run(["gcc", "-O2", "-I", str(headers_dir()), str(work / "c_loop.c"), "-o",
                        str(exe), "-ldl"], check=True)
        with zipfile.ZipFile(fmu_path) as zf:
            zf.extractall(work / "unzipped")
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    refs = [vr[f"tau[{i}]"] for i in (1, 2, 3)] + [vr[f"q[{i}]"] for i in (1, 2, 3)] + \
        [vr[f"qd[{i}]"] for i in (1, 2, 3)]
    so = next((work / "unzipped" / "binaries").glob("*/*.so"))
    out = subprocess.run([str(exe), str(so), md.guid, repr(h), str(steps), str(batches),
                          *map(str, refs)], capture_output=True, text=True, check=True).stdout
    return statistics.median(float(v) for v in out.split())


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
    parser.add_argument("--smoke", action="store_true", help="one batch of 100 steps: every part in seconds (CI)")
    args = parser.parse_args()
    if args.smoke:
        args.batches, args.steps = 1, 100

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
        print(f"{'h (s)':>8}  {'internal steps':>14}  {'doStep (us)':>12}  "
              f"{'set+doStep+get (us)':>20}  {'C loop (us)':>12}")
        for h in (1e-5, 1e-4, 1e-3):
            n_internal = max(1, round(h / spec.default_max_internal_step))
            bare, full = time_steps(fmu, h, args.steps, args.batches)
            c_loop = time_c_loop(fmu, Path(tmp), h, 10 * args.steps, args.batches)
            print(f"{h:8.0e}  {n_internal:14d}  {bare:12.2f}  {full:20.2f}  {c_loop:12.2f}")


if __name__ == "__main__":
    main()
