/*
 * loop.c -- the co-simulation master's stepping loop in C: cosim.master.cosimulation.advance, statement for
 * statement, over the same pre-resolved value references and buffers, calling the FMUs' FMI
 * functions through their function pointers: fmi2GetReal/fmi2SetReal/fmi2DoStep of an FMI 2.0
 * FMU, fmi3GetFloat64/fmi3SetFloat64/fmi3DoStep of an FMI 3.0 one (whose value references name
 * arrays: a transfer reads or writes the arrays it names, straight into the master's buffer when
 * they are its values in order, else through the arrays' buffer tmp and the picks).
 *
 * At each communication point k (t_k = t0 + k h from the integer k):
 *   1. the exchange: ops[0..n_ops), each an fmi2GetReal into a slice of an input buffer or an
 *      fmi2SetReal of an instance's whole input buffer; any status > fmi2Warning stops;
 *      from k = stats_from on, every input value's window statistics are updated (total variation,
 *      sum of squares, max |v|, last value, count; and max |v| over the whole run: six doubles
 *      per value at stats + 6 off) when a window is set (stats_from <= n_steps), and, when
 *      at_limit is set, the count of points with |v| >= limits[off] (at_limit[off]);
 *   2. at a recording point (k a multiple of record_every, or k = n_steps): every connected value
 *      must satisfy |v| < bound (instances in order), then per recorded segment fmi2GetReal of its
 *      variables and their status (a segment without fn is a view of the values an input buffer
 *      received in this exchange: nothing to call), |v| < bound, copy into rows[j, col:col+n];
 *      then times[j] = t_k and only then n_rows = j + 1 (a stop leaves the row uncounted);
 *   3. unless k = n_steps: fmi2DoStep(t_k, h, fmi2True) for every instance in order.
 * A failed check sets *stop and returns 1 (the Python side turns it into cosim.master.cosimulation.Stop).
 *
 * Built by cosim/master/fastloop/build.py with gcc -O2 -fPIC -shared -ffp-contract=off: no fused
 * multiply-add, so t0 + k h rounds exactly as in Python.
 */
#include <math.h>
#include <stddef.h>

typedef int (*fl_get_real)(void *c, const unsigned int *vr, size_t nvr, double *value);
typedef int (*fl_set_real)(void *c, const unsigned int *vr, size_t nvr, const double *value);
typedef int (*fl_do_step)(void *c, double t, double h, int no_set_prior);
typedef int (*fl3_get)(void *c, const unsigned int *vr, size_t nvr, double *value, size_t n_values);
typedef int (*fl3_set)(void *c, const unsigned int *vr, size_t nvr, const double *value, size_t n_values);
typedef int (*fl3_do_step)(void *c, double t, double h, _Bool no_set_prior, _Bool *event,
                           _Bool *terminate, _Bool *early, double *last);

/* what Stop.reason / Stop.call mean; the Python side holds the matching name tables */
enum { FL_FMI_STATUS = 0, FL_NON_FINITE = 1, FL_BOUND = 2 };
enum { FL_CALL_NONE = 0, FL_CALL_GET = 1, FL_CALL_SET = 2, FL_CALL_DO_STEP = 3 };

/* one read or write of an instance's values: n values of buf.  FMI 2.0: vr[0..n) are theirs.
   FMI 3.0: vr[0..n_vr) name arrays of n_values elements, which are buf itself (tmp NULL) or
   tmp, in which buf's value i is element picks[i] */
typedef struct {
    int version;
    void *fn;
    void *component;
    const unsigned int *vr;
    size_t n_vr;
    double *buf;
    size_t n;
    size_t n_values;
    double *tmp;
    const long long *picks;
} fl_xfer;

/* one exchange operation: kind FL_CALL_GET (transfer into buf) or FL_CALL_SET (set buf) */
typedef struct {
    int kind;
    int instance;
    fl_xfer x;
} fl_op;

/* recorded variables of one instance, read with fn (NULL: buf is a view of the values an input
   buffer received), and the first column they fill */
typedef struct {
    int instance;
    fl_xfer x;
    long long col;
} fl_rec;

/* the input buffer of one instance, checked at recording points; its values' window statistics
   start at row `off` of the plan's stats */
typedef struct {
    int instance;
    size_t n;
    const double *buf;
    long long off;
} fl_input;

typedef struct {
    int n_ops;
    const fl_op *ops;
    int n_fmus;
    void *const *do_step;
    const int *versions;   /* of each FMU: 2 or 3 */
    void *const *components;
    int n_inputs;
    const fl_input *inputs;
    int n_rec;
    const fl_rec *rec;
    double t0, h, bound;
    long long n_steps, record_every;
    double *times;
    double *rows;
    long long n_cols;
    long long n_rows;
    long long stats_from;
    double *stats;
    const double *limits; /* per input value: the |v| counted in at_limit (NULL: no count) */
    double *at_limit;
} fl_plan;

typedef struct {
    long long k;
    int reason;
    int instance;
    int call;
    int status;
    int op; /* index into ops of a failed exchange call, else -1 */
} fl_stop;

static int fl_stopped(fl_stop *stop, long long k, int reason, int instance, int call, int status,
                  int op)
{
    stop->op = op;
    stop->k = k;
    stop->reason = reason;
    stop->instance = instance;
    stop->call = call;
    stop->status = status;
    return 1;
}

/* 0 if every |v[i]| < bound; else FL_NON_FINITE if any v[i] is not finite, else FL_BOUND
   (the same classification as np.all(np.abs(v) < bound) then np.all(np.isfinite(v))) */
static int fl_check(const double *v, size_t n, double bound)
{
    size_t i;
    int out = 0;
    for (i = 0; i < n; i++) {
        if (!(fabs(v[i]) < bound)) out = 1;
    }
    if (!out) return 0;
    for (i = 0; i < n; i++) {
        if (!isfinite(v[i])) return FL_NON_FINITE;
    }
    return FL_BOUND;
}

/* A transfer through the arrays' buffer (FMI 3.0, references that are not whole arrays in
   order): read, then pick; or place, then write. */
static int fl_gathered(const fl_xfer *x, int kind)
{
    size_t m;
    int st;
    if (kind != FL_CALL_GET) {
        for (m = 0; m < x->n; m++) x->tmp[x->picks[m]] = x->buf[m];
        return ((fl3_set)x->fn)(x->component, x->vr, x->n_vr, x->tmp, x->n_values);
    }
    st = ((fl3_get)x->fn)(x->component, x->vr, x->n_vr, x->tmp, x->n_values);
    if (st <= 1) {
        for (m = 0; m < x->n; m++) x->buf[m] = x->tmp[x->picks[m]];
    }
    return st;
}

/* One transfer.  fmi2GetReal and fmi2SetReal take the same arguments, and so do fmi3GetFloat64
   and fmi3SetFloat64: a direct transfer is one call whatever its kind. */
static inline int fl_transfer(const fl_xfer *x, int kind)
{
    if (x->version == 2) return ((fl_get_real)x->fn)(x->component, x->vr, x->n, x->buf);
    if (x->tmp == NULL) return ((fl3_get)x->fn)(x->component, x->vr, x->n_vr, x->buf, x->n_values);
    return fl_gathered(x, kind);
}

int fl_advance(fl_plan *p, long long k_begin, long long k_end, fl_stop *stop)
{
    const double t0 = p->t0, h = p->h, bound = p->bound;
    const long long n_steps = p->n_steps, every = p->record_every;
    const int stats_on = p->stats_from <= n_steps, n_ops = p->n_ops, n_fmus = p->n_fmus;
    const fl_op *const ops = p->ops;
    long long k, phase = k_begin % every;  /* k mod every, kept by a counter */
    int i, why;
    int st;

    for (k = k_begin; k < k_end; k++, phase = (phase + 1 == every) ? 0 : phase + 1) {
        for (i = 0; i < n_ops; i++) {
            st = fl_transfer(&ops[i].x, ops[i].kind);
            if (st > 1) return fl_stopped(stop, k, FL_FMI_STATUS, ops[i].instance, ops[i].kind, st, i);
        }
        if (stats_on) {  /* the same operations, in the same order, as the Python loop */
            for (i = 0; i < p->n_inputs; i++) {
                const fl_input *in = &p->inputs[i];
                size_t m;
                for (m = 0; m < in->n; m++) {
                    double *w = p->stats + 6 * (in->off + (long long)m);
                    const double v = in->buf[m];
                    if (fabs(v) > w[5]) w[5] = fabs(v);
                    if (k >= p->stats_from) {
                        if (k > p->stats_from) w[0] += fabs(v - w[3]);
                        w[1] += v * v;
                        if (fabs(v) > w[2]) w[2] = fabs(v);
                        w[3] = v;
                        w[4] += 1.0;
                        if (p->at_limit && fabs(v) >= p->limits[in->off + (long long)m])
                            p->at_limit[in->off + (long long)m] += 1.0;
                    }
                }
            }
        }
        if (phase == 0 || k == n_steps) {
            long long j = p->n_rows;
            double *row = p->rows + j * p->n_cols;
            for (i = 0; i < p->n_inputs; i++) {
                const fl_input *in = &p->inputs[i];
                why = fl_check(in->buf, in->n, bound);
                if (why) return fl_stopped(stop, k, why, in->instance, FL_CALL_NONE, 0, -1);
            }
            for (i = 0; i < p->n_rec; i++) {
                const fl_rec *r = &p->rec[i];
                size_t m;
                if (r->x.fn) {  /* else: a view of the values an input buffer received */
                    st = fl_transfer(&r->x, FL_CALL_GET);
                    if (st > 1) return fl_stopped(stop, k, FL_FMI_STATUS, r->instance, FL_CALL_GET, st, -1);
                }
                why = fl_check(r->x.buf, r->x.n, bound);
                if (why) return fl_stopped(stop, k, why, r->instance, FL_CALL_NONE, 0, -1);
                for (m = 0; m < r->x.n; m++) row[r->col + (long long)m] = r->x.buf[m];
            }
            p->times[j] = t0 + (double)k * h;
            p->n_rows = j + 1;
        }
        if (k < n_steps) {
            const double t = t0 + (double)k * h;
            for (i = 0; i < n_fmus; i++) {
                if (p->versions[i] == 2) {
                    st = ((fl_do_step)p->do_step[i])(p->components[i], t, h, 1);
                } else {
                    _Bool event, terminate, early;
                    double last;
                    st = ((fl3_do_step)p->do_step[i])(p->components[i], t, h, 1, &event, &terminate,
                                                      &early, &last);
                }
                if (st > 1) return fl_stopped(stop, k, FL_FMI_STATUS, i, FL_CALL_DO_STEP, st, -1);
            }
        }
    }
    return 0;
}

/* sizes and field offsets, so that the Python side can check its ctypes mirror of these structures
   against what this compiler laid out (cosim/master/fastloop/binding.py: LAYOUT) */
size_t fl_layout(int what)
{
    switch (what) {
    case 0: return sizeof(fl_op);
    case 1: return offsetof(fl_op, x) + offsetof(fl_xfer, picks);
    case 2: return sizeof(fl_rec);
    case 3: return offsetof(fl_rec, col);
    case 4: return sizeof(fl_input);
    case 5: return sizeof(fl_plan);
    case 6: return offsetof(fl_plan, t0);
    case 7: return offsetof(fl_plan, n_rows);
    case 8: return sizeof(fl_stop);
    case 9: return offsetof(fl_stop, op);
    case 10: return offsetof(fl_plan, stats);
    case 11: return offsetof(fl_input, off);
    case 12: return offsetof(fl_plan, components);
    case 13: return offsetof(fl_plan, at_limit);
    default: return 0;
    }
}
