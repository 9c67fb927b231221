"""Controller FMU cost per communication step (median, microseconds), for n = 3 and n = 6.

Usage::

    python benchmarks/controller_speed.py [--steps 2000] [--repeats 7] [--h 1e-4] [--out DIR]
    python benchmarks/controller_speed.py --smoke    # n = 3 only, 200 steps, one block (CI)

For each FMU it times blocks of ``--steps`` communication steps, each step being
what a master does: ``fmi2SetReal(q, qd)``, ``fmi2GetReal(tau)``, ``fmi2DoStep(h)``
(one RK4 sub-step with the default ``max_internal_step`` when ``h <= 1 ms``).
It prints the median over ``--repeats`` blocks of the time per step, through
FMPy (Python ctypes calls included), for ``fmi2DoStep`` alone through FMPy, and
for the same three calls from a plain C loop over the same binary (``dlopen``,
blocks of ``10 * --steps`` steps): the cost of the generated code itself.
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

    # the RBFNN lattice has n m^n weights: 5 levels for n = 3 (375), 3 for n = 6 (4374)
    specs = [fmu_spec.arnn_spec(n), fmu_spec.rbfnn_spec(n, m=5 if n <= 3 else 3), fmu_spec.pd_spec(n)]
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


# A plain C master loop over the same binary: dlopen the FMU's .so and call set / get / doStep,
# so the per-step cost without Python's ctypes calls is visible next to the FMPy figure.
_C_LOOP = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
typedef void *C;
typedef struct { void (*logger)(void *, const char *, int, const char *, const char *, ...);
                 void *(*alloc)(size_t, size_t); void (*free)(void *);
                 void *step_finished; void *env; } Callbacks;
static void logger(void *e, const char *i, int s, const char *c, const char *m, ...)
{ (void)e; (void)i; (void)c; if (s > 1) fprintf(stderr, "%s\n", m); }
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t);
                          return t.tv_sec + 1e-9 * t.tv_nsec; }
static int cmp(const void *a, const void *b)
{ double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }
int main(int argc, char **argv)
{
    /* argv: so guid resource_uri n steps repeats h vr_u[2n]... vr_tau[n]... */
    void *so = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!so) { fprintf(stderr, "%s\n", dlerror()); return 1; }
    typedef C (*Inst)(const char *, int, const char *, const char *, const Callbacks *, int, int);
    typedef int (*Setup)(C, int, double, double, int, double);
    typedef int (*Mode)(C);
    typedef int (*SetR)(C, const unsigned *, size_t, const double *);
    typedef int (*GetR)(C, const unsigned *, size_t, double *);
    typedef int (*Step)(C, double, double, int);
    typedef void (*Free)(C);
#define SYM(T, name) T name = (T)dlsym(so, #name)
    SYM(Inst, fmi2Instantiate);
    SYM(Setup, fmi2SetupExperiment);
    SYM(Mode, fmi2EnterInitializationMode);
    SYM(Mode, fmi2ExitInitializationMode);
    SYM(SetR, fmi2SetReal);
    SYM(GetR, fmi2GetReal);
    SYM(Step, fmi2DoStep);
    SYM(Free, fmi2FreeInstance);
    int n = atoi(argv[4]), steps = atoi(argv[5]), repeats = atoi(argv[6]), r, k, i;
    double h = atof(argv[7]);
    unsigned *vu = malloc(3 * n * sizeof *vu);
    double *u = malloc(2 * n * sizeof *u), *tau = malloc(n * sizeof *tau);
    double *per = malloc(repeats * sizeof *per);
    for (i = 0; i < 3 * n; i++) vu[i] = (unsigned)atoi(argv[8 + i]);
    Callbacks cb = { logger, calloc, free, NULL, NULL };
    C c = fmi2Instantiate("bench", 1, argv[2], argv[3], &cb, 0, 0);
    if (!c || fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) || fmi2EnterInitializationMode(c)
        || fmi2ExitInitializationMode(c)) { fprintf(stderr, "initialisation failed\n"); return 1; }
    srand(1);
    long long step = 0;
    for (r = 0; r < repeats; r++) {
        double t0 = now();
        for (k = 0; k < steps; k++, step++) {
            for (i = 0; i < 2 * n; i++) u[i] = 0.05 * ((double)rand() / RAND_MAX - 0.5);
            if (fmi2SetReal(c, vu, 2 * n, u) || fmi2GetReal(c, vu + 2 * n, n, tau)
                || fmi2DoStep(c, step * h, h, 1)) { fprintf(stderr, "step failed\n"); return 1; }
        }
        per[r] = (now() - t0) / steps;
    }
    qsort(per, repeats, sizeof *per, cmp);
    printf("%.6f\n", per[repeats / 2] * 1e6);
    fmi2FreeInstance(c);
    free(vu); free(u); free(tau); free(per);
    dlclose(so);
    return 0;
}
"""


def _c_loop(path: Path, n: int, steps: int, repeats: int, h: float, work: Path) -> float:
    """Median microseconds per step of set(q, qd) + get(tau) + doStep in a plain C loop."""
    import subprocess

    import fmpy

    exe = work / "c_loop"
    if not exe.exists():
        src = work / "c_loop.c"
        src.write_text(_C_LOOP)
        subprocess.run(["gcc", "-O2", "-o", str(exe), str(src), "-ldl"], check=True)
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = Path(fmpy.extract(str(path)))
    mid = md.coSimulation.modelIdentifier
    names = ([f"q[{i}]" for i in range(1, n + 1)] + [f"qd[{i}]" for i in range(1, n + 1)]
             + [f"tau[{i}]" for i in range(1, n + 1)])
    out = subprocess.run(
        [str(exe), str(unzipped / "binaries" / "linux64" / f"{mid}.so"), md.guid,
         (unzipped / "resources").as_uri(), str(n), str(steps), str(repeats), repr(h),
         *[str(vr[name]) for name in names]],
        check=True, capture_output=True, text=True)
    return float(out.stdout.strip())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--h", type=float, default=1e-4)
    parser.add_argument("--out", type=Path, default=None, help="build folder (default: a temp dir)")
    parser.add_argument("--smoke", action="store_true",
                        help="n = 3 only, 200 steps, one block: every part in seconds (figures not meaningful)")
    args = parser.parse_args(argv)
    if args.smoke:
        args.steps, args.repeats = 200, 1
    sizes = (3,) if args.smoke else (3, 6)

    from fmu_src import build_fmu

    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        print(f"h = {args.h:g} s, {args.repeats} blocks of {args.steps} steps; median per step")
        print(f"{'FMU':<24}{'n':>3}{'states':>8}{'FMPy set+get+doStep':>21}{'FMPy doStep':>13}"
              f"{'C loop set+get+doStep':>23}   (us per step)")
        for n in sizes:
            for spec in _specs(n):
                result = build_fmu(spec, out / f"n{n}")
                path = Path(result) if result else out / f"n{n}" / f"{spec.model_identifier}.fmu"
                full, step = _time_fmu(path, n, args.steps, args.repeats, args.h)
                c_loop = _c_loop(path, n, 10 * args.steps, args.repeats, args.h, Path(tmp))
                print(f"{spec.model_identifier:<24}{n:>3}{len(spec.states):>8}{full:>21.2f}"
                      f"{step:>13.2f}{c_loop:>23.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
