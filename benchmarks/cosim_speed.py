"""Speed of the co-simulation master's loop: Python loop, fast path, plain C loop.

Usage::

    python benchmarks/cosim_speed.py [--t-stop 10] [--repeat 3] [--python-t-stop T] [--python-repeat R] [--memory]
    python benchmarks/cosim_speed.py --smoke     # every part on short runs, in seconds (CI)

The paper's ARNN scenario (run ``arnn_dist`` of ``fig4``: ARNN controller FMU
against the plant FMU, disturbance on, Gauss-Seidel, the scenario's ``h``,
``record_every`` and record list), three ways in this one process:

(a) ``python``: the master (:class:`cosim.master.cosimulation.CoSimulation`) with its
    Python loop :func:`cosim.master.cosimulation.advance` over FMPy's ctypes functions;
(b) ``fast``: the same master with :func:`cosim.master.fastloop.advance_fast`;
(c) ``c``: the same model work with neither FMI nor a master: a plain C loop over the
    plant's and the controller's CasADi-generated functions (``fmu_src.codegen.generate``, the
    C the FMUs contain, compiled with the FMUs' flags ``fmu_src.compile.CFLAGS``), called as the
    FMU runtime calls them (``fmu_src/c/fmu_runtime.c``): the held values ``c = (c_p, c_u)``
    (``param``, ``hold``) recomputed only after a parameter or an input changed, the outputs
    (``out``, ``loc``) evaluated only when one they compute is read, each RK4 step by ``rk4``, or
    by ``rk4k`` with the first stage ``out`` handed on; the same Gauss-Seidel exchange with a
    zero-order hold, the same reads for the recording.  What (c) leaves out is exactly what
    (b) adds on top of the model: the master (plan, buffers, bound checks, the recording's
    copies) and the FMI layer (value references, state-machine and argument checks, status
    codes, calls through function pointers).  Its trajectory must equal (b)'s bit for bit (it is
    checked, and the benchmark fails otherwise): the same arithmetic, so the same work.

Times are of the stepping loop only (the time spent inside ``advance`` or
``advance_fast``, and inside the C loop function), as CPU time of the calling
thread (``time.thread_time``: the loops are single-threaded, and on a shared
machine wall time also counts the time other processes hold the core),
medians over the repetitions; the wall time of a whole ``run()``
(instantiation, initialisation, result) is printed beside.  The master overhead per FMU per
communication step is ``(b - c) / (steps * n_fmus)``, master plus FMI layer; ``fast/c`` is the
cost of the co-simulation relative to the bare model work (>= 1 up to timing noise).  What the
overhead consists of:
the master alone, timed by running the fast path (and the Python loop) over
the same plan with its ``fmi2*`` functions replaced by no-op stubs; the rest
is the FMU runtime's FMI layer.  Then, for scale, the
fast path on the toy FMUs of ``tests/cosim/toy_loop.py`` (a mass and a PID:
nearly no model work, so nearly all of the time per FMU-step is master plus
FMI runtime).  The peak resident memory is ``getrusage(RUSAGE_SELF).ru_maxrss``
of this process.  With ``--memory``, two more runs in fresh processes record
every step (``record_every = 1``) and report their peak RSS at the end of
the run: rows kept in memory, and rows streamed to an ``.npy`` file
(``run(stream=path)``).  Reading a streamed result back maps the file's pages
(kernel read-ahead maps most of it even for a sparse read): they count in RSS
as file pages, which the kernel can drop at any time, unlike the anonymous
memory of in-memory rows; both are printed.  The
last line is::

    fast/c = X, python/c = Y, overhead = Z us/FMU-step, peak RSS = W MB
"""

from __future__ import annotations

import argparse
import ctypes
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

_BASELINE_C = r"""
/* The FMUs' computational kernel without the FMI layer and without the master: the same
   CasADi-generated functions the runtime calls (param, hold, out, loc, rk4, rk4k of
   fmu_src/codegen.py), called on the same occasions (fmu_src/c/fmu_runtime.c: c = (c_p, c_u)
   recomputed only after a parameter or an input changed, out only when an output it computes
   is read, rk4k with the first stage handed on by out), for two models coupled Gauss-Seidel with
   a zero-order hold, recording what the master records.  What it leaves out is what a master and
   an FMI interface add: value references, state-machine and argument checks, status codes,
   function pointers through FMPy, the plan's buffers. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wsign-compare"
/* hidden, as in the FMUs (fmu_src/model_c.py): direct calls, no PLT, no interposition */
#pragma GCC visibility push(hidden)
#include "P/@P@_casadi.c"
#include "C/@C@_casadi.c"
#pragma GCC visibility pop

typedef int (*casadi_fn)(const casadi_real **arg, casadi_real **res, casadi_int *iw,
                         casadi_real *w, int mem);

enum { V_PARAM = 1, V_HOLD = 2, V_OUT = 4, V_LOC = 8 };   /* fmu_runtime's FMU_VALID_* */
enum { S_STATE = 0, S_INPUT = 1, S_OUT = 2, S_LOC = 3 };  /* where a read value comes from */

typedef struct {
    casadi_fn x0, param, hold, out, loc, rk4, rk4k;
    int nx, nu, np, n_c, n_c_p, n_out, n_k1, n_loc;
    double *x, *xn, *u, *u0, *p, *c, *y_out, *y_loc, *k1;
    const casadi_real *arg[16];
    casadi_real *res[16];
    casadi_int *iw;
    casadi_real *w;
    unsigned valid;
    int k1_valid;
    long long N;
} model;

static model M[2];  /* 0: the plant, 1: the controller */

/* a read: model, source, index; a transfer writes it into the other model's input dst */
typedef struct { int model, src, index, dst; } read_t;
static int n_pc, n_cp, n_rec_p, n_rec_c;
static read_t pc[64], cp[64], rec_p[128], rec_c[128];
static unsigned need_pc, need_cp, need_rec_p, need_rec_c;

static int held(model *m)  /* update_held */
{
    if (!(m->valid & V_PARAM)) {
        m->arg[0] = m->p; m->res[0] = m->c;
        if (m->param(m->arg, m->res, m->iw, m->w, 0)) return 1;
        m->valid |= V_PARAM;
    }
    if (!(m->valid & V_HOLD)) {
        if (m->n_c > m->n_c_p) {
            m->arg[0] = m->u; m->arg[1] = m->p; m->arg[2] = m->c; m->res[0] = m->c + m->n_c_p;
            if (m->hold(m->arg, m->res, m->iw, m->w, 0)) return 1;
        }
        m->valid |= V_HOLD;
    }
    return 0;
}

static int evaluate(model *m, double t, unsigned need)  /* fmu_evaluate */
{
    const unsigned missing = need & ~m->valid;
    if (missing == 0) return 0;
    if (held(m)) return 1;
    if (missing & V_OUT) {
        m->arg[0] = &t; m->arg[1] = m->x; m->arg[2] = m->u; m->arg[3] = m->p; m->arg[4] = m->c;
        m->res[0] = m->y_out; m->res[1] = m->k1;
        if (m->out(m->arg, m->res, m->iw, m->w, 0)) return 1;
        m->valid |= V_OUT;
        m->k1_valid = m->n_k1 > 0;
    }
    if (missing & V_LOC) {
        m->arg[0] = &t; m->arg[1] = m->x; m->arg[2] = m->u; m->arg[3] = m->p; m->arg[4] = m->c;
        m->res[0] = m->y_loc;
        if (m->loc(m->arg, m->res, m->iw, m->w, 0)) return 1;
        m->valid |= V_LOC;
    }
    return 0;
}

static double value(const model *m, const read_t *r)
{
    switch (r->src) {
    case S_STATE: return m->x[r->index];
    case S_INPUT: return m->u[r->index];
    case S_OUT: return m->y_out[r->index];
    default: return m->y_loc[r->index];
    }
}

static void touch_inputs(model *m)  /* fmu_touch_inputs */
{
    m->valid &= V_PARAM;
    m->k1_valid = 0;
}

static int finite(const double *v, int n)
{
    int i;
    for (i = 0; i < n; i++) if (!isfinite(v[i])) return 0;
    return 1;
}

static int do_step(model *m, double t0, double h)  /* fmu_do_step: integrate, internal_steps */
{
    const double dt = h / (double)m->N, half = 0.5 * dt, sixth = dt / 6.0;
    long long j;
    if (m->nx > 0) {
        if (held(m)) return 1;
        for (j = 0; j < m->N; j++) {
            double tj = t0 + (double)j * dt;
            double *tmp;
            const int first = j == 0 && m->k1_valid;
            m->arg[0] = &tj; m->arg[1] = m->x; m->arg[2] = m->u; m->arg[3] = m->p;
            m->arg[4] = m->c;
            if (first) {
                m->arg[5] = m->k1; m->arg[6] = &dt; m->arg[7] = &half; m->arg[8] = &sixth;
            } else {
                m->arg[5] = &dt; m->arg[6] = &half; m->arg[7] = &sixth;
            }
            m->res[0] = m->xn;
            if ((first ? m->rk4k : m->rk4)(m->arg, m->res, m->iw, m->w, 0)) return 1;
            if (!finite(m->xn, m->nx)) return 1;
            tmp = m->x; m->x = m->xn; m->xn = tmp;
        }
    }
    m->valid &= V_HOLD | V_PARAM;
    m->k1_valid = 0;
    return 0;
}

static double *alloc(long long n) { return (double *)calloc((size_t)n + 1, sizeof(double)); }

static int setup(model *m, casadi_fn fns[7], const long long sizes[8], const double *p,
                 const double *u0, double max_internal_step, double h, long long sz_iw,
                 long long sz_w)
{
    m->x0 = fns[0]; m->param = fns[1]; m->hold = fns[2]; m->out = fns[3]; m->loc = fns[4];
    m->rk4 = fns[5]; m->rk4k = fns[6];
    m->nx = (int)sizes[0]; m->nu = (int)sizes[1]; m->np = (int)sizes[2]; m->n_c = (int)sizes[3];
    m->n_c_p = (int)sizes[4]; m->n_out = (int)sizes[5]; m->n_k1 = (int)sizes[6];
    m->n_loc = (int)sizes[7];
    m->x = alloc(m->nx); m->xn = alloc(m->nx); m->u = alloc(m->nu); m->u0 = alloc(m->nu);
    m->p = alloc(m->np); m->c = alloc(m->n_c); m->y_out = alloc(m->n_out);
    m->y_loc = alloc(m->n_loc); m->k1 = alloc(m->n_k1);
    m->iw = (casadi_int *)calloc((size_t)sz_iw + 1, sizeof(casadi_int));
    m->w = (casadi_real *)calloc((size_t)sz_w + 1, sizeof(casadi_real));
    memcpy(m->p, p, (size_t)m->np * sizeof(double));
    memcpy(m->u0, u0, (size_t)m->nu * sizeof(double));
    m->N = (long long)ceil(h / max_internal_step * (1.0 - 8.0 * DBL_EPSILON));
    if (m->N < 1) m->N = 1;
    return 0;
}

static void release(model *m)
{
    free(m->x); free(m->xn); free(m->u); free(m->u0); free(m->p); free(m->c); free(m->y_out);
    free(m->y_loc); free(m->k1); free(m->iw); free(m->w);
    memset(m, 0, sizeof *m);
}

static int reads(read_t *dst, int n, const int *flat, unsigned *need)
{   /* flat: n x (model, src, index, dst) */
    int i;
    *need = 0;
    if (n > 128) return 1;
    for (i = 0; i < n; i++) {
        dst[i].model = flat[4 * i]; dst[i].src = flat[4 * i + 1];
        dst[i].index = flat[4 * i + 2]; dst[i].dst = flat[4 * i + 3];
        if (dst[i].src == S_OUT) *need |= V_OUT;
        if (dst[i].src == S_LOC) *need |= V_LOC;
    }
    return 0;
}

int bl_init(const double *p_p, const double *u0_p, const long long *sizes_p, double mis_p,
            const double *p_c, const double *u0_c, const long long *sizes_c, double mis_c,
            double h, long long sz_iw, long long sz_w,
            int n_pc_, const int *pc_, int n_cp_, const int *cp_,
            int n_rec_p_, const int *rec_p_, int n_rec_c_, const int *rec_c_)
{
    casadi_fn fp[7] = {@P@_x0, @P@_param, @P@_hold, @P@_out, @P@_loc, @P@_rk4, @P@_rk4k};
    casadi_fn fc[7] = {@C@_x0, @C@_param, @C@_hold, @C@_out, @C@_loc, @C@_rk4, @C@_rk4k};
    release(&M[0]);
    release(&M[1]);
    if (n_pc_ > 64 || n_cp_ > 64) return 1;
    n_pc = n_pc_; n_cp = n_cp_; n_rec_p = n_rec_p_; n_rec_c = n_rec_c_;
    if (reads(pc, n_pc, pc_, &need_pc) || reads(cp, n_cp, cp_, &need_cp)
        || reads(rec_p, n_rec_p, rec_p_, &need_rec_p) || reads(rec_c, n_rec_c, rec_c_, &need_rec_c))
        return 1;
    return setup(&M[0], fp, sizes_p, p_p, u0_p, mis_p, h, sz_iw, sz_w)
         | setup(&M[1], fc, sizes_c, p_c, u0_c, mis_c, h, sz_iw, sz_w);
}

void bl_free(void)
{
    release(&M[0]);
    release(&M[1]);
}

int bl_reset(void)  /* x = x0(p), u = the inputs' start values, nothing evaluated yet */
{
    int i;
    for (i = 0; i < 2; i++) {
        model *m = &M[i];
        memcpy(m->u, m->u0, (size_t)m->nu * sizeof(double));
        m->arg[0] = m->p; m->res[0] = m->x;
        if (m->x0(m->arg, m->res, m->iw, m->w, 0)) return 1;
        m->valid = 0;
        m->k1_valid = 0;
    }
    return 0;
}

static int transfer(const read_t *r, int n, unsigned need, double t)  /* get, then set all */
{
    model *src = &M[r[0].model], *dst = &M[1 - r[0].model];
    int i;
    if (n == 0) return 0;
    if (evaluate(src, t, need)) return 1;
    for (i = 0; i < n; i++) dst->u[r[i].dst] = value(src, &r[i]);
    touch_inputs(dst);
    return 0;
}

static int record(const read_t *r, int n, unsigned need, double t, double *row)
{
    int i;
    if (n == 0) return 0;
    if (evaluate(&M[r[0].model], t, need)) return 1;
    for (i = 0; i < n; i++) row[r[i].dst] = value(&M[r[i].model], &r[i]);
    return 0;
}

/* communication points k = 0..n_steps: the exchange (plant -> controller, then controller ->
   plant: Gauss-Seidel), the recording at every `every`-th point and the last, the steps;
   returns the rows recorded, or -(k + 1) on a failure at k */
long long bl_run(double t0, double h, long long n_steps, long long every, long long n_cols,
                 double *times, double *rows)
{
    long long k, j = 0;
    for (k = 0; k <= n_steps; k++) {
        const double t = t0 + (double)k * h;
        if (transfer(pc, n_pc, need_pc, t) || transfer(cp, n_cp, need_cp, t)) return -(k + 1);
        if (k % every == 0 || k == n_steps) {
            double *row = rows + j * n_cols;
            if (record(rec_p, n_rec_p, need_rec_p, t, row)
                || record(rec_c, n_rec_c, need_rec_c, t, row)) return -(k + 1);
            times[j++] = t;
        }
        if (k < n_steps && (do_step(&M[0], t, h) || do_step(&M[1], t, h))) return -(k + 1);
    }
    return j;
}
"""


class Baseline:
    """The plain C loop (c) over the FMUs' generated functions: generated, compiled and loaded once."""

    def __init__(self, plant_spec, controller_spec, work: Path) -> None:
        from fmu_src.codegen import generate

        self.specs = {"plant": plant_spec, "controller": controller_spec}
        self.generated = {"plant": generate(plant_spec, work / "P"), "controller": generate(controller_spec, work / "C")}
        src = _BASELINE_C.replace("@P@", plant_spec.model_identifier).replace("@C@", controller_spec.model_identifier)
        (work / "baseline.c").write_text(src)
        lib = work / "libbaseline.so"
        # the FMUs' own optimisation flags (fmu_src.compile.CFLAGS), so the generated functions are
        # compiled as in the FMUs; without the hidden visibility (bl_* are called from here) and
        # -Werror (CasADi's code is not this file's to keep warning-free)
        from fmu_src.compile import CFLAGS

        flags = [f for f in CFLAGS if f not in ("-fvisibility=hidden", "-Werror", "-DFMU_GLIBC_COMPAT")]
        cmd = ["gcc", *flags, "-I", str(work), str(work / "baseline.c"), "-o", str(lib), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode:
            raise RuntimeError(f"compiling the plain C loop failed:\n{proc.stderr[-3000:]}")
        self.lib = ctypes.CDLL(str(lib))
        self.lib.bl_run.restype = ctypes.c_longlong
        self.lib.bl_run.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.c_longlong, ctypes.c_longlong,
                                    ctypes.c_longlong, ctypes.c_void_p, ctypes.c_void_p]

    _SOURCE = {"state": 0, "input": 1, "out": 2, "loc": 3}

    def _read(self, inst: str, var: str) -> tuple[int, int, int]:
        """``(model, source, index)`` of the value the FMU returns for ``var``: an output (from
        where the generated code puts it), else a state, else an input."""
        spec, gen = self.specs[inst], self.generated[inst]
        model = 0 if inst == "plant" else 1
        outputs = [v.name for v in spec.outputs]
        if var in outputs:
            kind, index = gen.output_source[outputs.index(var)]
            return model, self._SOURCE[kind], index
        for kind, table in (("state", spec.states), ("input", spec.inputs)):
            names = [v.name for v in table]
            if var in names:
                return model, self._SOURCE[kind], names.index(var)
        raise KeyError(f"{inst}.{var}: not an output, state or input")

    def init(self, parameters_in_effect: dict, connections, record: list[str], h: float) -> None:
        """Parameters as the FMUs had them (the master's ``parameters_in_effect``), the loop's
        connections (plant -> controller first: Gauss-Seidel), the recorded columns."""
        D, I, L = ctypes.c_double, ctypes.c_int, ctypes.c_longlong
        args = []
        for inst in ("plant", "controller"):
            spec, gen = self.specs[inst], self.generated[inst]
            pie = parameters_in_effect[inst]
            p = [float(pie[v.name]) for v in spec.parameters]
            u0 = [float(v.start or 0.0) for v in spec.inputs]
            sizes = [len(spec.states), len(spec.inputs), len(spec.parameters), gen.n_hold, gen.n_param,
                     gen.n_out, gen.n_k1, gen.n_loc]
            args += [(D * max(1, len(p)))(*p), (D * max(1, len(u0)))(*u0), (L * 8)(*sizes),
                     D(float(pie.get("max_internal_step", spec.default_max_internal_step)))]
        transfers = {("plant", "controller"): [], ("controller", "plant"): []}
        for c in connections:
            dst = [v.name for v in self.specs[c.dst].inputs].index(c.dst_var)
            transfers[(c.src, c.dst)].append((*self._read(c.src, c.src_var), dst))
        recorded = {"plant": [], "controller": []}
        for col, name in enumerate(record):
            inst, var = name.split(".", 1)
            recorded[inst].append((*self._read(inst, var), col))
        flat = lambda rows: (I * max(1, 4 * len(rows)))(*[x for r in rows for x in r])  # noqa: E731
        work = [max(g.work[i] for g in self.generated.values()) for i in (2, 3)]
        pc, cp = transfers[("plant", "controller")], transfers[("controller", "plant")]
        rc = self.lib.bl_init(*args, D(h), L(work[0]), L(work[1]), len(pc), flat(pc), len(cp), flat(cp),
                              len(recorded["plant"]), flat(recorded["plant"]),
                              len(recorded["controller"]), flat(recorded["controller"]))
        if rc:
            raise RuntimeError("bl_init failed")
        self.n_rec = len(record)

    def close(self) -> None:
        """Free the C loop's arrays."""
        self.lib.bl_free()

    def run(self, t0: float, h: float, n_steps: int, every: int) -> tuple[np.ndarray, np.ndarray, float]:
        """From ``x0(p)`` over ``n_steps`` steps: (times, rows, CPU seconds of the loop)."""
        n_rows = n_steps // every + 2
        times, rows = np.empty(n_rows), np.empty((n_rows, self.n_rec))
        if self.lib.bl_reset():
            raise RuntimeError("the plain C loop's initial state x0(p) failed")
        t = time.thread_time()
        j = self.lib.bl_run(t0, h, n_steps, every, self.n_rec, times.ctypes.data, rows.ctypes.data)
        seconds = time.thread_time() - t
        if j < 0:
            raise RuntimeError(f"the plain C loop failed at step {-j - 1}")
        return times[:j], rows[:j], seconds


def _timed(fn, acc: list[float], plans: list | None = None):
    def wrapper(plan, k_begin, k_end):
        if plans is not None and not plans:
            plans.append(plan)
        t = time.thread_time()
        try:
            return fn(plan, k_begin, k_end)
        finally:
            acc[0] += time.thread_time() - t
    return wrapper


def run_master(loop_fn, run, scenario, fmus, t_stop: float, plans: list | None = None):
    """One master run with ``loop_fn`` as the stepper: (result, loop seconds, run() seconds).

    The master steps through a timing wrapper around ``loop_fn`` (``CoSimulation(stepper=...)``).
    """
    from cosim.experiments.experiment import cosimulation_for, record_for

    acc = [0.0]
    with cosimulation_for(run, fmus, stepper=_timed(loop_fn, acc, plans)) as sim:
        t = time.perf_counter()
        res = sim.run(h=scenario.h, t_stop=t_stop, record=record_for(sim, scenario.n_joints),
                      record_every=scenario.record_every, bound=scenario.bound, progress=False)
        wall = time.perf_counter() - t
    if not res.complete:
        raise RuntimeError(f"the benchmark run did not complete: {res.divergence}")
    return res, acc[0], wall


_STUB_C = r"""
#include <stddef.h>
/* fmi2 functions that do nothing: timing the loop over them leaves only the master's own cost */
int fmi2GetReal(void *c, const unsigned int *vr, size_t n, double *v) { (void)c; (void)vr; (void)n; (void)v; return 0; }
int fmi2SetReal(void *c, const unsigned int *vr, size_t n, const double *v) { (void)c; (void)vr; (void)n; (void)v; return 0; }
int fmi2DoStep(void *c, double t, double h, int b) { (void)c; (void)t; (void)h; (void)b; return 0; }
"""


def master_only(plan, work: Path, steps_fast: int, steps_py: int, repeat: int) -> tuple[float, float]:
    """Microseconds per FMU-step of the fast path and of the Python loop over no-op fmi2 functions.

    ``plan`` is a real plan of the benchmark run (same exchange, recording and buffers) whose
    FMU functions and components are replaced by stubs that return ``fmi2OK`` at once.
    """
    import cosim.master.cosimulation as master
    from cosim.master.fastloop import advance_fast

    (work / "stub.c").write_text(_STUB_C)
    subprocess.run(["gcc", "-O2", "-fPIC", "-shared", str(work / "stub.c"), "-o", str(work / "libstub.so")],
                   check=True, capture_output=True, text=True)
    lib = ctypes.CDLL(str(work / "libstub.so"))
    fns = {}
    for name in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"):
        fn = lib[name]
        fn.restype, fn.argtypes = ctypes.c_int, None
        fns[name] = fn
    m = len(plan.components)
    plan.get_real, plan.set_real, plan.do_step = ([fns[n]] * m for n in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"))
    plan.components = [ctypes.c_void_p(1 + i) for i in range(m)]
    plan._fastloop = None
    out = []
    for fn, steps in ((advance_fast, steps_fast), (master.advance, steps_py)):
        secs = []
        for _ in range(repeat):
            plan.n_rows = 0
            t = time.thread_time()
            stop = fn(plan, 0, steps)
            secs.append(time.thread_time() - t)
            assert stop is None
        out.append(statistics.median(secs) / (steps * m) * 1e6)
    return out[0], out[1]


def toy_overhead(steps: int, repeat: int) -> float:
    """Fast-path microseconds per FMU per communication step on the toy mass + PID FMUs."""
    from cosim.master.fastloop import advance_fast
    from cosim.master.cosimulation import CoSimulation
    from fmu_src import build_fmu

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.cosim.toy_loop import CONNECTIONS, toy_controller, toy_plant

    out = Path("build") / "test-fmus"
    fmus = {"plant": build_fmu(toy_plant(), out), "controller": build_fmu(toy_controller(), out)}
    h = 1e-3
    times = []
    for _ in range(repeat):
        acc = [0.0]
        with CoSimulation(fmus, CONNECTIONS, stepper=_timed(advance_fast, acc)) as sim:
            sim.run(h=h, t_stop=steps * h, record=["plant.q[1]"], record_every=100, progress=False)
        times.append(acc[0])
    return statistics.median(times) / (steps * 2) * 1e6


def memory_child(mode: str, t_stop: float) -> int:
    """One run recording every step (``record_every = 1``), in memory or streamed; print its peak RSS."""
    import inspect

    from cosim.experiments.experiment import build_fmus, cosimulation_for, record_for
    from cosim.experiments.scenarios import ARNN_DIST, get_scenario
    from cosim.registry import PLANT

    scenario, run = get_scenario("fig4"), ARNN_DIST
    fmus = build_fmus([PLANT.identifier, run.controller])
    with tempfile.TemporaryDirectory(prefix="cosim_speed_mem_") as tmp, cosimulation_for(run, fmus) as sim:
        kw = {}
        if mode == "stream":
            if "stream" not in inspect.signature(sim.run).parameters:
                print("no-stream-option")
                return 0
            kw["stream"] = Path(tmp) / "rows.npy"
        res = sim.run(h=scenario.h, t_stop=t_stop, record=record_for(sim, scenario.n_joints), record_every=1,
                      bound=scenario.bound, progress=False, **kw)
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        total = sum(float(np.sum(res[s][::1000])) for s in res.signals)  # read the data back
        status = dict(line.split(":", 1) for line in Path("/proc/self/status").read_text().splitlines() if ":" in line)
        anon, file = (int(status.get(k, "0 kB").split()[0]) / 1024.0 for k in ("RssAnon", "RssFile"))
        print(f"{rss:.0f} {anon:.0f} {file:.0f} {len(res)} {len(res.signals)} {total:.3g}")
    return 0


def memory_table(t_stop: float, figures: dict | None = None) -> list[str]:
    """Peak RSS of a run recording every step, in memory and streamed (each in its own process);
    ``figures`` receives the peak RSS of each and the size of the rows."""
    lines = []
    for mode in ("memory", "stream"):
        out = subprocess.run([sys.executable, __file__, "--memory-child", mode, "--t-stop", str(t_stop)],
                             capture_output=True, text=True, check=True).stdout.split()
        if out[-1] == "no-stream-option":
            lines.append("  streamed: the master has no run(stream=...) option here")
            continue
        rss, anon, file, rows, sigs = float(out[-6]), float(out[-5]), float(out[-4]), int(out[-3]), int(out[-2])
        if figures is not None:
            figures[f"rss_{mode}_MB"] = f"{rss:.0f}"
            figures["rows_MB"] = f"{rows * sigs * 8 / 2**20:.0f}"
            figures["rows"] = str(rows)
            figures["signals"] = str(sigs)
        lines.append(f"  {mode:8s}: {rows} rows x {sigs} signals ({rows * sigs * 8 / 2**20:.0f} MB of float64), "
                     f"peak RSS of the run {rss:.0f} MB; after reading every 1000th row back: "
                     f"{anon:.0f} MB anonymous + {file:.0f} MB file pages")
    return lines


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--t-stop", type=float, default=None, help="stop time of (b) and (c) (default: the scenario's)")
    ap.add_argument("--repeat", type=int, default=3, help="repetitions of (b) and (c)")
    ap.add_argument("--python-t-stop", type=float, default=None, help="stop time of (a) (default: --t-stop)")
    ap.add_argument("--python-repeat", type=int, default=None, help="repetitions of (a) (default: --repeat)")
    ap.add_argument("--toy-steps", type=int, default=1_000_000, help="communication steps of the toy-FMU run")
    ap.add_argument("--memory", action="store_true",
                    help="also measure peak RSS of a run recording every step, in memory and streamed to disk")
    ap.add_argument("--memory-child", choices=("memory", "stream"), help=argparse.SUPPRESS)
    ap.add_argument("--smoke", action="store_true",
                    help="a few seconds: every part on short runs (0.02 s, one repetition, 20 000 toy steps, "
                         "--memory on 0.02 s); the figures only show that it works")
    args = ap.parse_args(argv)
    if args.smoke:
        args.t_stop, args.repeat, args.python_t_stop, args.toy_steps, args.memory = 0.02, 1, 0.01, 20_000, True
    return args


def _fast_and_c(run, scenario, fmus, t_stop: float, steps: int, repeat: int, tmp: Path):
    """(b) and (c) alternately, so that a change of the machine's load hits both alike; the first
    (b) run's parameters in effect initialise (c), and its result is (c)'s check (an exit when
    they differ in any bit).  Returns (b)'s last result, its loop and wall times, its plans,
    (c)'s times, the recorded names, the largest relative deviation and the differing values."""
    from cosim.experiments.experiment import model_spec
    from cosim.experiments.scenarios import loop_connections
    from cosim.master.fastloop import advance_fast
    from cosim.registry import PLANT

    baseline = Baseline(model_spec(PLANT.identifier), model_spec(run.controller), tmp)
    fast, fast_wall, plans, secs = [], [], [], []
    for r in range(repeat):
        res_fast, loop_s, wall = run_master(advance_fast, run, scenario, fmus, t_stop, plans)
        fast.append(loop_s)
        fast_wall.append(wall)
        if r == 0:
            record = list(res_fast.signals)
            baseline.init(res_fast.metadata["parameters_in_effect"], loop_connections(), record, scenario.h)
        times, rows, s = baseline.run(0.0, scenario.h, steps, scenario.record_every)
        secs.append(s)
    np.testing.assert_array_equal(times, res_fast.time)
    ref = np.column_stack([res_fast[s] for s in record])
    scale = np.maximum(np.max(np.abs(ref), axis=0), 1e-300)
    dev = np.max(np.abs(rows - ref) / scale)
    n_bits = int(np.sum(rows != ref))
    baseline.close()
    if n_bits:
        raise SystemExit(f"(c) differs from (b) in {n_bits} values (max relative {dev:.3g}): the plain C "
                         "loop no longer does the FMUs' arithmetic, so it no longer measures the same work; "
                         "update it to the runtime's calls (fmu_src/c/fmu_runtime.c)")
    return res_fast, fast, fast_wall, plans, secs, record, len(rows), dev, n_bits


def main(argv: list[str] | None = None) -> int:
    args = _arguments(argv)
    if args.memory_child:
        return memory_child(args.memory_child, args.t_stop or 10.0)

    import cosim.master.cosimulation as master
    from cosim.experiments.experiment import build_fmus
    from cosim.experiments.scenarios import ARNN_DIST, get_scenario
    from cosim.registry import PLANT

    scenario, run = get_scenario("fig4"), ARNN_DIST
    t_stop = args.t_stop or scenario.t_stop
    t_py = args.python_t_stop or t_stop
    rep_py = args.python_repeat or args.repeat
    fmus = build_fmus([PLANT.identifier, run.controller])
    steps = round(t_stop / scenario.h)
    steps_py = round(t_py / scenario.h)
    print(f"scenario fig4, run {run.key}: h = {scenario.h:g} s, record_every = {scenario.record_every}, "
          f"gauss-seidel; (b), (c): t_stop = {t_stop:g} s ({steps} steps) x {args.repeat}; "
          f"(a): t_stop = {t_py:g} s ({steps_py} steps) x {rep_py}")

    with tempfile.TemporaryDirectory(prefix="cosim_speed_") as tmp:
        res_fast, fast, fast_wall, plans, secs, record, n_rows, dev, n_bits = _fast_and_c(
            run, scenario, fmus, t_stop, steps, args.repeat, Path(tmp))
        py, py_wall = [], []
        for _ in range(rep_py):
            res_py, loop_s, wall = run_master(master.advance, run, scenario, fmus, t_py)
            py.append(loop_s)
            py_wall.append(wall)
        n = len(res_py)
        same = np.array_equal(res_py.time, res_fast.time[:n]) and all(
            np.array_equal(res_py[s], res_fast[s][:n]) for s in record)
        stub_fast, stub_py = master_only(plans[0], Path(tmp), steps, min(steps, 200_000), args.repeat)

    a = statistics.median(py) * steps / steps_py  # scaled to the (b), (c) run length if shorter
    b = statistics.median(fast)
    c = statistics.median(secs)
    n_fmus = 2
    overhead = (b - c) / (steps * n_fmus) * 1e6
    toy = toy_overhead(args.toy_steps, args.repeat)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    us = lambda s, k=steps: s / k * 1e6  # noqa: E731
    print(f"(a) python loop: {statistics.median(py):8.3f} s  ({us(statistics.median(py), steps_py):6.2f} us/step; "
          f"run() wall {statistics.median(py_wall):.3f} s)  [{', '.join(f'{x:.3f}' for x in py)}]")
    print(f"(b) fast path:   {b:8.3f} s  ({us(b):6.2f} us/step; run() wall {statistics.median(fast_wall):.3f} s)  "
          f"[{', '.join(f'{x:.3f}' for x in fast)}]")
    print(f"(c) plain C:     {c:8.3f} s  ({us(c):6.2f} us/step)  [{', '.join(f'{x:.3f}' for x in secs)}]")
    print(f"(a) == (b) bit for bit over the first {n} rows: {same}")
    print(f"(c) vs (b): times equal; {len(record)} signals x {n_rows} rows, max |c - b| / max|b| = {dev:.3g} "
          f"({n_bits} values differ in any bit)")
    print(f"fast path on the toy FMUs: {toy:.3f} us per FMU-step ({args.toy_steps} steps, master + FMI runtime, "
          "nearly no model work)")
    print(f"master alone (no-op fmi2 functions, same plan): fast path {stub_fast:.3f} us per FMU-step, "
          f"Python loop {stub_py:.3f} us per FMU-step")
    print(f"the gap per FMU-step: master {stub_fast:.3f} us + FMU runtime (FMI layer) {overhead - stub_fast:.3f} us")
    figures = {"python_us": f"{us(statistics.median(py), steps_py):.2f}", "fast_us": f"{us(b):.2f}",
               "c_us": f"{us(c):.2f}", "fast_c": f"{b / c:.2f}", "python_c": f"{a / c:.2f}",
               "overhead_us": f"{overhead:.2f}", "master_us": f"{stub_fast:.3f}",
               "fmi_layer_us": f"{overhead - stub_fast:.3f}", "toy_us": f"{toy:.3f}", "steps": str(steps),
               "peak_rss_MB": f"{rss:.0f}"}
    if args.memory:
        print(f"recording every step of the {t_stop:g} s run (record_every = 1), each in a fresh process:")
        for line in memory_table(t_stop, figures):
            print(line)
    print("figures: " + ", ".join(f"{k} = {v}" for k, v in figures.items()))
    print(f"fast/c = {b / c:.2f}, python/c = {a / c:.2f}, overhead = {overhead:.2f} us/FMU-step, "
          f"peak RSS = {rss:.0f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
