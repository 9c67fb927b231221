"""Co-simulation cost, side by side in one run: scenario wall times, master overhead, C lower bound.

    .venv/bin/python benchmarks/cosim_overhead.py [--t-stop 10] [--window 0.2] [--repeats 5] [--skip-scenarios]
    .venv/bin/python benchmarks/cosim_overhead.py --smoke   # 0.02 s runs, 0.01 s windows, once (CI)

Prints, all measured in this process on this machine:

1. The wall time of each scenario run (``arnn-cosim run``'s five runs, at the
   scenarios' h and t_stop, recording every 100th point), and per step.
2. The cost of one FMI call three ways (median of 20 000): FMPy's
   ``FMU2Slave.getReal`` method, FMPy's raw ctypes function (with its
   ``argtypes``), and the master's raw entry point (no ``argtypes``).
3. Per closed loop (ARNN and PD against the plant), the median time per
   communication step over ``--repeats`` windows of ``--window`` seconds of
   simulated time, of
   * the master's Python loop (:func:`cosim.master.cosimulation.advance`, no recording),
   * the master's compiled loop (:func:`cosim.master.fastloop.advance_fast`, the default),
   * a naive master written with FMPy's ``FMU2Slave`` methods (for scale),
   * the same closed loop as a plain compiled C loop over the same
     generated functions the FMUs contain, called as the FMU runtime calls them
     (``cosim_speed.Baseline``): the Gauss-Seidel exchange, zero-order hold and the
     runtime's RK4 steps, no FMI, no master and no Python -- the lower bound;
   and from them the master's overhead per FMU per communication step,
   ``(t_master - t_C) / n_FMUs`` (microseconds), and the ratio
   ``t_master / t_C``.  The C loop's final state is checked against the
   co-simulation's (they run the same arithmetic).
"""

from __future__ import annotations

import argparse
import ctypes
import statistics
import subprocess
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

from cosim.experiments.experiment import build_fmus, cosimulation_for, identifiers_of, run_cosim
from cosim.master.fmu import FMUInstance
from cosim.experiments.scenarios import ARNN_DIST, PD_DIST, SCENARIOS


def scenario_wall_times(fmus, t_stop: float | None) -> None:
    figures: dict[str, str] = {}
    print("1. scenario runs (Gauss-Seidel, record every 100th point)")
    print(f"   {'run':<20} {'h [s]':>7} {'t_stop [s]':>10} {'steps':>9} {'wall [s]':>9} {'us/step':>8}")
    seen = set()
    total = 0.0
    for sc in SCENARIOS.values():
        for run in sc.runs:
            if run.key in seen:
                continue
            seen.add(run.key)
            res = run_cosim(run, sc, fmus, t_stop=t_stop, progress=False)
            w, n = res.metadata["wall_time_s"], res.metadata["n_steps"]
            total += w
            print(f"   {run.key:<20} {res.metadata['h']:>7.2g} {res.metadata['t_stop']:>10g} {n:>9d} {w:>9.2f} {w / n * 1e6:>8.2f}"
                  + ("  DIVERGED" if res.diverged else ""))
            figures[f"wall_{run.key.replace('-', '_')}_s"] = f"{w:.1f}"
    print(f"   total {total:.1f} s")
    figures["runs"] = str(len(seen))
    figures["wall_total_s"] = f"{total:.0f}"
    print("figures: " + ", ".join(f"{k} = {v}" for k, v in figures.items()))


def _instance(fmus, ident: str, name: str) -> FMUInstance:
    """The master's instance (its binding, cosim.master.fmi2), initialised."""
    from cosim.master.fmu import load_fmu

    inst = FMUInstance(load_fmu(fmus[ident]), name)
    inst.setup_experiment(0.0, None)
    inst.enter_initialization_mode()
    inst.exit_initialization_mode()
    return inst


def _fmpy_slave(fmus, ident: str, name: str):
    """FMPy's own FMU2Slave of the FMU, initialised, with ``variables`` by name (for the rows that
    show FMPy's per-call costs)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmus[ident]))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmus[ident])),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.variables = {v.name: v for v in md.modelVariables}
    return slave


def _free(slave) -> None:
    slave.terminate()
    slave.freeInstance()


def call_costs(fmus) -> None:
    from fmpy.fmi2 import fmi2Real, fmi2ValueReference

    slave = _fmpy_slave(fmus, "ManipulatorPlant", "plant")
    inst = _instance(fmus, "ManipulatorPlant", "plant")
    vr_q1 = int(slave.variables["q[1]"].valueReference)
    vr = (fmi2ValueReference * 1)(vr_q1)
    buf = (fmi2Real * 1)()
    n = 20000
    fmpy_fn, raw = slave.fmi2GetReal, inst.exchange.get_real
    c, rc, one = slave.component, inst.exchange.component, ctypes.c_size_t(1)
    rows = [
        ("FMU2Slave.getReal([vr])", lambda: slave.getReal([vr_q1])),
        ("FMPy ctypes fmi2GetReal (argtypes)", lambda: fmpy_fn(c, vr, 1, buf)),
        ("raw fmi2GetReal (master's loop)", lambda: raw(rc, vr, one, buf)),
    ]
    print("2. one fmi2GetReal of one value (median of 5 x 20000 calls)")
    figures = {}
    for (label, fn), key in zip(rows, ("getreal_method_us", "getreal_ctypes_us", "getreal_raw_us")):
        us = statistics.median(timeit.repeat(fn, number=n, repeat=5)) / n * 1e6
        print(f"   {label:<36} {us:6.2f} us")
        figures[key] = f"{us:.2f}"
    print("figures: " + ", ".join(f"{k} = {v}" for k, v in figures.items()))
    _free(slave)
    inst.free(terminate=True)


def master_step_time(run, fmus, h: float, window: float, repeats: int, stepper: str = "python"
                     ) -> tuple[float, np.ndarray]:
    """Median seconds per step of the master's loop (no recording), and the final plant state of one window."""
    times, final = [], None
    with cosimulation_for(run, fmus, stepper=stepper) as sim:
        for _ in range(repeats):
            res = sim.run(h=h, t_stop=window, record=["plant.q[1]", "plant.q[2]", "plant.q[3]",
                                                      "plant.qd[1]", "plant.qd[2]", "plant.qd[3]"],
                          record_every=10 ** 9, progress=False)
            # wall time includes instantiation and initialisation: time the loop alone
            times.append(res.metadata["loop_time_s"] / res.metadata["n_steps"])
            final = np.array([res[n][-1] for n in res.names])
    return statistics.median(times), final


def fmpy_methods_step_time(run, fmus, h: float, window: float) -> float:
    """A naive Gauss-Seidel master written with FMU2Slave's Python methods, for scale."""
    plant = _fmpy_slave(fmus, "ManipulatorPlant", "plant")
    ctrl = _fmpy_slave(fmus, run.controller, "controller")
    pv = plant.variables
    cv = ctrl.variables
    y_p = [int(pv[f"{b}[{i}]"].valueReference) for b in ("q", "qd") for i in (1, 2, 3)]
    u_c = [int(cv[f"{b}[{i}]"].valueReference) for b in ("q", "qd") for i in (1, 2, 3)]
    y_c = [int(cv[f"tau[{i}]"].valueReference) for i in (1, 2, 3)]
    u_p = [int(pv[f"tau[{i}]"].valueReference) for i in (1, 2, 3)]
    n = round(window / h)
    t0 = time.perf_counter()
    for k in range(n):
        t = k * h
        ctrl.setReal(u_c, plant.getReal(y_p))
        plant.setReal(u_p, ctrl.getReal(y_c))
        plant.doStep(t, h)
        ctrl.doStep(t, h)
    dt = (time.perf_counter() - t0) / n
    _free(plant)
    _free(ctrl)
    return dt


def c_loop_step_time(run, fmus, h: float, window: float, repeats: int) -> tuple[float, np.ndarray]:
    """The plain C closed loop over the FMUs' generated functions (``cosim_speed.Baseline``: the
    runtime's calls without FMI and without a master); median seconds per step and the final q, qd."""
    from cosim_speed import Baseline

    from cosim.experiments.experiment import model_spec
    from cosim.experiments.scenarios import loop_connections
    from cosim.registry import PLANT

    record = [f"plant.{b}[{i}]" for b in ("q", "qd") for i in (1, 2, 3)]
    with cosimulation_for(run, fmus) as sim:  # the parameters as the FMUs have them
        pie = sim.run(h=h, t_stop=h, record=record, progress=False).metadata["parameters_in_effect"]
    n = round(window / h)
    with tempfile.TemporaryDirectory(prefix="cosim_cloop_") as d:
        loop = Baseline(model_spec(PLANT.identifier), model_spec(run.controller), Path(d))
        loop.init(pie, loop_connections(), record, h)
        per_step = []
        for _ in range(repeats):
            _, rows, seconds = loop.run(0.0, h, n, 10 ** 9)
            per_step.append(seconds / n)
        loop.close()
    return float(np.median(per_step)), rows[-1]


_C_MASTER = r"""
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef void *comp;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} callbacks;
typedef comp (*inst_f)(const char *, int, const char *, const char *, const callbacks *, int, int);
typedef int (*setup_f)(comp, int, double, double, int, double);
typedef int (*mode_f)(comp);
typedef int (*real_f)(comp, const unsigned *, size_t, double *);
typedef int (*step_f)(comp, double, double, int);

static void logger(void *e, const char *n, int s, const char *c, const char *m, ...) {
    (void)e; (void)n; (void)c; if (s > 1) fprintf(stderr, "%%s\n", m);
}

typedef struct { comp c; real_f get, set; step_f step; } fmu;

static fmu load(const char *so, const char *name, const char *guid, const char *res, const callbacks *cb) {
    fmu f;
    void *h = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!h) { fprintf(stderr, "%%s\n", dlerror()); exit(2); }
    f.c = ((inst_f)dlsym(h, "fmi2Instantiate"))(name, 1, guid, res, cb, 0, 0);
    f.get = (real_f)dlsym(h, "fmi2GetReal");
    f.set = (real_f)dlsym(h, "fmi2SetReal");
    f.step = (step_f)dlsym(h, "fmi2DoStep");
    ((setup_f)dlsym(h, "fmi2SetupExperiment"))(f.c, 0, 0.0, 0.0, 0, 0.0);
    ((mode_f)dlsym(h, "fmi2EnterInitializationMode"))(f.c);
    ((mode_f)dlsym(h, "fmi2ExitInitializationMode"))(f.c);
    return f;
}

int main(void) {
    callbacks cb = {logger, calloc, free, NULL, NULL};
    static const unsigned yp_vr[] = {%(yp_vr)s}, uc_vr[] = {%(uc_vr)s}, yc_vr[] = {%(yc_vr)s}, up_vr[] = {%(up_vr)s};
    double uc[%(nuc)d], up[%(nup)d], h = %(h).17g;
    long n = %(n)ld, k;
    int rep;
    for (rep = 0; rep < %(repeats)d; rep++) {
        fmu p = load("%(p_so)s", "plant", "%(p_guid)s", "%(p_res)s", &cb);
        fmu c = load("%(c_so)s", "controller", "%(c_guid)s", "%(c_res)s", &cb);
        struct timespec a, b;
        int st = 0;
        clock_gettime(CLOCK_MONOTONIC, &a);
        for (k = 0; k < n; k++) {
            double t = (double)k * h;
            st |= p.get(p.c, yp_vr, %(nuc)d, uc);
            st |= c.set(c.c, uc_vr, %(nuc)d, uc);
            st |= c.get(c.c, yc_vr, %(nup)d, up);
            st |= p.set(p.c, up_vr, %(nup)d, up);
            st |= p.step(p.c, t, h, 1);
            st |= c.step(c.c, t, h, 1);
        }
        clock_gettime(CLOCK_MONOTONIC, &b);
        printf("%%.17g\n", ((double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec)) / (double)n);
        p.get(p.c, yp_vr, %(nuc)d, uc);
        if (rep == %(repeats)d - 1) { int i; for (i = 0; i < %(nuc)d; i++) printf("%%.17g\n", uc[i]); }
        if (st > 1) { fprintf(stderr, "an FMI call failed\n"); return 3; }
    }
    return 0;
}
"""


def c_master_step_time(run, fmus, h: float, window: float, repeats: int) -> tuple[float, np.ndarray]:
    """The same Gauss-Seidel master as a C program over the FMUs' own binaries (dlopen): the FMI floor."""
    from pathlib import Path as _P

    from cosim.master.fmu import load_fmu
    from cosim.experiments.scenarios import loop_connections

    files = {"plant": load_fmu(fmus["ManipulatorPlant"]), "controller": load_fmu(fmus[run.controller])}
    try:
        var = {k: {v.name: int(v.valueReference) for v in f.description.modelVariables} for k, f in files.items()}
        conns = loop_connections()
        to_c = [c for c in conns if c.dst == "controller"]
        to_p = [c for c in conns if c.dst == "plant"]
        so = {k: str(f.unzipdir / "binaries" / "linux64" / f"{f.model_identifier}.so") for k, f in files.items()}
        res = {k: _P(f.unzipdir, "resources").as_uri() for k, f in files.items()}
        src = _C_MASTER % dict(
            yp_vr=", ".join(str(var["plant"][c.src_var]) for c in to_c),
            uc_vr=", ".join(str(var["controller"][c.dst_var]) for c in to_c),
            yc_vr=", ".join(str(var["controller"][c.src_var]) for c in to_p),
            up_vr=", ".join(str(var["plant"][c.dst_var]) for c in to_p),
            nuc=len(to_c), nup=len(to_p), h=h, n=round(window / h), repeats=repeats,
            p_so=so["plant"], c_so=so["controller"], p_guid=files["plant"].guid, c_guid=files["controller"].guid,
            p_res=res["plant"], c_res=res["controller"],
        )
        with tempfile.TemporaryDirectory(prefix="cosim_cmaster_") as d:
            Path(d, "master.c").write_text(src)
            exe = Path(d, "master")
            cc = subprocess.run(["gcc", "-std=c99", "-O2", "-o", str(exe), str(Path(d, "master.c")), "-ldl"],
                                capture_output=True, text=True)
            if cc.returncode:
                raise RuntimeError(f"compiling the C master failed:\n{cc.stderr[-3000:]}")
            out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
    finally:
        for f in files.values():
            f.close()
    vals = np.array([float(x) for x in out])
    return float(np.median(vals[:repeats])), vals[repeats:]


def raw_call_cost(fmus) -> float:
    """Median seconds of one raw fmi2GetReal of one value (the master's call floor)."""
    from fmpy.fmi2 import fmi2Real, fmi2ValueReference

    inst = _instance(fmus, "ManipulatorPlant", "plant")
    vr = (fmi2ValueReference * 1)(int(inst.variables["q[1]"].valueReference))
    buf, rc, one, raw = (fmi2Real * 1)(), inst.exchange.component, ctypes.c_size_t(1), inst.exchange.get_real
    n = 20000
    us = statistics.median(timeit.repeat(lambda: raw(rc, vr, one, buf), number=n, repeat=5)) / n
    inst.free(terminate=True)
    return us


def loops(fmus, window: float, repeats: int) -> None:
    from cosim.master.fastloop import available

    fast = available()
    print(f"3. closed loop per communication step (median of {repeats} windows of {window:g} s simulated), "
          "Gauss-Seidel, no recording")
    print(f"   {'loop':<6} {'Python master':>14} {'compiled master':>16} {'FMU2Slave methods':>18} {'C master/FMUs':>14} "
          f"{'C loop':>8} {'overhead Python':>16} {'overhead compiled':>18} {'Python/C loop':>14} {'compiled/C loop':>16} "
          f"{'same state':>11}")
    print(f"   {'':<6} {'[us/step]':>14} {'[us/step]':>16} {'[us/step]':>18} {'[us/step]':>14} {'[us]':>8} "
          f"{'[us/FMU/step]':>16} {'[us/FMU/step]':>18} {'':>14} {'':>16} {'max|dx|':>11}")
    call = raw_call_cost(fmus)
    h = SCENARIOS["fig4"].h
    for run in (ARNN_DIST, PD_DIST):
        t_master, x_master = master_step_time(run, fmus, h, window, repeats, "python")
        t_fast, x_fast = master_step_time(run, fmus, h, window, repeats, "fast") if fast else (float("nan"), x_master)
        t_methods = fmpy_methods_step_time(run, fmus, h, window)
        t_cm, x_cm = c_master_step_time(run, fmus, h, window, repeats)
        t_c, x_c = c_loop_step_time(run, fmus, h, window, repeats)
        dx = max(np.max(np.abs(x - x_c)) for x in (x_master, x_fast, x_cm))
        print(f"   {run.controller[:6]:<6} {t_master * 1e6:>14.2f} {t_fast * 1e6:>16.2f} {t_methods * 1e6:>18.2f} "
              f"{t_cm * 1e6:>14.2f} {t_c * 1e6:>8.2f} {(t_master - t_cm) / 2 * 1e6:>16.2f} "
              f"{(t_fast - t_cm) / 2 * 1e6:>18.2f} {t_master / t_c:>14.1f} {t_fast / t_c:>16.1f} {dx:>11.3g}")
        key = run.key.split("_")[0]
        print(f"figures: {key}_python_us = {t_master * 1e6:.2f}, {key}_fast_us = {t_fast * 1e6:.2f}, "
              f"{key}_c_master_us = {t_cm * 1e6:.2f}, {key}_c_loop_us = {t_c * 1e6:.2f}, "
              f"{key}_overhead_fast_us = {(t_fast - t_cm) / 2 * 1e6:.2f}, "
              f"{key}_overhead_python_us = {(t_master - t_cm) / 2 * 1e6:.2f}")
    print(f"   h = {h:g} s.  overhead = (master - the same master in C over the same FMU binaries) / 2 FMUs: what")
    print("   the master's loop adds per FMU and step; (C master - C loop) is the FMU runtime's FMI layer (value")
    print(f"   references, state and argument checks).  One raw ctypes FMI call costs {call * 1e6:.2f} us here and the Python")
    print(f"   loop makes 3 per FMU and step (get outputs, set inputs, doStep): {3 * call * 1e6:.2f} us of its overhead.")
    print("   The compiled master is cosim.master.fastloop (the master's default when gcc is available).")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-stop", type=float, default=None, help="scenario runs' t_stop (default: the scenarios', 10 s)")
    ap.add_argument("--window", type=float, default=0.2, help="simulated seconds per timing window")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--skip-scenarios", action="store_true")
    ap.add_argument("--smoke", action="store_true",
                    help="scenario runs of 0.02 s, windows of 0.01 s, one repeat: every part in seconds")
    args = ap.parse_args(argv)
    if args.smoke:
        args.t_stop, args.window, args.repeats = 0.02, 0.01, 1
    import os
    import platform

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load average {', '.join(f'{x:.2f}' for x in os.getloadavg())} (timings scale with load)")
    fmus = build_fmus(identifiers_of(SCENARIOS.values()))
    if not args.skip_scenarios:
        scenario_wall_times(fmus, args.t_stop)
    call_costs(fmus)
    loops(fmus, args.window, args.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
