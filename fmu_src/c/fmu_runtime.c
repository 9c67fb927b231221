/*
 * fmu_runtime.c -- logging, the instance, lazy evaluation, getting and setting values by rows,
 * the communication step (RK4 or explicit Euler internal steps) and the Model Exchange
 * evaluation (held modes of the switching points, Filippov sticking, event indicators).
 * Version-neutral: the words of the messages come from inst->api; the model is FMU_MODEL.
 */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmu_runtime.h"

const char *const FMU_LOG_CATEGORY_NAMES[LOG_N_CATEGORIES] = {
    "logStatusError", "logStatusWarning", "logCalls", "logStep", "logEvents"
};

#if defined(__GNUC__)
#define FMU_NOINLINE __attribute__((noinline))
#else
#define FMU_NOINLINE
#endif

/* ------------------------------------------------------------------------------------------ */
/* Logging                                                                                    */
/* ------------------------------------------------------------------------------------------ */

/* Copy text into out with every '%' doubled: a logger that treats its message as a printf
   format (fmi2CallbackLogger), or that cannot read variadic arguments (a ctypes callback), then
   still prints the text itself. */
void fmu_escape_percent(const char *text, char *out, size_t size)
{
    size_t i = 0;
    for (; *text != '\0' && i + 2 < size; text++) {
        if (*text == '%') out[i++] = '%';
        out[i++] = *text;
    }
    out[i] = '\0';
}

void fmu_log_message(const fmu_instance *inst, fmu_status status, fmu_log_category cat,
                     const char *fmt, ...)
{
    char message[1024];
    va_list ap;
    if (inst == NULL || inst->logger == NULL || !inst->log_on[cat]) {
        return;
    }
    va_start(ap, fmt);
    vsnprintf(message, sizeof message, fmt, ap);
    va_end(ap);
    inst->logger(inst->log_env, inst->instance_name, status, FMU_LOG_CATEGORY_NAMES[cat], message);
}

fmu_status fmu_fail(fmu_instance *inst, const char *fmt, ...)
{
    char message[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(message, sizeof message, fmt, ap);
    va_end(ap);
    fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s", message);
    inst->s.machine_state = ST_ERROR;
    return FMU_ERROR;
}

const char *fmu_state_name(const fmu_instance *inst)
{
    int bit;
    for (bit = 0; bit < FMU_N_STATES; bit++) {
        if (inst->s.machine_state == (1 << bit) && inst->api->state_names[bit] != NULL) {
            return inst->api->state_names[bit];
        }
    }
    return "unknown";
}

fmu_status fmu_refuse(fmu_instance *inst, const char *function)
{
    return fmu_fail(inst, "%s: illegal call sequence: the call is not allowed in state %s", function,
                    fmu_state_name(inst));
}

/* ------------------------------------------------------------------------------------------ */
/* Instance                                                                                   */
/* ------------------------------------------------------------------------------------------ */

static size_t at_least_one(size_t n) { return n > 0 ? n : 1; }

/* The rows before the time row: the variables of modelDescription.xml of every version (FMI 2.0
   value references 0 .. n - 1); the rows after it are FMI 3.0 variables. */
static size_t fmi2_rows(void)
{
    size_t i;
    for (i = 0; i < FMU_MODEL.n_vars; i++) {
        if (FMU_MODEL.vars[i].kind == FMU_TIME) return i;
    }
    return FMU_MODEL.n_vars;
}

static size_t n_doubles(void)
{
    const fmu_model *m = &FMU_MODEL;
    return m->n_p + m->n_u + m->n_x + FMU_N_R + m->n_z  /* snapshot p, u, x, r, m */
         + m->n_c + m->n_out + m->n_loc                 /* c, y_out, y_loc */
         + m->n_x + m->n_k1                             /* xdot, k1 */
         + m->n_y + 2 * m->n_z                          /* y_me, sw, e */
         + 3 * m->n_x                                   /* internal step scratch */
         + 2 * m->n_x + m->n_u + m->n_p + m->n_y        /* directional derivative seeds, results */
         + m->n_z * (m->n_z + 4);                       /* the sticking solve */
}

/* Where the value of each row lives (p and u stay at their addresses: snapshots copy values, not
   pointers; x is read through s.x, which a step swaps), what reading it needs evaluated and how
   it may be set.  Outputs: in Co-Simulation from y_out / y_loc (or copies of a state or an
   input), in Model Exchange from y_me (evaluated with the held modes). */
static void fill_value_table(fmu_instance *inst)
{
    const fmu_model *m = &FMU_MODEL;
    const int me = inst->interface == FMU_MODEL_EXCHANGE;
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
        case FMU_MAX_STEP: where = inst->s.r + FMU_R_MAX_STEP; access = FMU_SET_OK; break;
        case FMU_INTEGRATOR: where = inst->s.r + FMU_R_INTEGRATOR; access = FMU_SET_OK; break;
        case FMU_DERIVATIVE: where = inst->xdot + v->index; access = FMU_VALID_XDOT; break;
        case FMU_TIME: where = &inst->now; break;
        case FMU_INDICATOR: where = inst->e + v->index; access = FMU_VALID_E; break;
        case FMU_OUTPUT: {
            const fmu_output_source *src = &m->y_source[v->index];
            if (src->from == FMU_FROM_STATE) state = src->index;
            else if (src->from == FMU_FROM_INPUT) where = inst->s.u + src->index;
            else if (me) { where = inst->y_me + v->index; access = FMU_VALID_Y; }
            else if (src->from == FMU_FROM_OUT) { where = inst->y_out + src->index; access = FMU_VALID_OUT; }
            else { where = inst->y_loc + src->index; access = FMU_VALID_LOC; }
            break;
        }
        default: break;
        }
        if ((access & FMU_SET_OK) && v->kind != FMU_INPUT && !v->tunable) access |= FMU_SET_FIXED;
        if ((access & FMU_SET_OK) && (v->has_lower || v->has_upper || v->type != FMU_REAL)) {
            access |= FMU_SET_CHECK;
        }
        if (v->type != FMU_REAL) access |= FMU_NOT_REAL;
        if ((access & (FMU_SET_OK | FMU_SET_FIXED | FMU_SET_CHECK | FMU_NOT_REAL)) == FMU_SET_OK) {
            access |= FMU_SET_FAST;
        }
        inst->value_of[i] = where;
        inst->state_index[i] = state;
        inst->access[i] = access;
    }
    for (i = m->n_vars; i-- > 0;) {
        const int next = i + 1 < inst->n_refs && inst->spans == NULL
                         && inst->access[i + 1] == inst->access[i]
                         && (inst->value_of[i] != NULL
                             ? inst->value_of[i + 1] == inst->value_of[i] + 1
                             : inst->value_of[i + 1] == NULL
                               && inst->state_index[i + 1] == inst->state_index[i] + 1);
        inst->run[i] = next ? inst->run[i + 1] + 1 : 1;
    }
    if (inst->spans != NULL) {
        for (i = 0; i < inst->n_refs; i++) {
            const fmu_span *sp = &inst->spans[i];
            unsigned any = 0, all = ~0u, j;
            for (j = 0; j < sp->count; j++) {
                any |= inst->access[sp->first + j];
                all &= inst->access[sp->first + j];
            }
            inst->span_any[i] = any;
            inst->span_all[i] = sp->count > 0 ? all : 0u;
            inst->span_ptr[i] = NULL;
            inst->span_state[i] = -1;
            if (sp->count == 0) continue;
            {
                double *p0 = inst->value_of[sp->first];
                int s0 = inst->state_index[sp->first], stable = p0 != NULL, state = p0 == NULL;
                for (j = 1; j < sp->count; j++) {
                    const unsigned r = sp->first + j;
                    stable &= inst->value_of[r] == p0 + j;
                    state &= inst->value_of[r] == NULL && inst->state_index[r] == s0 + (int)j;
                }
                if (stable) inst->span_ptr[i] = p0;
                else if (state) inst->span_state[i] = s0;
            }
        }
    }
}

fmu_instance *fmu_instance_new(const char *name, const fmu_environment *env)
{
    const fmu_model *m = &FMU_MODEL;
    const fmu_work_size *ws = &m->work_size, *w2 = &env->work2;
    const int has_work2 = w2->n_arg > 0;
    fmu_instance *inst;
    double *d;
    size_t len = strlen(name);
    unsigned char *wb;

    inst = (fmu_instance *)env->allocate(1, sizeof(fmu_instance));
    if (inst == NULL) {
        return NULL;
    }
    inst->api = env->api;
    inst->spans = env->spans;
    inst->n_refs = env->spans != NULL ? env->n_spans : fmi2_rows();
    inst->interface = env->interface;
    inst->logger = env->logger;
    inst->allocate = env->allocate;
    inst->release = env->release;
    inst->instance_name = (char *)env->allocate(len + 1, 1);
    inst->layer = env->layer_size > 0 ? env->allocate(1, env->layer_size) : NULL;
    d = (double *)env->allocate(at_least_one(n_doubles()), sizeof(double));
    inst->work_block = env->allocate(1, at_least_one(ws->n_arg * sizeof(double *)
                                                     + ws->n_res * sizeof(double *)
                                                     + m->n_vars * sizeof(double *)
                                                     + ws->n_iw * sizeof(fmu_int)
                                                     + ws->n_w * sizeof(double)
                                                     + m->n_vars * sizeof(unsigned)
                                                     + 2 * inst->n_refs * sizeof(unsigned)
                                                     + inst->n_refs * (sizeof(double *) + sizeof(int))
                                                     + m->n_vars * (sizeof(int) + sizeof(unsigned))));
    inst->buf2 = NULL;
    inst->work2.arg = NULL;
    if (has_work2) {
        inst->work2.arg = (const double **)env->allocate(
            1, w2->n_arg * sizeof(double *) + w2->n_res * sizeof(double *) + w2->n_iw * sizeof(fmu_int)
                   + w2->n_w * sizeof(double) + 1);
        inst->buf2 = (double *)env->allocate(2 * m->n_x + m->n_y + m->n_u + m->n_p + 1, sizeof(double));
    }
    if (inst->instance_name == NULL || d == NULL || inst->work_block == NULL
        || (env->layer_size > 0 && inst->layer == NULL)
        || (has_work2 && (inst->work2.arg == NULL || inst->buf2 == NULL))) {
        if (inst->instance_name) env->release(inst->instance_name);
        if (inst->layer) env->release(inst->layer);
        if (d) env->release(d);
        if (inst->work_block) env->release(inst->work_block);
        if (inst->work2.arg) env->release((void *)inst->work2.arg);
        if (inst->buf2) env->release(inst->buf2);
        env->release(inst);
        return NULL;
    }
    memcpy(inst->instance_name, name, len + 1);
    if (env->layer_size > 0 && env->layer != NULL) memcpy(inst->layer, env->layer, env->layer_size);
    inst->log_env = env->layer_log_env ? inst->layer : env->log_env;
    inst->states = NULL;
    inst->s.next = NULL;
    inst->s.p = d;
    inst->s.u = inst->s.p + m->n_p;
    inst->s.x = inst->s.u + m->n_u;
    inst->s.r = inst->s.x + m->n_x;
    inst->s.m = inst->s.r + FMU_N_R;
    inst->c = inst->s.m + m->n_z;
    inst->y_out = inst->c + m->n_c;
    inst->y_loc = inst->y_out + m->n_out;
    inst->xdot = inst->y_loc + m->n_loc;
    inst->k1 = inst->xdot + m->n_x;
    inst->y_me = inst->k1 + m->n_k1;
    inst->sw = inst->y_me + m->n_y;
    inst->e = inst->sw + m->n_z;
    inst->xa = inst->e + m->n_z;
    inst->xb = inst->xa + m->n_x;
    inst->ks = inst->xb + m->n_x;
    inst->seed = inst->ks + m->n_x;
    inst->me_scratch = inst->seed + 2 * m->n_x + m->n_u + m->n_p + m->n_y;
    /* work arrays: pointers first (largest alignment), then integers, then doubles */
    wb = (unsigned char *)inst->work_block;
    inst->work.arg = (const double **)(void *)wb;
    wb += ws->n_arg * sizeof(double *);
    inst->work.res = (double **)(void *)wb;
    wb += ws->n_res * sizeof(double *);
    inst->value_of = (double **)(void *)wb;
    wb += m->n_vars * sizeof(double *);
    inst->span_ptr = (double **)(void *)wb;
    wb += inst->n_refs * sizeof(double *);
    inst->work.iw = (fmu_int *)(void *)wb;
    wb += ws->n_iw * sizeof(fmu_int);
    inst->work.w = (double *)(void *)wb;
    wb += ws->n_w * sizeof(double);
    inst->access = (unsigned *)(void *)wb;
    wb += m->n_vars * sizeof(unsigned);
    inst->span_any = (unsigned *)(void *)wb;
    wb += inst->n_refs * sizeof(unsigned);
    inst->span_all = (unsigned *)(void *)wb;
    wb += inst->n_refs * sizeof(unsigned);
    inst->span_state = (int *)(void *)wb;
    wb += inst->n_refs * sizeof(int);
    inst->state_index = (int *)(void *)wb;
    wb += m->n_vars * sizeof(int);
    inst->run = (unsigned *)(void *)wb;
    if (has_work2) {
        wb = (unsigned char *)(void *)inst->work2.arg;
        wb += w2->n_arg * sizeof(double *);
        inst->work2.res = (double **)(void *)wb;
        wb += w2->n_res * sizeof(double *);
        inst->work2.iw = (fmu_int *)(void *)wb;
        wb += w2->n_iw * sizeof(fmu_int);
        inst->work2.w = (double *)(void *)wb;
    }
    fill_value_table(inst);
    return inst;
}

void fmu_instance_release(fmu_instance *inst)
{
    fmu_release release = inst->release;
    release(inst->s.p);
    release(inst->work_block);
    if (inst->work2.arg) release((void *)inst->work2.arg);
    if (inst->buf2) release(inst->buf2);
    if (inst->layer) release(inst->layer);
    release(inst->instance_name);
    release(inst);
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
    inst->s.machine_state = ST_INSTANTIATED;
    inst->s.stop_time_defined = 0;
    inst->s.start_time = 0.0;
    inst->s.stop_time = 0.0;
    inst->s.t_base = 0.0;
    inst->s.h_current = 0.0;
    inst->s.k = 0;
    inst->s.last_successful_time = 0.0;
    inst->s.r[FMU_R_MAX_STEP] = m->default_max_internal_step;
    inst->s.r[FMU_R_INTEGRATOR] = FMU_INTEGRATOR_RK4;
    inst->n_for_h = 0.0;
    inst->n_for_max_step = 0.0;
    inst->n_internal = 1;
    memset(inst->s.x, 0, m->n_x * sizeof(double));
    for (i = 0; i < m->n_z; i++) inst->s.m[i] = 0.0;
    fmu_sync_time(inst);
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

void fmu_set_time(fmu_instance *inst, double t)
{
    inst->s.t_base = t;
    inst->s.k = 0;
    inst->s.h_current = 0.0;
    inst->now = t;
    inst->valid &= FMU_VALID_HOLD | FMU_VALID_PARAM | FMU_VALID_X0;
    inst->k1_valid = 0;
}

/* c = (c_p, c_u) up to date: c_p = param(p) if a parameter changed, c_u = hold(u, p, c_p) if an
   input or a parameter changed. */
static inline int update_held(fmu_instance *inst)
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

/* The Model Exchange evaluation: derivatives and outputs with the switching values s. */
static int evaluate_me(fmu_instance *inst, unsigned missing)
{
    const fmu_model *m = &FMU_MODEL;
    const double t = inst->now;
    if (fmu_update_switching(inst)) return 1;
    if ((missing & FMU_VALID_XDOT) && m->n_x > 0) {
        if (m->me_f(t, inst->s.x, inst->s.u, inst->s.p, inst->sw, inst->xdot, &inst->work)) return 1;
    }
    inst->valid |= missing & FMU_VALID_XDOT;
    if (missing & (FMU_VALID_Y | FMU_VALID_OUT | FMU_VALID_LOC)) {
        if (m->n_y > 0
            && m->me_y(t, inst->s.x, inst->s.u, inst->s.p, inst->sw, inst->y_me, &inst->work)) {
            return 1;
        }
        inst->valid |= FMU_VALID_Y;
    }
    return 0;
}

/* The Co-Simulation outputs y_out (the exchange's common evaluation), c up to date first. */
static int evaluate_out(fmu_instance *inst)
{
    const fmu_model *m = &FMU_MODEL;
    if ((~inst->valid & (FMU_VALID_HOLD | FMU_VALID_PARAM)) && update_held(inst)) return 1;
    if (m->out(inst->now, inst->s.x, inst->s.u, inst->s.p, inst->c, inst->y_out, inst->k1, &inst->work)) {
        return 1;
    }
    inst->valid |= FMU_VALID_OUT;
    inst->k1_valid = m->n_k1 > 0;
    return 0;
}

int fmu_evaluate(fmu_instance *inst, unsigned need)
{
    const fmu_model *m = &FMU_MODEL;
    const double *x = inst->s.x, *u = inst->s.u, *p = inst->s.p;
    unsigned missing;
    double t;
    if ((need & ~inst->valid) == FMU_VALID_OUT && inst->interface == FMU_CO_SIMULATION
        && !(inst->s.machine_state & (ST_INSTANTIATED | ST_INITIALIZATION_MODE))) {
        return evaluate_out(inst);
    }
    if ((inst->s.machine_state & (ST_INSTANTIATED | ST_INITIALIZATION_MODE))
        && !(inst->valid & FMU_VALID_X0)) {
        /* before initialisation the states follow the parameters: x = x0(p) */
        if (m->initial_state(inst->s.p, inst->s.x, &inst->work)) return 1;
        inst->valid = (inst->valid & (FMU_VALID_HOLD | FMU_VALID_PARAM)) | FMU_VALID_X0;
        inst->k1_valid = 0;
        if (inst->interface == FMU_MODEL_EXCHANGE && fmu_choose_modes(inst, 1, NULL)) return 1;
    }
    missing = need & ~inst->valid;
    if (missing == 0) return 0;
    if (missing & FMU_VALID_E) {
        /* Model Exchange: what the solver watches; Co-Simulation: the switching arguments z */
        if (inst->interface == FMU_MODEL_EXCHANGE ? fmu_event_indicators(inst, inst->e)
            : m->me_z(fmu_time(inst), x, u, p, inst->e, &inst->work)) {
            return 1;
        }
        inst->valid |= FMU_VALID_E;
        missing &= ~FMU_VALID_E;
        if (missing == 0) return 0;
    }
    if (inst->interface == FMU_MODEL_EXCHANGE) return evaluate_me(inst, missing);
    if ((~inst->valid & (FMU_VALID_HOLD | FMU_VALID_PARAM)) && update_held(inst)) return 1;
    t = inst->now;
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

unsigned fmu_vr_of_row(const fmu_instance *inst, unsigned row)
{
    size_t i;
    if (inst->spans == NULL) return row;
    for (i = 0; i < inst->n_refs; i++) {
        if (row >= inst->spans[i].first && row < inst->spans[i].first + inst->spans[i].count) {
            return (unsigned)i;
        }
    }
    return row;
}

fmu_status fmu_check_parameters(fmu_instance *inst, const char *function)
{
    const fmu_model *m = &FMU_MODEL;
    size_t i;
    for (i = 0; i < m->n_vars; i++) {
        const fmu_variable *v = &m->vars[i];
        double value;
        if (!(inst->access[i] & FMU_SET_OK)) continue;
        value = *inst->value_of[i];
        if (!fmu_accepts(v, value)) {
            return fmu_fail(inst, "%s: variable %s (vr %u) = %.16g is not accepted: the value must be %s",
                            function, v->name, fmu_vr_of_row(inst, (unsigned)i), value, v->range);
        }
    }
    return FMU_OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Getting and setting values                                                                  */
/* ------------------------------------------------------------------------------------------ */

static double read_row(const fmu_instance *inst, unsigned row)
{
    const double *where = inst->value_of[row];
    return where != NULL ? *where : inst->s.x[inst->state_index[row]];
}

static const char *kind_name(fmu_kind kind)
{
    switch (kind) {
    case FMU_PARAMETER: return "a parameter";
    case FMU_INPUT: return "an input";
    case FMU_OUTPUT: return "an output";
    case FMU_STATE: return "a state";
    case FMU_MAX_STEP: return "a parameter";
    case FMU_DERIVATIVE: return "a state derivative";
    case FMU_INTEGRATOR: return "a parameter";
    case FMU_TIME: return "the independent variable";
    case FMU_INDICATOR: return "an event indicator";
    default: return "a variable";
    }
}

/* The rows value reference vr names: 1 with *first, *count set, or 0 if vr is unknown. */
static int resolve(const fmu_instance *inst, unsigned vr, unsigned *first, unsigned *count)
{
    if (vr >= inst->n_refs) return 0;
    if (inst->spans == NULL) {
        *first = vr;
        *count = 1;
        return 1;
    }
    *first = inst->spans[vr].first;
    *count = inst->spans[vr].count;
    return *count > 0;
}

/* The names of the types in `types`, for a message ("Integer or Enumeration"). */
static void type_list(const fmu_api *api, unsigned types, char *out, size_t size)
{
    int t, n = 0;
    out[0] = '\0';
    for (t = 0; t < FMU_N_TYPES; t++) {
        if (types & FMU_TYPE_BIT(t)) {
            size_t len = strlen(out);
            snprintf(out + len, size - len, "%s%s", n ? " or " : "", api->type_names[t]);
            n++;
        }
    }
}

/* Whether some row has one of the types. */
static int has_type(unsigned types)
{
    size_t i;
    for (i = 0; i < FMU_MODEL.n_vars; i++) {
        if (FMU_MODEL.vars[i].kind != FMU_TIME && (types & FMU_TYPE_BIT(FMU_MODEL.vars[i].type))) return 1;
    }
    return 0;
}

fmu_status fmu_no_variables(fmu_instance *inst, const char *function, const char *type,
                            const unsigned vr[], size_t nvr)
{
    if (nvr == 0) return FMU_OK;
    if (vr == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, inst->spans ? "valueReferences[]" : "vr[]");
    return fmu_fail(inst, "%s: unknown value reference %u: this FMU has no %s variables", function,
                    (unsigned)vr[0], type);
}

/* Check the value references of a get or set call (known, of one of `types`) and count the
   elements they name against n_values. */
static fmu_status check_refs(fmu_instance *inst, const char *function, unsigned types,
                             const unsigned vr[], size_t nvr, size_t n_values)
{
    const fmu_api *api = inst->api;
    size_t i, n = 0;
    for (i = 0; i < nvr; i++) {
        unsigned first, count;
        const fmu_variable *v;
        if (!resolve(inst, vr[i], &first, &count)) {
            if (vr[i] < inst->n_refs && inst->spans[vr[i]].name != NULL) {  /* not a row */
                return fmu_fail(inst, "%s: unknown value reference %u: %u is the %s", function,
                                (unsigned)vr[i], (unsigned)vr[i], inst->spans[vr[i]].name);
            }
            return fmu_fail(inst, "%s: unknown value reference %u (this FMU's value references are "
                            "%u to %zu)", function, (unsigned)vr[i], inst->spans != NULL ? 0u : 0u,
                            inst->n_refs - 1);
        }
        v = &FMU_MODEL.vars[first];
        if (!(types & FMU_TYPE_BIT(v->type))) {
            char wanted[96];
            type_list(api, types, wanted, sizeof wanted);
            if (!has_type(types)) {
                return fmu_fail(inst, "%s: unknown value reference %u: this FMU has no %s variables",
                                function, (unsigned)vr[i], wanted);
            }
            return fmu_fail(inst, "%s: unknown value reference %u: it is the %s variable %s, not %s "
                            "(use %s)", function, (unsigned)vr[i], api->type_names[v->type],
                            inst->spans != NULL && inst->spans[vr[i]].name ? inst->spans[vr[i]].name : v->name,
                            wanted, api->accessors[v->type]);
        }
        n += count;
    }
    if (n != n_values) {
        return fmu_fail(inst, "%s: nValues = %zu, but the value references name %zu elements (each "
                        "array counts its elements, in row-major order)", function, n_values, n);
    }
    return FMU_OK;
}

static double value_in(fmu_ctype ctype, const void *values, size_t at)
{
    switch (ctype) {
    case FMU_C_INT: return (double)((const int *)values)[at];
    case FMU_C_INT64: return (double)((const long long *)values)[at];
    case FMU_C_BOOL: return ((const _Bool *)values)[at] ? 1.0 : 0.0;
    default: return ((const double *)values)[at];
    }
}

static void value_out(fmu_ctype ctype, void *values, size_t at, double x)
{
    switch (ctype) {
    case FMU_C_INT: ((int *)values)[at] = (int)x; break;
    case FMU_C_INT64: ((long long *)values)[at] = (long long)x; break;
    case FMU_C_BOOL: ((_Bool *)values)[at] = x != 0.0; break;
    default: ((double *)values)[at] = x; break;
    }
}

fmu_status fmu_get_values(fmu_instance *inst, const char *function, unsigned types,
                          fmu_ctype ctype, const unsigned vr[], size_t nvr, void *values,
                          size_t n_values)
{
    size_t i, at = 0;
    unsigned need = 0, first = 0, count = 0, j;
    if (nvr == 0) return check_refs(inst, function, types, vr, 0, n_values);
    if (vr == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, inst->spans ? "valueReferences[]" : "vr[]");
    if (values == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, inst->spans ? "values[]" : "value[]");
    if (check_refs(inst, function, types, vr, nvr, n_values) != FMU_OK) return FMU_ERROR;
    for (i = 0; i < nvr; i++) {
        resolve(inst, vr[i], &first, &count);
        for (j = 0; j < count; j++) need |= inst->access[first + j];
    }
    /* only what is read is evaluated (and, before initialisation, x = x0(p)) */
    if (fmu_update(inst, need & FMU_NEED_MASK) != 0) {
        return fmu_fail(inst, "%s: evaluating the model outputs failed", function);
    }
    for (i = 0; i < nvr; i++) {
        resolve(inst, vr[i], &first, &count);
        for (j = 0; j < count; j++) value_out(ctype, values, at++, read_row(inst, first + j));
    }
    return FMU_OK;
}

/* Why row v cannot take value x now, or NULL. */
static fmu_status check_value(fmu_instance *inst, const char *function, unsigned vr,
                              const fmu_variable *v, double x)
{
    const fmu_api *api = inst->api;
    const int state = inst->s.machine_state;
    if (v->kind == FMU_OUTPUT || v->kind == FMU_STATE || v->kind == FMU_DERIVATIVE
        || v->kind == FMU_TIME || v->kind == FMU_INDICATOR) {
        return fmu_fail(inst, "%s: variable %s (vr %u) is %s computed by the FMU; it cannot be set",
                        function, v->name, vr, kind_name(v->kind));
    }
    if (v->kind != FMU_INPUT && !v->tunable && !(state & (ST_INSTANTIATED | ST_INITIALIZATION_MODE))) {
        return fmu_fail(inst, "%s: variable %s (vr %u) is a fixed parameter; it can be set only "
                        "before %s (use %s to change it)", function, v->name, vr,
                        api->exit_initialization, api->reset);
    }
    if (v->kind != FMU_INPUT && (state & ST_CONTINUOUS_TIME_MODE)) {
        return fmu_fail(inst, "%s: variable %s (vr %u) is a tunable parameter; in Continuous-Time "
                        "Mode only inputs can be set (set it in Event Mode)", function, v->name, vr);
    }
    if (!fmu_accepts(v, x)) {
        return fmu_fail(inst, "%s: variable %s (vr %u) = %.16g refused: the value must be %s; the "
                        "variable keeps its value", function, v->name, vr, x, v->range);
    }
    return FMU_OK;
}

fmu_status fmu_set_values(fmu_instance *inst, const char *function, unsigned types,
                          fmu_ctype ctype, const unsigned vr[], size_t nvr, const void *values,
                          size_t n_values)
{
    size_t i, at = 0;
    unsigned inputs_only = FMU_SET_INPUT, first = 0, count = 0, j;
    if (nvr == 0) return check_refs(inst, function, types, vr, 0, n_values);
    if (vr == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, inst->spans ? "valueReferences[]" : "vr[]");
    if (values == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, inst->spans ? "values[]" : "value[]");
    if (check_refs(inst, function, types, vr, nvr, n_values) != FMU_OK) return FMU_ERROR;
    /* check everything first, so that a refused call changes nothing */
    for (i = 0; i < nvr; i++) {
        resolve(inst, vr[i], &first, &count);
        for (j = 0; j < count; j++, at++) {
            const unsigned row = first + j;
            inputs_only &= inst->access[row];
            if (check_value(inst, function, vr[i], &FMU_MODEL.vars[row], value_in(ctype, values, at))
                != FMU_OK) {
                return FMU_ERROR;
            }
        }
    }
    for (i = 0, at = 0; i < nvr; i++) {
        resolve(inst, vr[i], &first, &count);
        for (j = 0; j < count; j++) {
            *inst->value_of[first + j] = value_in(ctype, values, at++);
        }
    }
    if (inputs_only) fmu_touch_inputs(inst);  /* the parameter-only held values stay valid */
    else fmu_touch(inst);
    return FMU_OK;
}

/* Whether every value is finite.  A few values (a plant's state): v - v is 0 exactly for a
   finite v and NaN otherwise, so one subtraction and one addition each.  Many (the weights):
   a double is not finite exactly when its exponent bits are all ones, and then
   (bits & EXP) + 2^52 has its top bit set; integer operations, which the compiler vectorises. */
static int all_finite(const double *v, size_t n)
{
    size_t i;
    if (n < 16) {
        double acc = 0.0;
        for (i = 0; i < n; i++) acc += v[i] - v[i];
        return acc == 0.0;
    } else {
        unsigned long long acc = 0, bits;
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC unroll 4
#endif
        for (i = 0; i < n; i++) {
            memcpy(&bits, v + i, sizeof bits);
            acc |= (bits & 0x7ff0000000000000ULL) + 0x0010000000000000ULL;
        }
        return (acc >> 63) == 0;
    }
}


/* The call's trace when logCalls is on. */
static FMU_NOINLINE void log_call(const fmu_instance *inst, const char *function)
{
    fmu_log(inst, FMU_OK, LOG_CALLS, "%s", function);
}

/*
 * The exchange of a co-simulation step: fmu_get_reals and fmu_set_reals take the common case
 * (every reference a known Real, FMI 3.0 arrays whose element count adds up; a set: every row a
 * Real input or tunable parameter without a range, every value finite) with few tests, and leave
 * everything else, before anything is evaluated or written, to fmu_get_values / fmu_set_values,
 * so every status and message is that of the checked path.  Their only calls are tail calls to
 * the helpers below, so the common case saves no registers.
 */

static FMU_NOINLINE fmu_status get_reals_checked(fmu_instance *inst, const char *function,
                                                 const unsigned vr[], size_t nvr, double values[],
                                                 size_t n_values)
{
    return fmu_get_values(inst, function, FMU_TYPE_BIT(FMU_REAL), FMU_C_DOUBLE, vr, nvr, values,
                          n_values);
}

static FMU_NOINLINE fmu_status set_reals_checked(fmu_instance *inst, const char *function,
                                                 const unsigned vr[], size_t nvr,
                                                 const double values[], size_t n_values)
{
    return fmu_set_values(inst, function, FMU_TYPE_BIT(FMU_REAL), FMU_C_DOUBLE, vr, nvr, values,
                          n_values);
}

/* Read the elements the value references name (their rows known, the values up to date). */
#if defined(__GNUC__) && !defined(__clang__)
/* The exchange moves a few values per call: vectorised loops would spend more on their set-up
   than they save. */
#define FMU_SCALAR_LOOPS __attribute__((optimize("no-tree-vectorize")))
#else
#define FMU_SCALAR_LOOPS
#endif

/* (read_refs: see FMU_SCALAR_LOOPS) */
static FMU_SCALAR_LOOPS void read_refs(const fmu_instance *inst, const unsigned vr[], size_t nvr, double values[])
{
    double *const *value_of = inst->value_of;
    const int *state_index = inst->state_index;
    const double *x = inst->s.x;
    size_t i, at = 0;
    if (inst->spans == NULL) {
        for (i = 0; i < nvr; i++) {
            const double *where = value_of[vr[i]];
            values[i] = where != NULL ? *where : x[state_index[vr[i]]];
        }
        return;
    }
    for (i = 0; i < nvr; i++) {
        const fmu_span *sp = &inst->spans[vr[i]];
        const double *from = inst->span_ptr[vr[i]];
        unsigned j;
        if (from == NULL && inst->span_state[vr[i]] >= 0) from = x + inst->span_state[vr[i]];
        if (from != NULL) {  /* a few values: a loop costs less than a call of memcpy */
            const unsigned count = sp->count;
            double *to = values + at;
            for (j = 0; j < count; j++) to[j] = from[j];
            at += count;
            continue;
        }
        for (j = sp->first; j < sp->first + sp->count; j++) {
            const double *where = value_of[j];
            values[at++] = where != NULL ? *where : x[state_index[j]];
        }
    }
}

/* A read that needs evaluating first. */
static FMU_NOINLINE fmu_status get_reals_evaluated(fmu_instance *inst, const char *function,
                                                   const unsigned vr[], size_t nvr, double values[],
                                                   unsigned need)
{
    const int common = (need & ~inst->valid) == FMU_VALID_OUT && inst->interface == FMU_CO_SIMULATION
                       && !(inst->s.machine_state & (ST_INSTANTIATED | ST_INITIALIZATION_MODE));
    if ((common ? evaluate_out(inst) : fmu_evaluate(inst, need)) != 0) {
        return fmu_fail(inst, "%s: evaluating the model outputs failed", function);
    }
    if (inst->spans == NULL) {
        double *const *value_of = inst->value_of;
        size_t i;
        for (i = 0; i < nvr; i++) {
            const double *where = value_of[vr[i]];
            values[i] = where != NULL ? *where : inst->s.x[inst->state_index[vr[i]]];
        }
        return FMU_OK;
    }
    read_refs(inst, vr, nvr, values);
    return FMU_OK;
}

static FMU_NOINLINE fmu_status get_reals_logged(fmu_instance *inst, const char *function,
                                                const unsigned vr[], size_t nvr, double values[],
                                                size_t n_values);
static FMU_NOINLINE fmu_status set_reals_logged(fmu_instance *inst, const char *function,
                                                const unsigned vr[], size_t nvr,
                                                const double values[], size_t n_values);

/* fmu_get_rows of the consecutive rows v0 .. v0 + n - 1 of one block (run[v0] >= n): the same
   tests and evaluation, one access word, one copy. */
static fmu_status get_block(fmu_instance *inst, const char *function, const unsigned vr[], size_t n,
                            double values[])
{
    const unsigned v0 = vr[0];
    unsigned need = inst->access[v0];
    const double *from;
    size_t i;
    if (need & FMU_NOT_REAL) return get_reals_checked(inst, function, vr, n, values, n);
    need &= FMU_NEED_MASK;
    if ((need & ~inst->valid) || (inst->s.machine_state & (ST_INSTANTIATED | ST_INITIALIZATION_MODE))) {
        if ((need & ~inst->valid) != FMU_VALID_OUT || inst->interface != FMU_CO_SIMULATION
            || (inst->s.machine_state & (ST_INSTANTIATED | ST_INITIALIZATION_MODE))) {
            return get_reals_evaluated(inst, function, vr, n, values, need);
        }
        if (evaluate_out(inst) != 0) {
            return fmu_fail(inst, "%s: evaluating the model outputs failed", function);
        }
    }
    from = inst->value_of[v0] != NULL ? inst->value_of[v0] : inst->s.x + inst->state_index[v0];
    for (i = 0; i < n; i++) values[i] = from[i];
    return FMU_OK;
}

/* FMI 2.0: value reference = row. */
fmu_status fmu_get_rows(fmu_instance *inst, const char *function, const unsigned vr[], size_t nvr,
                        double values[])
{
    const unsigned *access = inst->access;
    const size_t n_refs = inst->n_refs;
    unsigned need = 0;
    size_t i;
    if (inst->log_on[LOG_CALLS]) return get_reals_logged(inst, function, vr, nvr, values, nvr);
    if (nvr == 0 || vr == NULL || values == NULL || inst->spans != NULL) {
        return get_reals_checked(inst, function, vr, nvr, values, nvr);
    }
    if (vr[0] < n_refs && nvr <= inst->run[vr[0]]) {
        const unsigned v0 = vr[0];
        for (i = 1; i < nvr && vr[i] == v0 + i; i++) {}
        if (i == nvr) return get_block(inst, function, vr, nvr, values);
    }
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= n_refs) return get_reals_checked(inst, function, vr, nvr, values, nvr);
        need |= access[vr[i]];
    }
    if (need & FMU_NOT_REAL) return get_reals_checked(inst, function, vr, nvr, values, nvr);
    need &= FMU_NEED_MASK;
    if ((need & ~inst->valid) || (inst->s.machine_state & (ST_INSTANTIATED | ST_INITIALIZATION_MODE))) {
        /* the exchange's common evaluation (the outputs after a step or a set) here, every other
           one by get_reals_evaluated */
        if ((need & ~inst->valid) != FMU_VALID_OUT || inst->interface != FMU_CO_SIMULATION
            || (inst->s.machine_state & (ST_INSTANTIATED | ST_INITIALIZATION_MODE))) {
            return get_reals_evaluated(inst, function, vr, nvr, values, need);
        }
        if (evaluate_out(inst) != 0) {
            return fmu_fail(inst, "%s: evaluating the model outputs failed", function);
        }
    }
    {
        double *const *value_of = inst->value_of;
        const int *state_index = inst->state_index;
        const double *x = inst->s.x;
        for (i = 0; i < nvr; i++) {
            const double *where = value_of[vr[i]];
            values[i] = where != NULL ? *where : x[state_index[vr[i]]];
        }
    }
    return FMU_OK;
}

/* FMI 3.0: value reference -> its span of rows. */
FMU_SCALAR_LOOPS fmu_status fmu_get_spans(fmu_instance *inst, const char *function, const unsigned vr[], size_t nvr,
                         double values[], size_t n_values)
{
    const fmu_span *spans = inst->spans;
    const unsigned *span_any = inst->span_any;
    const size_t n_refs = inst->n_refs;
    unsigned need = 0;
    size_t i, n = 0;
    if (inst->log_on[LOG_CALLS]) return get_reals_logged(inst, function, vr, nvr, values, n_values);
    if (nvr == 0 || vr == NULL || values == NULL || spans == NULL) {
        return get_reals_checked(inst, function, vr, nvr, values, n_values);
    }
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= n_refs || spans[vr[i]].count == 0) {
            return get_reals_checked(inst, function, vr, nvr, values, n_values);
        }
        need |= span_any[vr[i]];
        n += spans[vr[i]].count;
    }
    if ((need & FMU_NOT_REAL) || n != n_values) return get_reals_checked(inst, function, vr, nvr, values, n_values);
    need &= FMU_NEED_MASK;
    if ((need & ~inst->valid) || (inst->s.machine_state & (ST_INSTANTIATED | ST_INITIALIZATION_MODE))) {
        /* as in fmu_get_rows */
        if ((need & ~inst->valid) != FMU_VALID_OUT || inst->interface != FMU_CO_SIMULATION
            || (inst->s.machine_state & (ST_INSTANTIATED | ST_INITIALIZATION_MODE))) {
            return get_reals_evaluated(inst, function, vr, nvr, values, need);
        }
        if (evaluate_out(inst) != 0) {
            return fmu_fail(inst, "%s: evaluating the model outputs failed", function);
        }
    }
    {
        /* read_refs, here for arrays stored in one piece (the usual case) */
        double *const *span_ptr = inst->span_ptr;
        const int *span_state = inst->span_state;
        const double *x = inst->s.x;
        double *to = values;
        for (i = 0; i < nvr; i++) {
            const unsigned count = spans[vr[i]].count;
            const double *from = span_ptr[vr[i]];
            unsigned j;
            if (from == NULL) {
                if (span_state[vr[i]] < 0) {  /* an array whose rows lie apart */
                    read_refs(inst, vr, nvr, values);
                    return FMU_OK;
                }
                from = x + span_state[vr[i]];
            }
            for (j = 0; j < count; j++) to[j] = from[j];
            to += count;
        }
    }
    return FMU_OK;
}

fmu_status fmu_get_reals(fmu_instance *inst, const char *function, const unsigned vr[],
                         size_t nvr, double values[], size_t n_values)
{
    if (inst->spans != NULL) return fmu_get_spans(inst, function, vr, nvr, values, n_values);
    if (n_values != nvr) return get_reals_checked(inst, function, vr, nvr, values, n_values);
    return fmu_get_rows(inst, function, vr, nvr, values);
}

/* FMI 2.0: value reference = row.  A value is finite exactly when v - v is 0 (inf - inf and
   NaN - NaN are NaN): one subtraction and one addition per value, no compare and branch. */
fmu_status fmu_set_rows(fmu_instance *inst, const char *function, const unsigned vr[], size_t nvr,
                        const double values[])
{
    const unsigned *access = inst->access;
    const size_t n_refs = inst->n_refs;
    unsigned all = FMU_SET_FAST | FMU_SET_INPUT;
    double finite = 0.0;
    size_t i;
    if (inst->log_on[LOG_CALLS]) return set_reals_logged(inst, function, vr, nvr, values, nvr);
    if (nvr == 0 || vr == NULL || values == NULL || inst->spans != NULL) {
        return set_reals_checked(inst, function, vr, nvr, values, nvr);
    }
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= n_refs) return set_reals_checked(inst, function, vr, nvr, values, nvr);
        all &= access[vr[i]];
        finite += values[i] - values[i];
    }
    if (!(all & FMU_SET_FAST) || finite != 0.0
        || ((inst->s.machine_state & ST_CONTINUOUS_TIME_MODE) && !(all & FMU_SET_INPUT))) {
        return set_reals_checked(inst, function, vr, nvr, values, nvr);
    }
    {
        double *const *value_of = inst->value_of;
        for (i = 0; i < nvr; i++) *value_of[vr[i]] = values[i];
    }
    /* fmu_touch_inputs or fmu_touch: inputs only leave c_p = param(p) valid */
    inst->valid &= (all & FMU_SET_INPUT) ? FMU_VALID_PARAM : 0u;
    inst->k1_valid = 0;
    return FMU_OK;
}

/* FMI 3.0: value reference -> its span of rows. */
FMU_SCALAR_LOOPS fmu_status fmu_set_spans(fmu_instance *inst, const char *function, const unsigned vr[], size_t nvr,
                         const double values[], size_t n_values)
{
    const fmu_span *spans = inst->spans;
    const unsigned *span_all = inst->span_all;
    const size_t n_refs = inst->n_refs;
    unsigned all = FMU_SET_FAST | FMU_SET_INPUT;
    double finite = 0.0;
    size_t i, n = 0;
    if (inst->log_on[LOG_CALLS]) return set_reals_logged(inst, function, vr, nvr, values, n_values);
    if (nvr == 0 || vr == NULL || values == NULL || spans == NULL) {
        return set_reals_checked(inst, function, vr, nvr, values, n_values);
    }
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= n_refs) return set_reals_checked(inst, function, vr, nvr, values, n_values);
        all &= span_all[vr[i]];
        n += spans[vr[i]].count;
    }
    if (!(all & FMU_SET_FAST) || n != n_values) return set_reals_checked(inst, function, vr, nvr, values, n_values);
    for (i = 0; i + 1 < n; i += 2) finite += (values[i] - values[i]) + (values[i + 1] - values[i + 1]);
    if (i < n) finite += values[i] - values[i];
    if (finite != 0.0 || ((inst->s.machine_state & ST_CONTINUOUS_TIME_MODE) && !(all & FMU_SET_INPUT))) {
        return set_reals_checked(inst, function, vr, nvr, values, n_values);
    }
    {
        double *const *value_of = inst->value_of;
        const double *from = values;
        for (i = 0; i < nvr; i++) {
            const unsigned count = spans[vr[i]].count;
            double *to = inst->span_ptr[vr[i]];
            unsigned r;
            if (to != NULL) {
                for (r = 0; r < count; r++) to[r] = from[r];
            } else {
                double *const *where = value_of + spans[vr[i]].first;
                for (r = 0; r < count; r++) *where[r] = from[r];
            }
            from += count;
        }
    }
    inst->valid &= (all & FMU_SET_INPUT) ? FMU_VALID_PARAM : 0u;
    inst->k1_valid = 0;
    return FMU_OK;
}

fmu_status fmu_set_reals(fmu_instance *inst, const char *function, const unsigned vr[],
                         size_t nvr, const double values[], size_t n_values)
{
    if (inst->spans != NULL) return fmu_set_spans(inst, function, vr, nvr, values, n_values);
    if (n_values != nvr) return set_reals_checked(inst, function, vr, nvr, values, n_values);
    return fmu_set_rows(inst, function, vr, nvr, values);
}

static FMU_NOINLINE fmu_status get_reals_logged(fmu_instance *inst, const char *function,
                                                const unsigned vr[], size_t nvr, double values[],
                                                size_t n_values)
{
    fmu_status status;
    log_call(inst, function);
    inst->log_on[LOG_CALLS] = 0;  /* the call once; restored below */
    status = fmu_get_reals(inst, function, vr, nvr, values, n_values);
    inst->log_on[LOG_CALLS] = 1;
    return status;
}

static FMU_NOINLINE fmu_status set_reals_logged(fmu_instance *inst, const char *function,
                                                const unsigned vr[], size_t nvr,
                                                const double values[], size_t n_values)
{
    fmu_status status;
    log_call(inst, function);
    inst->log_on[LOG_CALLS] = 0;
    status = fmu_set_reals(inst, function, vr, nvr, values, n_values);
    inst->log_on[LOG_CALLS] = 1;
    return status;
}

/* ------------------------------------------------------------------------------------------ */
/* Communication step                                                                         */
/* ------------------------------------------------------------------------------------------ */

/* Largest number of internal steps one doStep may take (guards against a hang on a tiny
   max_internal_step): 1e8 steps. */
#define FMU_MAX_INTERNAL_STEPS 100000000.0

/* A communication point matches the FMU time when they differ by at most this fraction of h:
   generous to a master that accumulates t += h (rounding drift), still catching any skipped or
   repeated step (an error of at least h). */
#define FMU_TIME_TOLERANCE 1e-3

/* Relative guard of the internal step count: N = ceil(h / max_internal_step * (1 - guard)), so
   that an h within 1e-9 (relative) above a multiple j of max_internal_step takes j internal
   steps, not j + 1.  Masters compute h as t(k+1) - t(k), which is off by a few ulp (up to
   ~1e-14 relative); such an h must not change the sub-step schedule. */
#define FMU_STEP_GUARD 1e-9

/* A step whose end t_c + h lies within this of the FMU's next grid point t_base + (k + 1) h_current
   is the same communication step (relative to h_current: 1e-9, far above the rounding of a
   master's t(k+1) - t(k), far below any deliberate change of h; plus 8 ulp of the time). */
#define FMU_SAME_STEP 1e-9

/* The internal step count N = ceil(h / max_internal_step (1 - guard)) of a new (h,
   max_internal_step), kept for the next step; 0 (logged as an error) if it would exceed
   FMU_MAX_INTERNAL_STEPS.  Apart from fmu_do_step, so the step of an unchanged h costs no set-up
   for it. */
static FMU_NOINLINE long long internal_step_count(fmu_instance *inst, double h)
{
    const double max_step = inst->s.r[FMU_R_MAX_STEP];
    double ratio = h / max_step;
    long long N;
    if (!(ratio <= FMU_MAX_INTERNAL_STEPS)) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
                "%s: communicationStepSize / max_internal_step = %g / %g needs more "
                "than %.0f internal steps; increase max_internal_step",
                inst->api->do_step, h, max_step, FMU_MAX_INTERNAL_STEPS);
        return 0;
    }
    N = (long long)ceil(ratio * (1.0 - FMU_STEP_GUARD));
    if (N < 1) N = 1;
    if (FMU_MODEL.sampled && !(fabs((double)N * max_step - h) <= FMU_STEP_GUARD * h)) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
                "%s: communicationStepSize = %.16g is not a multiple of h_control = %.16g, the "
                "period the controller inside is sampled with; take a step of k * h_control, or "
                "set h_control to a divisor of the step", inst->api->do_step, h, max_step);
        return 0;
    }
    inst->n_for_h = h;
    inst->n_for_max_step = max_step;
    inst->n_internal = N;
    inst->dt = h / (double)N;
    inst->half = 0.5 * inst->dt;
    inst->sixth = inst->dt / 6.0;
    return N;
}

static void log_step_rejected(const fmu_instance *inst, long long j, long long N, double tj,
                              double t0)
{
    fmu_log(inst, FMU_DISCARD, LOG_STATUS_ERROR,
            "%s: the state became non-finite (or the model evaluation failed) "
            "in internal step %lld of %lld at t = %.16g; the step from t = %.16g is "
            "rejected and the state before it kept (%s = %.16g). "
            "Check the inputs and parameters, or reduce the step",
            inst->api->do_step, j + 1, N, tj, t0, inst->api->last_successful_time, t0);
}

/* The N internal steps of dt = h / N from the state at t0 of a model with states, c = (c_p, c_u)
   up to date: FMU_OK with the new state in s.x, or FMU_DISCARD (logged) with s.x untouched. */
static FMU_NOINLINE fmu_status internal_steps(fmu_instance *inst, double t0, long long N)
{
    const fmu_model *m = &FMU_MODEL;
    const size_t n = m->n_x;
    const double *u = inst->s.u, *p = inst->s.p;
    const fmu_work *w = &inst->work;
    const int euler = inst->s.r[FMU_R_INTEGRATOR] == FMU_INTEGRATOR_EULER;
    const double dt = inst->dt, half = inst->half, sixth = inst->sixth;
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
            return FMU_DISCARD;
        }
        xc = xn;
    }
    /* the new state's buffer becomes the state, the old state's buffer scratch */
    if (xc == xa) inst->xa = inst->s.x;
    else inst->xb = inst->s.x;
    inst->s.x = xc;
    return FMU_OK;
}

/* The internal steps of a model with states (internal_steps), c = (c_p, c_u) brought up to date
   first; one RK4 step (N = 1, the usual co-simulation step) is taken here with less set-up, the
   same step internal_steps takes for j = 0.  Apart from fmu_do_step, so a model without states
   does not pay for its set-up. */
static FMU_NOINLINE fmu_status integrate(fmu_instance *inst, double t0, long long N)
{
    const fmu_model *m = &FMU_MODEL;
    if ((~inst->valid & (FMU_VALID_HOLD | FMU_VALID_PARAM)) && update_held(inst)) {
        fmu_log(inst, FMU_DISCARD, LOG_STATUS_ERROR,
                "%s: the model evaluation failed at t = %.16g; the step is "
                "rejected and the state before it kept (%s = %.16g)",
                inst->api->do_step, t0, inst->api->last_successful_time, t0);
        return FMU_DISCARD;
    }
    if (N != 1 || inst->s.r[FMU_R_INTEGRATOR] == FMU_INTEGRATOR_EULER) {
        return internal_steps(inst, t0, N);
    } else {
        const double dt = inst->dt, half = inst->half, sixth = inst->sixth;
        const double tj = t0 + 0.0;  /* t0 + 0 * dt of internal_steps, bit for bit (dt > 0) */
        double *xc = inst->s.x, *xn = inst->xa;
        const int fail = inst->k1_valid
            ? m->rk4k(tj, xc, inst->s.u, inst->s.p, inst->c, inst->k1, dt, half, sixth, xn,
                      &inst->work)
            : m->rk4(tj, xc, inst->s.u, inst->s.p, inst->c, dt, half, sixth, xn, &inst->work);
        if (fail || !all_finite(xn, m->n_x)) {
            log_step_rejected(inst, 0, N, tj, t0);
            return FMU_DISCARD;
        }
        inst->xa = xc;
        inst->s.x = xn;
        return FMU_OK;
    }
}

/*
 * Integrate x' = f(t, x, u, p) over [t0, t0 + h] with u held, by N = ceil(h / max_internal_step)
 * equal internal steps of dt = h / N (N is computed with a relative guard of 1e-9, so that an h
 * a few ulp above a multiple of max_internal_step gives that multiple; it is kept for the next
 * step of the same h and max_internal_step).  A step that ends within FMU_SAME_STEP of the FMU's
 * next grid point t_base + (k + 1) h_current is that grid step: its h is h_current, however the
 * master rounded t(k+1) - t(k), so masters that pass t(k+1) - t(k) and masters that pass a
 * constant h get the same sub-steps, bit for bit.  Internal times are t0 + j * dt from the
 * integer count j.  The rule is the runtime parameter integrator: classical RK4 (one call of the
 * model's rk4 per internal step; the first one's rk4k takes k1 from the output evaluation at t0
 * when the master read the outputs there: the first stage f of the staged rule, or the time-t
 * values of a closed-form step) or explicit Euler (x + dt * f(tj, x, u, p), in the same way with
 * k1 when it is f, k1_is_xdot).  A model without states only advances its time.  The new state
 * replaces x only if every internal step succeeded and every value is finite; otherwise the
 * pre-step state is kept and FMU_DISCARD returned (the step "failed": the master can read the
 * last successful time, restore an FMU state or terminate).
 */
static fmu_status step(fmu_instance *inst, double t_c, double h)
{
    const double t0 = inst->now;
    long long N;
    if (h != inst->s.h_current && inst->s.h_current > 0.0) {
        const double next = inst->s.t_base + (double)(inst->s.k + 1) * inst->s.h_current;
        if (fabs((t_c + h) - next) <= FMU_SAME_STEP * inst->s.h_current + 8.0 * DBL_EPSILON * fabs(next)) {
            h = inst->s.h_current;  /* the same grid step, rounded differently by the master */
        }
    }
    if (h == inst->n_for_h && inst->s.r[FMU_R_MAX_STEP] == inst->n_for_max_step) {
        N = inst->n_internal;
    } else {
        N = internal_step_count(inst, h);
        if (N == 0) return FMU_ERROR;
    }
    fmu_log(inst, FMU_OK, LOG_STEP, "%s: t = %.16g, h = %.16g: %lld %s steps of %.16g",
            inst->api->do_step, t0, h, N,
            inst->s.r[FMU_R_INTEGRATOR] == FMU_INTEGRATOR_EULER ? "explicit Euler" : "RK4",
            h / (double)N);
    if (FMU_MODEL.n_x > 0 && integrate(inst, t0, N) != FMU_OK) return FMU_DISCARD;
    if (h != inst->s.h_current) {
        /* a new communication step size: restart the integer count from the current time */
        inst->s.t_base = t0;
        inst->s.h_current = h;
        inst->s.k = 0;
    }
    inst->s.k += 1;
    fmu_sync_time(inst);
    inst->s.last_successful_time = inst->now;
    /* time and state changed; u and p did not, so c = (c_p, c_u) stays */
    inst->valid &= FMU_VALID_HOLD | FMU_VALID_PARAM;
    inst->k1_valid = 0;
    return FMU_OK;
}

/* fmu_do_step with every check, message and trace. */
static FMU_NOINLINE fmu_status do_step_checked(fmu_instance *inst, const char *function,
                                               double current_point, double h)
{
    const double t = inst->now;
    fmu_status status;
    if (inst->log_on[LOG_CALLS]) log_call(inst, function);
    if (!(isfinite(h) && h > 0.0)) {
        return fmu_fail(inst, "%s: communicationStepSize = %g must be finite and > 0", function, h);
    }
    if (!(fabs(current_point - t) <= FMU_TIME_TOLERANCE * h)) {
        return fmu_fail(inst, "%s: currentCommunicationPoint = %.16g does not match the FMU "
                        "time %.16g (tolerance %g * communicationStepSize); steps must follow each "
                        "other without gaps", function, current_point, t, FMU_TIME_TOLERANCE);
    }
    if (inst->s.stop_time_defined && t + h > inst->s.stop_time + FMU_TIME_TOLERANCE * h) {
        return fmu_fail(inst, "%s: the step to t = %.16g goes past stopTime = %.16g set in %s",
                        function, t + h, inst->s.stop_time, inst->api->stop_time_from);
    }
    status = step(inst, current_point, h);
    if (status == FMU_DISCARD) {
        inst->s.machine_state = ST_STEP_FAILED;
    } else if (status != FMU_OK) {
        inst->s.machine_state = ST_ERROR;
    }
    return status;
}

/* The communication step.  The common case (the h of the last step, its sub-step schedule
   cached, no trace) is taken here with its checks; every other one by do_step_checked, the same
   operations in full.  last_successful_time (may be NULL) gets the last successful time. */
fmu_status fmu_do_step_to(fmu_instance *inst, const char *function, double current_point, double h,
                          double *last_successful_time)
{
    const double t = inst->now;
    if (inst->log_on[LOG_CALLS] | inst->log_on[LOG_STEP]
        || !(h == inst->s.h_current && h == inst->n_for_h && inst->s.r[FMU_R_MAX_STEP] == inst->n_for_max_step)
        || !(fabs(current_point - t) <= FMU_TIME_TOLERANCE * h)
        || (inst->s.stop_time_defined && t + h > inst->s.stop_time + FMU_TIME_TOLERANCE * h)) {
        const fmu_status status = do_step_checked(inst, function, current_point, h);
        if (last_successful_time != NULL) *last_successful_time = inst->s.last_successful_time;
        return status;
    }
    if (FMU_MODEL.n_x > 0 && integrate(inst, t, inst->n_internal) != FMU_OK) {
        inst->s.machine_state = ST_STEP_FAILED;
        if (last_successful_time != NULL) *last_successful_time = inst->s.last_successful_time;
        return FMU_DISCARD;
    }
    inst->s.k += 1;
    inst->now = inst->s.t_base + (double)inst->s.k * inst->s.h_current;
    inst->s.last_successful_time = inst->now;
    if (last_successful_time != NULL) *last_successful_time = inst->now;
    inst->valid &= FMU_VALID_HOLD | FMU_VALID_PARAM;
    inst->k1_valid = 0;
    return FMU_OK;
}

fmu_status fmu_do_step(fmu_instance *inst, const char *function, double current_point, double h)
{
    return fmu_do_step_to(inst, function, current_point, h, NULL);
}

/* ------------------------------------------------------------------------------------------ */
/* Model Exchange: the switching points                                                       */
/* ------------------------------------------------------------------------------------------ */

/*
 * A switching point j is a sign(z_j) of the model's f whose argument depends on the time, the
 * states or the inputs (the plant: the Coulomb friction F_c sign(qd_i) of each joint, z = qd).
 * Co-Simulation evaluates sign(z_j) inside every RK4 stage, as the model says.  Model Exchange
 * hands the integration to the importer's solver, which needs a right-hand side that is smooth
 * between events, so the runtime holds a value s_j in place of sign(z_j) and reports the events
 * where it must change:
 *
 *   mode m_j = +1 or -1   (slipping)  s_j = m_j; event indicator e_j = z_j + m_j eta_j: the
 *                                     solver locates where z_j crosses -m_j eta_j, just past
 *                                     zero, where the mode is chosen anew;
 *   mode m_j = 0          (sticking)  s_j = the value in [-1, 1] that keeps z_j at rest,
 *                                     dz_j/dt = 0 (Filippov's sliding mode: the friction balances
 *                                     the other torques); e_j = 1 - |s_j|, which reaches 0 where
 *                                     the balance needs more than F_c: the joint breaks away.
 *
 * The mode of a switching point whose z_j is at zero (|z_j| <= FMU_AT_REST = 1e-8 of its nominal)
 * is chosen by where dz_j/dt points with either sign (fmu_choose_modes): +1 if z_j moves up even
 * with s_j = +1, -1 if it moves down even with s_j = -1, else 0.  The hysteresis eta_j =
 * FMU_HYSTERESIS = half that band (of the nominal) keeps a new slipping mode's indicator off zero:
 * a solver locates a crossing to its time resolution, so it stops as often just before zero as
 * just after; were e_j = z_j, a mode reversed at z_j = +1e-17 would report the same crossing
 * again at once, forever.  With it the crossing is eta_j away, inside the band, where the mode is
 * decided by dz_j/dt as above (the relations of Modelica tools carry the same kind of hysteresis).
 * Within the band the held s_j may differ from sign(z_j): a friction torque misplaced for
 * |qd| < 5e-9 rad/s, far below what any solver tolerance resolves.  dz/dt is affine in s for the
 * friction (qdd is affine in F), so the sticking values of the points at rest are one linear
 * solve (update_switching).
 */

/* |z_j| at or below this fraction of its nominal is at rest (the mode decided by dz_j/dt): far
   below any velocity the plant's solvers resolve (rtol 1e-8 of nominal 1 rad/s), far above the
   rounding of a located crossing (1e-16). */
#define FMU_AT_REST 1e-8
/* The indicator's hysteresis (fraction of the nominal): half the band, so a located crossing lies
   inside it. */
#define FMU_HYSTERESIS 0.5e-8

/* Solve the n x n system A s = b in place (partial pivoting); 1 if singular. */
static int solve_dense(double *A, double *b, size_t n)
{
    size_t i, j, k;
    for (k = 0; k < n; k++) {
        size_t piv = k;
        for (i = k + 1; i < n; i++) if (fabs(A[i * n + k]) > fabs(A[piv * n + k])) piv = i;
        if (!(fabs(A[piv * n + k]) > 0.0)) return 1;
        if (piv != k) {
            double t;
            for (j = 0; j < n; j++) { t = A[k * n + j]; A[k * n + j] = A[piv * n + j]; A[piv * n + j] = t; }
            t = b[k]; b[k] = b[piv]; b[piv] = t;
        }
        for (i = k + 1; i < n; i++) {
            const double f = A[i * n + k] / A[k * n + k];
            for (j = k; j < n; j++) A[i * n + j] -= f * A[k * n + j];
            b[i] -= f * b[k];
        }
    }
    for (k = n; k-- > 0;) {
        for (j = k + 1; j < n; j++) b[k] -= A[k * n + j] * b[j];
        b[k] /= A[k * n + k];
    }
    return 0;
}

static int zdot(fmu_instance *inst, const double *s, double *out)
{
    return FMU_MODEL.me_zdot(inst->now, inst->s.x, inst->s.u, inst->s.p, s, out, &inst->work);
}

int fmu_update_switching(fmu_instance *inst)
{
    const fmu_model *m = &FMU_MODEL;
    const size_t nz = m->n_z;
    double *s = inst->sw, *base, *col, *A, *b;
    size_t i, j, n_stick = 0;
    int *stuck;
    if ((inst->valid & FMU_VALID_S) || nz == 0) {
        inst->valid |= FMU_VALID_S;
        return 0;
    }
    for (i = 0; i < nz; i++) {
        s[i] = inst->s.m[i];
        if (inst->s.m[i] == 0.0) n_stick++;
    }
    if (n_stick > 0) {
        /* scratch: base (nz), col (nz), b (nz), A (n_stick^2), the stuck points' indices */
        base = inst->me_scratch;
        col = base + nz;
        b = col + nz;
        A = b + nz;
        stuck = (int *)(void *)(A + n_stick * n_stick);
        for (i = 0, j = 0; i < nz; i++) if (inst->s.m[i] == 0.0) stuck[j++] = (int)i;
        if (zdot(inst, s, base)) return 1;   /* s = 0 at the stuck points */
        for (j = 0; j < n_stick; j++) {
            s[stuck[j]] = 1.0;
            if (zdot(inst, s, col)) return 1;
            s[stuck[j]] = 0.0;
            for (i = 0; i < n_stick; i++) A[i * n_stick + j] = col[stuck[i]] - base[stuck[i]];
        }
        for (i = 0; i < n_stick; i++) b[i] = -base[stuck[i]];
        if (solve_dense(A, b, n_stick)) {
            for (i = 0; i < n_stick; i++) b[i] = 0.0;  /* dz/dt does not depend on s there */
        }
        for (i = 0; i < n_stick; i++) s[stuck[i]] = b[i] > 1.0 ? 1.0 : (b[i] < -1.0 ? -1.0 : b[i]);
    }
    inst->valid |= FMU_VALID_S;
    return 0;
}

int fmu_event_indicators(fmu_instance *inst, double *e)
{
    const fmu_model *m = &FMU_MODEL;
    size_t j;
    if (m->n_z == 0) return 0;
    if (m->me_z(inst->now, inst->s.x, inst->s.u, inst->s.p, e, &inst->work)) return 1;
    if (fmu_update_switching(inst)) return 1;
    for (j = 0; j < m->n_z; j++) {
        if (inst->s.m[j] == 0.0) e[j] = 1.0 - fabs(inst->sw[j]);
        else e[j] += inst->s.m[j] * FMU_HYSTERESIS * m->z_nominal[j];
    }
    return 0;
}

int fmu_choose_modes(fmu_instance *inst, int all, int *states_changed)
{
    const fmu_model *m = &FMU_MODEL;
    const size_t nz = m->n_z;
    double *z, *zd, *s;
    size_t j;
    if (nz == 0) return 0;
    inst->valid &= ~FMU_VALID_S;
    if (fmu_update_switching(inst)) return 1;   /* the sticking values before the event */
    z = inst->me_scratch;                       /* free again after update_switching */
    zd = z + nz;
    s = zd + nz;
    if (m->me_z(inst->now, inst->s.x, inst->s.u, inst->s.p, z, &inst->work)) return 1;
    memcpy(s, inst->sw, nz * sizeof(double));
    for (j = 0; j < nz; j++) {
        const double mode = inst->s.m[j];
        const double at_rest = FMU_AT_REST * m->z_nominal[j];
        double up, down, chosen;
        /* still slipping that way; a z_j at rest is decided anew even with the mode's sign (a
           solver stops just before the crossing as often as just after it) */
        if (!all && mode != 0.0 && mode * z[j] > at_rest) continue;
        if (!all && mode == 0.0 && fabs(inst->sw[j]) < 1.0) continue; /* still sticking */
        if (fabs(z[j]) > at_rest) {
            chosen = z[j] > 0.0 ? 1.0 : -1.0;                           /* moving: sign(z) */
        } else {
            s[j] = 1.0;
            if (zdot(inst, s, zd)) return 1;
            up = zd[j];
            s[j] = -1.0;
            if (zdot(inst, s, zd)) return 1;
            down = zd[j];
            chosen = up > 0.0 ? 1.0 : (down < 0.0 ? -1.0 : 0.0);
        }
        s[j] = chosen;
        if (chosen != mode) {
            fmu_log(inst, FMU_OK, LOG_EVENTS, "t = %.16g: switching point %zu (z = %.6g): mode %g -> %g%s",
                    inst->now, j, z[j], mode, chosen, chosen == 0.0 ? " (sticking)" : "");
        }
        inst->s.m[j] = chosen;
        if (chosen == 0.0 && m->z_state[j] >= 0 && inst->s.x[m->z_state[j]] != 0.0) {
            inst->s.x[m->z_state[j]] = 0.0;  /* at rest: the state the point switches on */
            if (states_changed != NULL) *states_changed = 1;
        }
    }
    inst->valid &= ~(FMU_VALID_S | FMU_VALID_XDOT | FMU_VALID_Y);  /* what depends on the modes */
    return 0;
}
