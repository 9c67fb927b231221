/*
 * fmu_operations.c -- the operations of the FMI APIs that are not the exchange or the step, each
 * written once for FMI 2.0 and FMI 3.0, Co-Simulation and Model Exchange: instantiate and free,
 * debug logging, initialisation, terminate, reset, directional and adjoint derivatives, the Model
 * Exchange calls.  Each checks its arguments and names what is wrong in its message; the entry
 * points (fmi2_functions.c, fmi3_functions.c) have checked the machine state before.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmu_runtime.h"

#define NOT_NULL(function, what, ptr) \
    do { if ((ptr) == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, what); } while (0)

/* ------------------------------------------------------------------------------------------ */
/* Instance life cycle                                                                        */
/* ------------------------------------------------------------------------------------------ */

void fmu_log_without_instance(const fmu_environment *env, const char *name, const char *fmt, ...)
{
    char message[1024];
    va_list ap;
    if (env == NULL || env->logger == NULL) return;
    va_start(ap, fmt);
    vsnprintf(message, sizeof message, fmt, ap);
    va_end(ap);
    env->logger(env->log_env, name ? name : "(NULL)", FMU_ERROR, "logStatusError", message);
}

fmu_instance *fmu_instantiate(const char *function, const fmu_environment *env,
                              const char *name, const char *token, int logging_on)
{
    const fmu_model *m = &FMU_MODEL;
    fmu_instance *inst;
    int j;
    if (name == NULL || name[0] == '\0') {
        fmu_log_without_instance(env, name, "%s: instanceName must be a non-empty string", function);
        return NULL;
    }
    if (token == NULL || strcmp(token, m->guid) != 0) {
        fmu_log_without_instance(env, name, "%s: %s mismatch: got \"%.100s\", this binary of %s has "
                                 "\"%s\"; the modelDescription.xml and the binary come from "
                                 "different builds", function, env->api->token,
                                 token ? token : "(NULL)", m->model_identifier, m->guid);
        return NULL;
    }
    if (env->interface == FMU_MODEL_EXCHANGE && m->n_x == 0) {
        fmu_log_without_instance(env, name, "%s: %s has no continuous states (its model is not an "
                                 "ODE), so it is a Co-Simulation FMU only", function,
                                 m->model_identifier);
        return NULL;
    }
    inst = fmu_instance_new(name, env);
    if (inst == NULL) {
        fmu_log_without_instance(env, name, "%s: out of memory", function);
        return NULL;
    }
    /* Errors always; loggingOn adds warnings only.  FMI 2.0.x, section 2.1.5: "The FMU
       enable/disables LogCategories which are useful for debugging according to this argument.
       Which LogCategories the FMU sets is unspecified."  logCalls, logStep and logEvents (a
       message per call) need the SetDebugLogging call: masters that instantiate with
       loggingOn = true and never call it (libcosim) would otherwise have the FMU format 8
       messages per step for nothing. */
    for (j = 0; j < LOG_N_CATEGORIES; j++) inst->log_on[j] = 0;
    inst->log_on[LOG_STATUS_ERROR] = 1;
    inst->log_on[LOG_STATUS_WARNING] = logging_on ? 1 : 0;
    fmu_instance_reset(inst);
    fmu_log(inst, FMU_OK, LOG_CALLS, "%s: %s instance \"%s\"", function, m->model_identifier, name);
    return inst;
}

void fmu_free_instance(fmu_instance *inst)
{
    fmu_free_all_states(inst);
    fmu_instance_release(inst);
}

fmu_status fmu_set_debug_logging(fmu_instance *inst, const char *function, int on, size_t n,
                                 const char *const categories[])
{
    size_t i;
    int j, which[LOG_N_CATEGORIES];
    if (n == 0) {
        for (j = 0; j < LOG_N_CATEGORIES; j++) inst->log_on[j] = on ? 1 : 0;
        return FMU_OK;
    }
    NOT_NULL(function, "categories[]", categories);
    for (j = 0; j < LOG_N_CATEGORIES; j++) which[j] = 0;
    for (i = 0; i < n; i++) {
        int found = 0;
        if (categories[i] != NULL) {
            for (j = 0; j < LOG_N_CATEGORIES; j++) {
                if (strcmp(categories[i], FMU_LOG_CATEGORY_NAMES[j]) == 0) {
                    which[j] = 1;
                    found = 1;
                }
            }
        }
        if (!found) {
            return fmu_fail(inst, "%s: unknown log category \"%s\"; the categories are "
                            "logStatusError, logStatusWarning, logCalls, logStep, logEvents",
                            function, categories[i] ? categories[i] : "(NULL)");
        }
    }
    for (j = 0; j < LOG_N_CATEGORIES; j++) {
        if (which[j]) inst->log_on[j] = on ? 1 : 0;
    }
    return FMU_OK;
}

fmu_status fmu_setup_experiment(fmu_instance *inst, const char *function, int tolerance_defined,
                                double tolerance, double start, int stop_defined, double stop)
{
    if (!isfinite(start)) {
        return fmu_fail(inst, "%s: startTime = %g is not finite", function, start);
    }
    if (stop_defined && !(isfinite(stop) && stop >= start)) {
        return fmu_fail(inst, "%s: stopTime = %g must be finite and >= startTime = %g", function,
                        stop, start);
    }
    if (tolerance_defined) {
        fmu_log(inst, FMU_OK, LOG_CALLS, "%s: tolerance %g ignored: fixed-step integration, "
                "accuracy set by max_internal_step", function, tolerance);
    }
    inst->s.start_time = start;
    inst->s.t_base = start;
    inst->s.k = 0;
    inst->s.h_current = 0.0;
    inst->s.last_successful_time = start;
    inst->s.stop_time_defined = stop_defined ? 1 : 0;
    inst->s.stop_time = stop_defined ? stop : 0.0;
    fmu_sync_time(inst);
    fmu_touch(inst);
    return FMU_OK;
}

fmu_status fmu_enter_initialization(fmu_instance *inst, const char *function)
{
    if (fmu_check_parameters(inst, function) != FMU_OK) return FMU_ERROR;
    inst->s.machine_state = ST_INITIALIZATION_MODE;
    fmu_touch(inst);
    return FMU_OK;
}

fmu_status fmu_exit_initialization(fmu_instance *inst, const char *function)
{
    size_t i;
    if (fmu_check_parameters(inst, function) != FMU_OK) return FMU_ERROR;
    fmu_touch(inst);
    if (fmu_update(inst, 0) != 0) {
        return fmu_fail(inst, "%s: evaluating the initial state x0(p) failed", function);
    }
    for (i = 0; i < FMU_MODEL.n_x; i++) {
        if (!isfinite(inst->s.x[i])) {
            return fmu_fail(inst, "%s: initial state %zu is not finite (%g); check the parameters",
                            function, i, inst->s.x[i]);
        }
    }
    inst->s.t_base = inst->s.start_time;
    inst->s.k = 0;
    inst->s.h_current = 0.0;
    inst->s.last_successful_time = inst->s.start_time;
    inst->s.machine_state = inst->interface == FMU_MODEL_EXCHANGE ? ST_EVENT_MODE : ST_STEP_COMPLETE;
    fmu_sync_time(inst);
    /* the states keep x0(p) and (Model Exchange) the modes chosen there; the rest is derived */
    inst->valid &= FMU_VALID_HOLD | FMU_VALID_PARAM;
    inst->k1_valid = 0;
    return FMU_OK;
}

fmu_status fmu_terminate(fmu_instance *inst, const char *function)
{
    (void)function;
    inst->s.machine_state = ST_TERMINATED;
    return FMU_OK;
}

fmu_status fmu_reset(fmu_instance *inst, const char *function)
{
    (void)function;
    fmu_instance_reset(inst);
    return FMU_OK;
}

fmu_status fmu_unsupported(fmu_instance *inst, const char *function, const char *reason)
{
    return fmu_fail(inst, "%s: not supported: %s", function, reason);
}

/* ------------------------------------------------------------------------------------------ */
/* Partial derivatives                                                                         */
/* ------------------------------------------------------------------------------------------ */

static const char *kind_word(fmu_kind kind)
{
    switch (kind) {
    case FMU_PARAMETER: case FMU_MAX_STEP: case FMU_INTEGRATOR: return "a parameter";
    case FMU_INPUT: return "an input";
    case FMU_OUTPUT: return "an output";
    case FMU_STATE: return "a state";
    case FMU_DERIVATIVE: return "a state derivative";
    case FMU_TIME: return "the independent variable";
    case FMU_INDICATOR: return "an event indicator";
    default: return "a variable";
    }
}

/* The rows vr names (0: unknown). */
static int rows_of(const fmu_instance *inst, unsigned vr, unsigned *first, unsigned *count)
{
    if (vr >= inst->n_refs) return 0;
    if (inst->spans == NULL) { *first = vr; *count = 1; return 1; }
    *first = inst->spans[vr].first;
    *count = inst->spans[vr].count;
    return *count > 0;
}

static const char *name_of(const fmu_instance *inst, unsigned vr, unsigned first)
{
    if (inst->spans != NULL && inst->spans[vr].name != NULL) return inst->spans[vr].name;
    return FMU_MODEL.vars[first].name;
}

/* Check the unknowns (outputs, local outputs, state derivatives) and knowns (inputs, states,
   Real parameters of the model) of a derivative call; their element counts in *n_unknown,
   *n_known. */
static fmu_status check_derivative_refs(fmu_instance *inst, const char *function,
                                        const unsigned unknowns[], size_t n_unknowns,
                                        const unsigned knowns[], size_t n_knowns,
                                        size_t *n_unknown, size_t *n_known)
{
    const fmu_model *m = &FMU_MODEL;
    size_t i;
    unsigned first, count;
    *n_unknown = *n_known = 0;
    for (i = 0; i < n_unknowns; i++) {
        fmu_kind k;
        if (!rows_of(inst, unknowns[i], &first, &count)) {
            return fmu_fail(inst, "%s: unknown value reference %u", function, (unsigned)unknowns[i]);
        }
        k = m->vars[first].kind;
        if (k != FMU_OUTPUT && k != FMU_DERIVATIVE) {
            return fmu_fail(inst, "%s: unknown %s (vr %u) is %s; unknowns must be outputs, local "
                            "outputs or state derivatives", function, name_of(inst, unknowns[i], first),
                            (unsigned)unknowns[i], kind_word(k));
        }
        *n_unknown += count;
    }
    for (i = 0; i < n_knowns; i++) {
        const fmu_variable *v;
        if (!rows_of(inst, knowns[i], &first, &count)) {
            return fmu_fail(inst, "%s: unknown value reference %u", function, (unsigned)knowns[i]);
        }
        v = &m->vars[first];
        if ((v->kind != FMU_INPUT && v->kind != FMU_STATE && v->kind != FMU_PARAMETER)
            || v->type != FMU_REAL) {
            return fmu_fail(inst, "%s: known %s (vr %u) is %s%s; knowns must be inputs, states or "
                            "model parameters of type %s", function, name_of(inst, knowns[i], first),
                            (unsigned)knowns[i], kind_word(v->kind),
                            v->type != FMU_REAL ? " of a discrete type" : "",
                            inst->api->type_names[FMU_REAL]);
        }
        *n_known += count;
    }
    return FMU_OK;
}

static fmu_status check_count(fmu_instance *inst, const char *function, const char *what,
                              size_t expected, size_t given)
{
    if (expected != given) {
        return fmu_fail(inst, "%s: %s = %zu, but the value references name %zu elements (each array "
                        "counts its elements, in row-major order)", function, what, given, expected);
    }
    return FMU_OK;
}

static double *known_slot(const fmu_variable *v, double *x, double *u, double *p)
{
    return v->kind == FMU_STATE ? x + v->index : (v->kind == FMU_INPUT ? u + v->index : p + v->index);
}

/* The argument checks both derivative calls share: NULL arrays, references, counts, a finite
   seed.  fwd: seed over the knowns, result over the unknowns (else the other way round). */
static fmu_status check_derivative_call(fmu_instance *inst, const char *function,
                                        const fmu_derivative_names *names, int fwd,
                                        const unsigned unknowns[], size_t n_unknowns,
                                        const unsigned knowns[], size_t n_knowns,
                                        const double seed[], size_t n_seed, const double result[],
                                        size_t n_result)
{
    size_t n_unknown = 0, n_known = 0, j;
    char what[64];
    if (n_unknowns > 0) {
        NOT_NULL(function, names->unknowns, unknowns);
        NOT_NULL(function, fwd ? names->result : names->seed, fwd ? (const void *)result : (const void *)seed);
    }
    if (n_knowns > 0) {
        NOT_NULL(function, names->knowns, knowns);
        NOT_NULL(function, fwd ? names->seed : names->result, fwd ? (const void *)seed : (const void *)result);
    }
    if (check_derivative_refs(inst, function, unknowns, n_unknowns, knowns, n_knowns, &n_unknown,
                              &n_known) != FMU_OK) {
        return FMU_ERROR;
    }
    if (check_count(inst, function, "nSeed", fwd ? n_known : n_unknown, n_seed) != FMU_OK) return FMU_ERROR;
    if (check_count(inst, function, "nSensitivity", fwd ? n_unknown : n_known, n_result) != FMU_OK) {
        return FMU_ERROR;
    }
    for (j = 0; j < n_seed; j++) {
        if (!isfinite(seed[j])) {
            snprintf(what, sizeof what, "%s", names->seed);
            what[strcspn(what, "[")] = '\0';
            return fmu_fail(inst, "%s: %s[%zu] = %g is not finite", function, what, j, seed[j]);
        }
    }
    return FMU_OK;
}

/*
 * result = J seed with J the partial derivatives of the unknowns (outputs y or state
 * derivatives der(x)) with respect to the knowns (inputs u, states x, parameters p), the other
 * knowns held fixed, at the current (t, x, u, p): one evaluation of the CasADi forward-mode
 * function with the seed (dx, du, dp) assembled from the knowns' seed.
 */
fmu_status fmu_directional_derivative(fmu_instance *inst, const char *function,
                                      const fmu_derivative_names *names,
                                      const unsigned unknowns[], size_t n_unknowns,
                                      const unsigned knowns[], size_t n_knowns,
                                      const double seed[], size_t n_seed, double result[],
                                      size_t n_result)
{
    const fmu_model *m = &FMU_MODEL;
    const size_t nx = m->n_x, nu = m->n_u, np = m->n_p;
    double *dx, *du, *dp, *dxdot, *dy;
    size_t i, at;
    unsigned first = 0, count = 0, j;
    if (check_derivative_call(inst, function, names, 1, unknowns, n_unknowns, knowns, n_knowns,
                              seed, n_seed, result, n_result) != FMU_OK) {
        return FMU_ERROR;
    }
    if (n_unknowns == 0) return FMU_OK;
    if (fmu_update(inst, 0) != 0) return fmu_fail(inst, "%s: evaluating the model failed", function);
    dx = inst->seed;
    du = dx + nx;
    dp = du + nu;
    dxdot = dp + np;
    dy = dxdot + nx;
    memset(inst->seed, 0, (nx + nu + np) * sizeof(double));
    for (i = 0, at = 0; i < n_knowns; i++) {
        rows_of(inst, knowns[i], &first, &count);
        for (j = 0; j < count; j++) *known_slot(&m->vars[first + j], dx, du, dp) += seed[at++];
    }
    if (m->directional(inst->now, inst->s.x, inst->s.u, inst->s.p, dx, du, dp, dxdot, dy,
                       &inst->work) != 0) {
        return fmu_fail(inst, "%s: evaluating the derivative failed", function);
    }
    for (i = 0, at = 0; i < n_unknowns; i++) {
        rows_of(inst, unknowns[i], &first, &count);
        for (j = 0; j < count; j++) {
            const fmu_variable *v = &m->vars[first + j];
            result[at++] = v->kind == FMU_DERIVATIVE ? dxdot[v->index] : dy[v->index];
        }
    }
    return FMU_OK;
}

/* result = J^T seed with J as above: one evaluation of the CasADi reverse-mode function. */
fmu_status fmu_adjoint_derivative(fmu_instance *inst, const char *function,
                                  const fmu_derivative_names *names, fmu_adjoint_function adjoint,
                                  const unsigned unknowns[], size_t n_unknowns,
                                  const unsigned knowns[], size_t n_knowns,
                                  const double seed[], size_t n_seed, double result[],
                                  size_t n_result)
{
    const fmu_model *m = &FMU_MODEL;
    const size_t nx = m->n_x, nu = m->n_u, ny = m->n_y;
    double *wxdot, *wy, *ax, *au, *ap;
    size_t i, at;
    unsigned first = 0, count = 0, j;
    if (check_derivative_call(inst, function, names, 0, unknowns, n_unknowns, knowns, n_knowns,
                              seed, n_seed, result, n_result) != FMU_OK) {
        return FMU_ERROR;
    }
    if (n_knowns == 0) return FMU_OK;
    if (adjoint == NULL || inst->buf2 == NULL) {
        return fmu_fail(inst, "%s: this binary has no adjoint function", function);
    }
    if (fmu_update(inst, 0) != 0) return fmu_fail(inst, "%s: evaluating the model failed", function);
    wxdot = inst->buf2;
    wy = wxdot + nx;
    ax = wy + ny;
    au = ax + nx;
    ap = au + nu;
    memset(inst->buf2, 0, (nx + ny) * sizeof(double));
    for (i = 0, at = 0; i < n_unknowns; i++) {
        rows_of(inst, unknowns[i], &first, &count);
        for (j = 0; j < count; j++) {
            const fmu_variable *v = &m->vars[first + j];
            (v->kind == FMU_DERIVATIVE ? wxdot : wy)[v->index] += seed[at++];
        }
    }
    if (adjoint(inst->now, inst->s.x, inst->s.u, inst->s.p, wxdot, wy, ax, au, ap, &inst->work2) != 0) {
        return fmu_fail(inst, "%s: evaluating the derivative failed", function);
    }
    for (i = 0, at = 0; i < n_knowns; i++) {
        rows_of(inst, knowns[i], &first, &count);
        for (j = 0; j < count; j++) result[at++] = *known_slot(&m->vars[first + j], ax, au, ap);
    }
    return FMU_OK;
}

/* ------------------------------------------------------------------------------------------ */
/* Model Exchange                                                                              */
/* ------------------------------------------------------------------------------------------ */

static fmu_status check_vector(fmu_instance *inst, const char *function, const void *values,
                               size_t n, size_t expected, const char *what)
{
    if (expected > 0 && values == NULL) {
        return fmu_fail(inst, "%s: argument %s is NULL", function, what);
    }
    if (n != expected) {
        return fmu_fail(inst, "%s: %zu values given, but this FMU has %zu %s", function, n, expected,
                        strcmp(what, "eventIndicators[]") == 0 ? "event indicators" : "continuous states");
    }
    return FMU_OK;
}

fmu_status fmu_me_set_time(fmu_instance *inst, const char *function, double t)
{
    if (!isfinite(t)) return fmu_fail(inst, "%s: time = %g is not finite", function, t);
    fmu_set_time(inst, t);
    return FMU_OK;
}

fmu_status fmu_me_set_states(fmu_instance *inst, const char *function, const double x[], size_t n)
{
    size_t i;
    if (check_vector(inst, function, x, n, FMU_MODEL.n_x, "x[]") != FMU_OK) return FMU_ERROR;
    for (i = 0; i < n; i++) {
        if (!isfinite(x[i])) {
            return fmu_fail(inst, "%s: x[%zu] = %g is not finite; the states keep their values",
                            function, i, x[i]);
        }
    }
    memcpy(inst->s.x, x, n * sizeof(double));
    inst->valid &= FMU_VALID_HOLD | FMU_VALID_PARAM;
    inst->k1_valid = 0;
    return FMU_OK;
}

fmu_status fmu_me_get_states(fmu_instance *inst, const char *function, double x[], size_t n)
{
    if (check_vector(inst, function, x, n, FMU_MODEL.n_x, "x[]") != FMU_OK) return FMU_ERROR;
    if (fmu_update(inst, 0) != 0) return fmu_fail(inst, "%s: evaluating the initial state x0(p) failed", function);
    memcpy(x, inst->s.x, n * sizeof(double));
    return FMU_OK;
}

fmu_status fmu_me_get_derivatives(fmu_instance *inst, const char *function, double dx[], size_t n)
{
    size_t i;
    if (check_vector(inst, function, dx, n, FMU_MODEL.n_x, "derivatives[]") != FMU_OK) return FMU_ERROR;
    if (fmu_update(inst, FMU_VALID_XDOT) != 0) {
        return fmu_fail(inst, "%s: evaluating the derivatives failed at t = %.16g", function, inst->now);
    }
    for (i = 0; i < n; i++) {
        if (!isfinite(inst->xdot[i])) {
            fmu_log(inst, FMU_DISCARD, LOG_STATUS_ERROR, "%s: der(x)[%zu] = %g is not finite at t = "
                    "%.16g; reduce the solver's step or check the inputs and parameters", function,
                    i, inst->xdot[i], inst->now);
            memcpy(dx, inst->xdot, n * sizeof(double));
            return FMU_DISCARD;
        }
    }
    memcpy(dx, inst->xdot, n * sizeof(double));
    return FMU_OK;
}

fmu_status fmu_me_get_nominals(fmu_instance *inst, const char *function, double nominal[], size_t n)
{
    const fmu_model *m = &FMU_MODEL;
    size_t i;
    if (check_vector(inst, function, nominal, n, m->n_x, "x_nominal[]") != FMU_OK) return FMU_ERROR;
    for (i = 0; i < m->n_vars; i++) {
        if (m->vars[i].kind == FMU_STATE) nominal[m->vars[i].index] = m->vars[i].nominal;
    }
    return FMU_OK;
}

fmu_status fmu_me_get_event_indicators(fmu_instance *inst, const char *function, double e[], size_t n)
{
    if (check_vector(inst, function, e, n, FMU_MODEL.n_z, "eventIndicators[]") != FMU_OK) return FMU_ERROR;
    if (n == 0) return FMU_OK;
    if (fmu_update(inst, 0) != 0 || fmu_event_indicators(inst, e) != 0) {
        return fmu_fail(inst, "%s: evaluating the event indicators failed at t = %.16g", function,
                        inst->now);
    }
    return FMU_OK;
}

fmu_status fmu_me_update_discrete_states(fmu_instance *inst, const char *function,
                                         int *states_changed)
{
    *states_changed = 0;
    if (fmu_choose_modes(inst, 0, states_changed) != 0) {
        return fmu_fail(inst, "%s: evaluating the switching points failed at t = %.16g", function,
                        inst->now);
    }
    return FMU_OK;
}

fmu_status fmu_me_enter_event_mode(fmu_instance *inst)
{
    inst->s.machine_state = ST_EVENT_MODE;
    return FMU_OK;
}

fmu_status fmu_me_enter_continuous_time_mode(fmu_instance *inst, const char *function)
{
    (void)function;
    inst->s.machine_state = ST_CONTINUOUS_TIME_MODE;
    return FMU_OK;
}

fmu_status fmu_me_completed_integrator_step(fmu_instance *inst, const char *function, int no_set_prior,
                                            void *enter_event_mode, void *terminate_simulation,
                                            size_t flag_size)
{
    (void)no_set_prior;
    if (enter_event_mode == NULL || terminate_simulation == NULL) {
        return fmu_fail(inst, "%s: argument %s is NULL", function,
                        enter_event_mode == NULL ? "enterEventMode" : "terminateSimulation");
    }
    memset(enter_event_mode, 0, flag_size);      /* no step events: the modes change at state */
    memset(terminate_simulation, 0, flag_size);  /* events only */
    return FMU_OK;
}
