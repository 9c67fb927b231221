/*
 * fmu_runtime.c -- instance life cycle, logging, lazy evaluation, the communication step (RK4 or
 * explicit Euler internal steps) and the FMU state snapshot with its serialised form.
 * Model-independent: the model is FMU_MODEL.  Nothing here is specific to FMI 2.0 beyond the
 * types of fmi2Functions.h; the entry points are in fmi2_functions.c.
 */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmu_runtime.h"

const char *const FMU_LOG_CATEGORY_NAMES[LOG_N_CATEGORIES] = {
    "logStatusError", "logStatusWarning", "logCalls", "logStep"
};

/* Copy text into out with every '%' doubled: the logger treats its message as a printf format,
   and a logger that cannot read variadic arguments (a ctypes callback) then still prints the
   text itself. */
void fmu_escape_percent(const char *text, char *out, size_t size)
{
    size_t i = 0;
    for (; *text != '\0' && i + 2 < size; text++) {
        if (*text == '%') out[i++] = '%';
        out[i++] = *text;
    }
    out[i] = '\0';
}

void fmu_log_message(const fmu_instance *inst, fmi2Status status, fmu_log_category cat,
                     const char *fmt, ...)
{
    char message[1024], escaped[2048];
    va_list ap;
    if (inst == NULL || inst->cb.logger == NULL || !inst->log_on[cat]) {
        return;
    }
    va_start(ap, fmt);
    vsnprintf(message, sizeof message, fmt, ap);
    va_end(ap);
    fmu_escape_percent(message, escaped, sizeof escaped);
    inst->cb.logger(inst->cb.componentEnvironment, inst->instance_name, status,
                    FMU_LOG_CATEGORY_NAMES[cat], escaped);
}


/* ------------------------------------------------------------------------------------------ */
/* Instance                                                                                   */
/* ------------------------------------------------------------------------------------------ */

static size_t at_least_one(size_t n) { return n > 0 ? n : 1; }

static size_t n_doubles(void)
{
    const fmu_model *m = &FMU_MODEL;
    return m->n_p + m->n_u + m->n_x      /* snapshot p, u, x */
         + m->n_c + m->n_out + m->n_loc  /* c, y_out, y_loc */
         + m->n_x + m->n_k1              /* xdot, k1 */
         + 3 * m->n_x                    /* internal step scratch */
         + 2 * m->n_x + m->n_u + m->n_p + m->n_y;  /* directional derivative seeds, results */
}

/* Where the value of each value reference lives (p and u stay at their addresses: fmu_snapshot_copy
   copies values, not pointers; x is read through s.x, which a step swaps), what reading it needs
   evaluated and how it may be set. */
static void fill_value_table(fmu_instance *inst)
{
    const fmu_model *m = &FMU_MODEL;
    size_t i;
    for (i = 0; i < m->n_vars; i++) {
        const fmu_variable *v = &m->vars[i];
        double *where = NULL;
        int state = 0;
        unsigned access = 0;
        switch (v->kind) {
        case FMU_PARAMETER: where = inst->s.p + v->index; access = FMU_SET_OK; break;
        case FMU_INPUT: where = inst->s.u + v->index; access = FMU_SET_OK | FMU_SET_INPUT; break;
        case FMU_STATE: state = v->index; break;
        case FMU_MAX_STEP: where = &inst->s.max_internal_step; access = FMU_SET_OK; break;
        case FMU_INTEGRATOR: where = &inst->s.integrator; access = FMU_SET_OK; break;
        case FMU_DERIVATIVE: where = inst->xdot + v->index; access = FMU_VALID_XDOT; break;
        case FMU_OUTPUT: {
            const fmu_output_source *src = &m->y_source[v->index];
            switch (src->from) {
            case FMU_FROM_STATE: state = src->index; break;
            case FMU_FROM_INPUT: where = inst->s.u + src->index; break;
            case FMU_FROM_OUT: where = inst->y_out + src->index; access = FMU_VALID_OUT; break;
            default: where = inst->y_loc + src->index; access = FMU_VALID_LOC; break;
            }
            break;
        }
        default: break;
        }
        if ((access & FMU_SET_OK) && v->kind != FMU_INPUT && !v->tunable) access |= FMU_SET_FIXED;
        if ((access & FMU_SET_OK) && (v->has_lower || v->has_upper || v->kind == FMU_INTEGRATOR)) {
            access |= FMU_SET_CHECK;
        }
        inst->value_of[i] = where;
        inst->state_index[i] = state;
        inst->access[i] = access;
    }
}

fmu_instance *fmu_instance_new(const char *name, const fmi2CallbackFunctions *cb,
                               const fmu_api_names *api)
{
    const fmu_model *m = &FMU_MODEL;
    const fmu_work_size *ws = &m->work_size;
    fmu_instance *inst;
    double *d;
    size_t len = strlen(name);
    unsigned char *wb;

    inst = (fmu_instance *)cb->allocateMemory(1, sizeof(fmu_instance));
    if (inst == NULL) {
        return NULL;
    }
    inst->cb = *cb;
    inst->api = api;
    inst->instance_name = (char *)cb->allocateMemory(len + 1, 1);
    d = (double *)cb->allocateMemory(at_least_one(n_doubles()), sizeof(double));
    inst->work_block = cb->allocateMemory(1, at_least_one(ws->n_arg * sizeof(double *)
                                                          + ws->n_res * sizeof(double *)
                                                          + m->n_vars * sizeof(double *)
                                                          + ws->n_iw * sizeof(fmu_int)
                                                          + ws->n_w * sizeof(double)
                                                          + m->n_vars * sizeof(unsigned)
                                                          + m->n_vars * sizeof(int)));
    if (inst->instance_name == NULL || d == NULL || inst->work_block == NULL) {
        if (inst->instance_name) cb->freeMemory(inst->instance_name);
        if (d) cb->freeMemory(d);
        if (inst->work_block) cb->freeMemory(inst->work_block);
        cb->freeMemory(inst);
        return NULL;
    }
    memcpy(inst->instance_name, name, len + 1);
    inst->s.p = d;
    inst->s.u = inst->s.p + m->n_p;
    inst->s.x = inst->s.u + m->n_u;
    inst->c = inst->s.x + m->n_x;
    inst->y_out = inst->c + m->n_c;
    inst->y_loc = inst->y_out + m->n_out;
    inst->xdot = inst->y_loc + m->n_loc;
    inst->k1 = inst->xdot + m->n_x;
    inst->xa = inst->k1 + m->n_k1;
    inst->xb = inst->xa + m->n_x;
    inst->ks = inst->xb + m->n_x;
    inst->seed = inst->ks + m->n_x;
    /* work arrays: pointers first (largest alignment), then integers, then doubles */
    wb = (unsigned char *)inst->work_block;
    inst->work.arg = (const double **)(void *)wb;
    wb += ws->n_arg * sizeof(double *);
    inst->work.res = (double **)(void *)wb;
    wb += ws->n_res * sizeof(double *);
    inst->value_of = (double **)(void *)wb;
    wb += m->n_vars * sizeof(double *);
    inst->work.iw = (fmu_int *)(void *)wb;
    wb += ws->n_iw * sizeof(fmu_int);
    inst->work.w = (double *)(void *)wb;
    wb += ws->n_w * sizeof(double);
    inst->access = (unsigned *)(void *)wb;
    wb += m->n_vars * sizeof(unsigned);
    inst->state_index = (int *)(void *)wb;
    fill_value_table(inst);
    return inst;
}

void fmu_instance_free(fmu_instance *inst)
{
    fmi2CallbackFreeMemory free_memory = inst->cb.freeMemory;
    free_memory(inst->s.p);
    free_memory(inst->work_block);
    free_memory(inst->instance_name);
    free_memory(inst);
}

void fmu_instance_reset(fmu_instance *inst)
{
    const fmu_model *m = &FMU_MODEL;
    size_t i;
    for (i = 0; i < m->n_vars; i++) {
        const fmu_variable *v = &m->vars[i];
        if (v->kind == FMU_PARAMETER) inst->s.p[v->index] = v->start;
        else if (v->kind == FMU_INPUT) inst->s.u[v->index] = v->start;
    }
    inst->s.owner = &FMU_MODEL;
    inst->s.machine_state = ST_INSTANTIATED;
    inst->s.stop_time_defined = 0;
    inst->s.start_time = 0.0;
    inst->s.stop_time = 0.0;
    inst->s.t_base = 0.0;
    inst->s.h_current = 0.0;
    inst->s.k = 0;
    inst->s.last_successful_time = 0.0;
    inst->s.max_internal_step = m->default_max_internal_step;
    inst->s.integrator = FMU_INTEGRATOR_RK4;
    inst->n_for_h = 0.0;
    inst->n_for_max_step = 0.0;
    inst->n_internal = 1;
    memset(inst->s.x, 0, m->n_x * sizeof(double));
    fmu_touch(inst);
}

void fmu_touch(fmu_instance *inst)
{
    inst->valid = 0;
    inst->k1_valid = 0;
}

void fmu_touch_inputs(fmu_instance *inst)
{
    inst->valid &= FMU_VALID_PARAM;
    inst->k1_valid = 0;
}

/* c = (c_p, c_u) up to date: c_p = param(p) if a parameter changed, c_u = hold(u, p, c_p) if an
   input or a parameter changed. */
static int update_held(fmu_instance *inst)
{
    const fmu_model *m = &FMU_MODEL;
    if (!(inst->valid & FMU_VALID_PARAM)) {
        if (m->param(inst->s.p, inst->c, &inst->work)) return 1;
        inst->valid |= FMU_VALID_PARAM;
    }
    if (!(inst->valid & FMU_VALID_HOLD)) {
        if (m->n_c > m->n_c_p
            && m->hold(inst->s.u, inst->s.p, inst->c, inst->c + m->n_c_p, &inst->work)) {
            return 1;
        }
        inst->valid |= FMU_VALID_HOLD;
    }
    return 0;
}

int fmu_evaluate(fmu_instance *inst, unsigned need)
{
    const fmu_model *m = &FMU_MODEL;
    const double *x = inst->s.x, *u = inst->s.u, *p = inst->s.p;
    unsigned missing;
    double t;
    if ((inst->s.machine_state & (ST_INSTANTIATED | ST_INITIALIZATION_MODE))
        && !(inst->valid & FMU_VALID_X0)) {
        /* before initialisation the states follow the parameters: x = x0(p) */
        if (m->initial_state(inst->s.p, inst->s.x, &inst->work)) return 1;
        inst->valid = (inst->valid & (FMU_VALID_HOLD | FMU_VALID_PARAM)) | FMU_VALID_X0;
        inst->k1_valid = 0;
    }
    missing = need & ~inst->valid;
    if (missing == 0) return 0;
    if (update_held(inst)) return 1;
    t = fmu_time(inst);
    if (missing & FMU_VALID_OUT) {
        if (m->out(t, x, u, p, inst->c, inst->y_out, inst->k1, &inst->work)) return 1;
        inst->valid |= FMU_VALID_OUT;
        inst->k1_valid = m->n_k1 > 0;
    }
    if (missing & FMU_VALID_LOC) {
        if (m->loc(t, x, u, p, inst->c, inst->y_loc, &inst->work)) return 1;
        inst->valid |= FMU_VALID_LOC;
    }
    if (missing & FMU_VALID_XDOT) {
        if (m->f(t, x, u, p, inst->c, inst->xdot, &inst->work)) return 1;
        inst->valid |= FMU_VALID_XDOT;
    }
    return 0;
}

fmi2Status fmu_check_parameters(fmu_instance *inst, const char *function)
{
    const fmu_model *m = &FMU_MODEL;
    size_t i;
    for (i = 0; i < m->n_vars; i++) {
        const fmu_variable *v = &m->vars[i];
        double value;
        if (v->kind == FMU_PARAMETER) value = inst->s.p[v->index];
        else if (v->kind == FMU_INPUT) value = inst->s.u[v->index];
        else if (v->kind == FMU_MAX_STEP) value = inst->s.max_internal_step;
        else if (v->kind == FMU_INTEGRATOR) value = inst->s.integrator;
        else continue;
        if (!fmu_accepts(v, value)) {
            fmu_log(inst, fmi2Error, LOG_STATUS_ERROR,
                    "%s: variable %s (vr %u) = %.16g is not accepted: the value must be %s",
                    function, v->name, (unsigned)i, value, v->range);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Communication step                                                                         */
/* ------------------------------------------------------------------------------------------ */

/* Whether every v[i] is finite.  A double is not finite exactly when its exponent bits are all
   ones, and then (bits & EXP) + 2^52 has its top bit set; integer operations only, which the
   compiler can vectorise (isfinite is a compare and a branch per value). */
static int all_finite(const double *v, size_t n)
{
    unsigned long long acc = 0, bits;
    size_t i;
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC unroll 4
#endif
    for (i = 0; i < n; i++) {
        memcpy(&bits, v + i, sizeof bits);
        acc |= (bits & 0x7ff0000000000000ULL) + 0x0010000000000000ULL;
    }
    return (acc >> 63) == 0;
}

/* Largest number of internal steps one doStep may take (guards against a hang on a tiny
   max_internal_step): 1e8 steps. */
#define FMU_MAX_INTERNAL_STEPS 100000000.0

#if defined(__GNUC__)
#define FMU_NOINLINE __attribute__((noinline))
#else
#define FMU_NOINLINE
#endif

/* The internal step count N = ceil(h / max_internal_step) of a new (h, max_internal_step), kept
   for the next step; 0 (logged as an error) if it would exceed FMU_MAX_INTERNAL_STEPS.  Apart
   from fmu_do_step, so the step of an unchanged h costs no set-up for it. */
static FMU_NOINLINE long long internal_step_count(fmu_instance *inst, double h)
{
    double ratio = h / inst->s.max_internal_step;
    long long N;
    if (!(ratio <= FMU_MAX_INTERNAL_STEPS)) {
        fmu_log(inst, fmi2Error, LOG_STATUS_ERROR,
                "%s: communicationStepSize / max_internal_step = %g / %g needs more "
                "than %.0f internal steps; increase max_internal_step",
                inst->api->do_step, h, inst->s.max_internal_step, FMU_MAX_INTERNAL_STEPS);
        return 0;
    }
    N = (long long)ceil(ratio * (1.0 - 8.0 * DBL_EPSILON));
    if (N < 1) N = 1;
    inst->n_for_h = h;
    inst->n_for_max_step = inst->s.max_internal_step;
    inst->n_internal = N;
    return N;
}

static void log_step_rejected(const fmu_instance *inst, long long j, long long N, double tj,
                              double t0)
{
    fmu_log(inst, fmi2Discard, LOG_STATUS_ERROR,
            "%s: the state became non-finite (or the model evaluation failed) "
            "in internal step %lld of %lld at t = %.16g; the step from t = %.16g is "
            "rejected and the state before it kept (%s = %.16g). "
            "Check the inputs and parameters, or reduce the step",
            inst->api->do_step, j + 1, N, tj, t0, inst->api->last_successful_time, t0);
}

/* The N internal steps of dt = h / N from the state at t0 of a model with states, c = (c_p, c_u)
   up to date: fmi2OK with the new state in s.x, or fmi2Discard (logged) with s.x untouched. */
static FMU_NOINLINE fmi2Status internal_steps(fmu_instance *inst, double t0, double h, long long N)
{
    const fmu_model *m = &FMU_MODEL;
    const size_t n = m->n_x;
    const double *u = inst->s.u, *p = inst->s.p;
    const fmu_work *w = &inst->work;
    const int euler = inst->s.integrator == FMU_INTEGRATOR_EULER;
    const double dt = h / (double)N;
    const double half = 0.5 * dt, sixth = dt / 6.0;
    double *xa = inst->xa, *xb = inst->xb, *ks = inst->ks;
    double *xc = inst->s.x;
    long long j;
    size_t i;
    for (j = 0; j < N; j++) {
        double tj = t0 + (double)j * dt;
        double *xn = (j & 1) ? xb : xa;
        const int first = j == 0 && inst->k1_valid;
        int fail;
        if (!euler) {
            fail = first ? m->rk4k(tj, xc, u, p, inst->c, inst->k1, dt, half, sixth, xn, w)
                         : m->rk4(tj, xc, u, p, inst->c, dt, half, sixth, xn, w);
        } else {
            const double *k = inst->k1;
            fail = 0;
            if (!first || !m->k1_is_xdot) {
                fail = m->f(tj, xc, u, p, inst->c, ks, w);
                k = ks;
            }
            for (i = 0; i < n; i++) xn[i] = xc[i] + dt * k[i];
        }
        if (fail || !all_finite(xn, n)) {
            log_step_rejected(inst, j, N, tj, t0);
            return fmi2Discard;
        }
        xc = xn;
    }
    /* the new state's buffer becomes the state, the old state's buffer scratch */
    if (xc == xa) inst->xa = inst->s.x;
    else inst->xb = inst->s.x;
    inst->s.x = xc;
    return fmi2OK;
}

/* The internal steps of a model with states (internal_steps), c = (c_p, c_u) brought up to date
   first; one RK4 step (N = 1, the usual co-simulation step) is taken here with less set-up, the
   same step internal_steps takes for j = 0.  Apart from fmu_do_step, so a model without states
   does not pay for its set-up. */
static FMU_NOINLINE fmi2Status integrate(fmu_instance *inst, double t0, double h, long long N)
{
    const fmu_model *m = &FMU_MODEL;
    if ((~inst->valid & (FMU_VALID_HOLD | FMU_VALID_PARAM)) && update_held(inst)) {
        fmu_log(inst, fmi2Discard, LOG_STATUS_ERROR,
                "%s: the model evaluation failed at t = %.16g; the step is "
                "rejected and the state before it kept (%s = %.16g)",
                inst->api->do_step, t0, inst->api->last_successful_time, t0);
        return fmi2Discard;
    }
    if (N != 1 || inst->s.integrator == FMU_INTEGRATOR_EULER) {
        return internal_steps(inst, t0, h, N);
    } else {
        const double dt = h / (double)N;
        const double half = 0.5 * dt, sixth = dt / 6.0;
        const double tj = t0 + 0.0 * dt;
        double *xc = inst->s.x, *xn = inst->xa;
        const int fail = inst->k1_valid
            ? m->rk4k(tj, xc, inst->s.u, inst->s.p, inst->c, inst->k1, dt, half, sixth, xn,
                      &inst->work)
            : m->rk4(tj, xc, inst->s.u, inst->s.p, inst->c, dt, half, sixth, xn, &inst->work);
        if (fail || !all_finite(xn, m->n_x)) {
            log_step_rejected(inst, 0, N, tj, t0);
            return fmi2Discard;
        }
        inst->xa = xc;
        inst->s.x = xn;
        return fmi2OK;
    }
}

/*
 * Integrate x' = f(t, x, u, p) over [t0, t0 + h] with u held, by N = ceil(h / max_internal_step)
 * equal internal steps of dt = h / N (N is computed with a relative guard of a few ulps so
 * that h = 10 * max_internal_step gives N = 10, not 11; it is kept for the next step of the same
 * h and max_internal_step).  Internal times are t0 + j * dt from the integer count j.  The rule is
 * the runtime parameter integrator: classical RK4 (FMU_INTEGRATOR_RK4, one call of the model's
 * rk4 per internal step; the first one's rk4k takes k1 from the output evaluation at t0 when the
 * master read the outputs there: the first stage f of the staged rule, or the time-t values of
 * a closed-form step) or explicit Euler (FMU_INTEGRATOR_EULER: x + dt * f(tj, x, u, p), in the
 * same way with k1 when it is f, k1_is_xdot).  A model without states only advances its time.  The new state replaces x only if
 * every internal step succeeded and every value is finite; otherwise the pre-step state is kept
 * and fmi2Discard returned (the step "failed": the master can read fmi2LastSuccessfulTime,
 * restore an FMU state or terminate).
 */
fmi2Status fmu_do_step(fmu_instance *inst, double h)
{
    const double t0 = fmu_time(inst);
    long long N;

    if (h == inst->n_for_h && inst->s.max_internal_step == inst->n_for_max_step) {
        N = inst->n_internal;
    } else {
        N = internal_step_count(inst, h);
        if (N == 0) return fmi2Error;
    }
    fmu_log(inst, fmi2OK, LOG_STEP, "%s: t = %.16g, h = %.16g: %lld %s steps of %.16g",
            inst->api->do_step, t0, h, N,
            inst->s.integrator == FMU_INTEGRATOR_EULER ? "explicit Euler" : "RK4", h / (double)N);
    if (FMU_MODEL.n_x > 0 && integrate(inst, t0, h, N) != fmi2OK) return fmi2Discard;
    if (h != inst->s.h_current) {
        /* a new communication step size: restart the integer count from the current time */
        inst->s.t_base = t0;
        inst->s.h_current = h;
        inst->s.k = 0;
    }
    inst->s.k += 1;
    inst->s.last_successful_time = fmu_time(inst);
    /* time and state changed; u and p did not, so c = (c_p, c_u) stays */
    inst->valid &= FMU_VALID_HOLD | FMU_VALID_PARAM;
    inst->k1_valid = 0;
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------------ */
/* FMU state                                                                                  */
/* ------------------------------------------------------------------------------------------ */

fmu_snapshot *fmu_snapshot_new(const fmu_instance *inst)
{
    const fmu_model *m = &FMU_MODEL;
    size_t nd = m->n_p + m->n_u + m->n_x;
    fmu_snapshot *snap = (fmu_snapshot *)inst->cb.allocateMemory(
        1, sizeof(fmu_snapshot) + at_least_one(nd) * sizeof(double));
    if (snap == NULL) return NULL;
    snap->owner = &FMU_MODEL;
    snap->p = (double *)(void *)(snap + 1);
    snap->u = snap->p + m->n_p;
    snap->x = snap->u + m->n_u;
    return snap;
}

void fmu_snapshot_free(const fmu_instance *inst, fmu_snapshot *snap)
{
    inst->cb.freeMemory(snap);
}

void fmu_snapshot_copy(const fmu_instance *inst, fmu_snapshot *dst, const fmu_snapshot *src)
{
    const fmu_model *m = &FMU_MODEL;
    double *p = dst->p, *u = dst->u, *x = dst->x;
    (void)inst;
    *dst = *src;
    dst->p = p;
    dst->u = u;
    dst->x = x;
    memcpy(p, src->p, m->n_p * sizeof(double));
    memcpy(u, src->u, m->n_u * sizeof(double));
    memcpy(x, src->x, m->n_x * sizeof(double));
}

/*
 * Serialised layout (native byte order), FMU_BLOB_VERSION 2:
 *   char[8]  tag "ARNNFMUS"
 *   uint32   format version
 *   uint32   total size in bytes
 *   char[48] GUID of the model (zero padded): a blob of another model is refused
 *   uint32   n_p, n_u, n_x
 *   int32    machine state, stop_time_defined
 *   double   start_time, stop_time, t_base, h_current, last_successful_time, max_internal_step,
 *            integrator
 *   int64    k
 *   double   p[n_p], u[n_u], x[n_x]
 *   uint64   FNV-1a checksum of all bytes before it
 */
#define FMU_BLOB_TAG "ARNNFMUS"
#define FMU_BLOB_VERSION 2u
#define FMU_GUID_BYTES 48

static size_t header_size(void)
{
    return 8 + 4 + 4 + FMU_GUID_BYTES + 3 * 4 + 2 * 4 + 7 * 8 + 8;
}

size_t fmu_serialized_size(void)
{
    const fmu_model *m = &FMU_MODEL;
    return header_size() + (m->n_p + m->n_u + m->n_x) * sizeof(double) + 8;
}

static unsigned long long fnv1a(const unsigned char *data, size_t n)
{
    unsigned long long hsh = 14695981039346656037ULL;
    size_t i;
    for (i = 0; i < n; i++) {
        hsh ^= data[i];
        hsh *= 1099511628211ULL;
    }
    return hsh;
}

#define PUT(ptr, value) do { memcpy((ptr), &(value), sizeof(value)); (ptr) += sizeof(value); } while (0)
#define GET(ptr, value) do { memcpy(&(value), (ptr), sizeof(value)); (ptr) += sizeof(value); } while (0)

void fmu_serialize(const fmu_snapshot *snap, unsigned char *out)
{
    const fmu_model *m = &FMU_MODEL;
    unsigned char *q = out;
    unsigned int version = FMU_BLOB_VERSION, size = (unsigned int)fmu_serialized_size();
    unsigned int np = (unsigned int)m->n_p, nu = (unsigned int)m->n_u, nx = (unsigned int)m->n_x;
    char guid[FMU_GUID_BYTES];
    long long k = snap->k;
    int ms = snap->machine_state, std = snap->stop_time_defined;
    unsigned long long sum;

    memset(guid, 0, sizeof guid);
    strncpy(guid, m->guid, sizeof guid - 1);
    memcpy(q, FMU_BLOB_TAG, 8);
    q += 8;
    PUT(q, version);
    PUT(q, size);
    memcpy(q, guid, sizeof guid);
    q += sizeof guid;
    PUT(q, np);
    PUT(q, nu);
    PUT(q, nx);
    PUT(q, ms);
    PUT(q, std);
    PUT(q, snap->start_time);
    PUT(q, snap->stop_time);
    PUT(q, snap->t_base);
    PUT(q, snap->h_current);
    PUT(q, snap->last_successful_time);
    PUT(q, snap->max_internal_step);
    PUT(q, snap->integrator);
    PUT(q, k);
    memcpy(q, snap->p, m->n_p * sizeof(double));
    q += m->n_p * sizeof(double);
    memcpy(q, snap->u, m->n_u * sizeof(double));
    q += m->n_u * sizeof(double);
    memcpy(q, snap->x, m->n_x * sizeof(double));
    q += m->n_x * sizeof(double);
    sum = fnv1a(out, (size_t)(q - out));
    PUT(q, sum);
}

static int valid_snapshot_state(int ms)
{
    return ms == ST_INSTANTIATED || ms == ST_INITIALIZATION_MODE || ms == ST_STEP_COMPLETE
        || ms == ST_STEP_FAILED || ms == ST_STEP_CANCELED || ms == ST_TERMINATED || ms == ST_ERROR;
}

int fmu_deserialize(const unsigned char *blob, size_t size, fmu_snapshot *snap, const char **why)
{
    const fmu_model *m = &FMU_MODEL;
    const unsigned char *q = blob;
    unsigned int version, stored_size, np, nu, nx;
    char guid[FMU_GUID_BYTES], own[FMU_GUID_BYTES];
    unsigned long long sum, expected;
    fmu_snapshot tmp;
    size_t i;
    const size_t body = fmu_serialized_size() - 8;

    if (size < header_size() + 8) { *why = "the blob is shorter than the header (truncated?)"; return 1; }
    if (memcmp(q, FMU_BLOB_TAG, 8) != 0) { *why = "the blob does not start with the format tag ARNNFMUS (not an FMU state of this runtime)"; return 1; }
    q += 8;
    GET(q, version);
    GET(q, stored_size);
    if (version != FMU_BLOB_VERSION) { *why = "the blob has an unknown format version"; return 1; }
    if (stored_size != size) { *why = "the blob size does not match the size it records (truncated or padded)"; return 1; }
    if (size != fmu_serialized_size()) { *why = "the blob size does not fit this model (a state of another model?)"; return 1; }
    memcpy(&sum, blob + body, sizeof sum);
    expected = fnv1a(blob, body);
    if (sum != expected) { *why = "the blob checksum does not match its content (corrupted)"; return 1; }
    memcpy(guid, q, sizeof guid);
    q += sizeof guid;
    memset(own, 0, sizeof own);
    strncpy(own, m->guid, sizeof own - 1);
    if (memcmp(guid, own, sizeof guid) != 0) { *why = "the blob was saved by an FMU with another GUID"; return 1; }
    GET(q, np);
    GET(q, nu);
    GET(q, nx);
    if (np != m->n_p || nu != m->n_u || nx != m->n_x) { *why = "the blob sizes do not fit this model"; return 1; }
    GET(q, tmp.machine_state);
    GET(q, tmp.stop_time_defined);
    GET(q, tmp.start_time);
    GET(q, tmp.stop_time);
    GET(q, tmp.t_base);
    GET(q, tmp.h_current);
    GET(q, tmp.last_successful_time);
    GET(q, tmp.max_internal_step);
    GET(q, tmp.integrator);
    GET(q, tmp.k);
    if (!valid_snapshot_state(tmp.machine_state)) { *why = "the blob records an invalid machine state"; return 1; }
    if (!(isfinite(tmp.start_time) && isfinite(tmp.stop_time) && isfinite(tmp.t_base)
          && isfinite(tmp.h_current) && tmp.h_current >= 0.0 && isfinite(tmp.last_successful_time)
          && isfinite(tmp.max_internal_step) && tmp.max_internal_step > 0.0 && tmp.k >= 0
          && (tmp.integrator == FMU_INTEGRATOR_RK4 || tmp.integrator == FMU_INTEGRATOR_EULER))) {
        *why = "the blob holds a non-finite or out-of-range time or step value";
        return 1;
    }
    for (i = 0; i < m->n_p + m->n_u + m->n_x; i++) {
        double v;
        memcpy(&v, q + i * sizeof(double), sizeof v);
        if (!isfinite(v)) { *why = "the blob holds a non-finite parameter, input or state"; return 1; }
    }
    for (i = 0; i < m->n_vars; i++) {
        const fmu_variable *var = &m->vars[i];
        double v;
        if (var->kind != FMU_PARAMETER) continue;
        memcpy(&v, q + (size_t)var->index * sizeof(double), sizeof v);
        if (!fmu_accepts(var, v)) { *why = "the blob holds a parameter outside its accepted range"; return 1; }
    }
    tmp.owner = &FMU_MODEL;
    tmp.p = snap->p;
    tmp.u = snap->u;
    tmp.x = snap->x;
    *snap = tmp;
    memcpy(snap->p, q, m->n_p * sizeof(double));
    q += m->n_p * sizeof(double);
    memcpy(snap->u, q, m->n_u * sizeof(double));
    q += m->n_u * sizeof(double);
    memcpy(snap->x, q, m->n_x * sizeof(double));
    return 0;
}
