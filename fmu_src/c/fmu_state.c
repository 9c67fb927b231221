/*
 * fmu_state.c -- FMU state snapshots and their serialised form, for every API.
 *
 * Each instance keeps the list of the FMU states it handed out (from get or deserialize) until
 * they are freed.  A pointer is taken as one of its states only if it is in that list: the
 * runtime never reads through a pointer it did not allocate for this instance, so a state of
 * another instance, of another binary, an already freed one or an uninitialised pointer is told
 * apart from a live one without touching it.  The states still live at fmu_free_instance are
 * released with the instance.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmu_runtime.h"

static size_t n_snapshot_doubles(void)
{
    const fmu_model *m = &FMU_MODEL;
    return m->n_p + m->n_u + m->n_x + FMU_N_R + m->n_z;
}

static fmu_snapshot *snapshot_new(fmu_instance *inst)
{
    const fmu_model *m = &FMU_MODEL;
    fmu_snapshot *snap = (fmu_snapshot *)inst->allocate(
        1, sizeof(fmu_snapshot) + (n_snapshot_doubles() + 1) * sizeof(double));
    if (snap == NULL) return NULL;
    snap->p = (double *)(void *)(snap + 1);
    snap->u = snap->p + m->n_p;
    snap->x = snap->u + m->n_u;
    snap->r = snap->x + m->n_x;
    snap->m = snap->r + FMU_N_R;
    snap->next = inst->states;
    inst->states = snap;
    return snap;
}

/* Whether state is one of the live FMU states of this instance (compares pointers only). */
static int owned(const fmu_instance *inst, const void *state)
{
    const fmu_snapshot *s;
    for (s = inst->states; s != NULL; s = s->next) {
        if ((const void *)s == state) return 1;
    }
    return 0;
}

static void snapshot_free(fmu_instance *inst, fmu_snapshot *snap)
{
    fmu_snapshot **link = &inst->states;
    while (*link != NULL && *link != snap) link = &(*link)->next;
    if (*link == snap) *link = snap->next;
    inst->release(snap);
}

void fmu_free_all_states(fmu_instance *inst)
{
    while (inst->states != NULL) snapshot_free(inst, inst->states);
}

/* Copy the variable part (the pointers stay: they point into each snapshot's own block; the
   instance's x is wherever the last step left it, so each array is copied on its own). */
static void snapshot_copy(fmu_snapshot *dst, const fmu_snapshot *src)
{
    const fmu_model *m = &FMU_MODEL;
    fmu_snapshot keep = *dst;
    *dst = *src;
    dst->next = keep.next;
    dst->p = keep.p;
    dst->u = keep.u;
    dst->x = keep.x;
    dst->r = keep.r;
    dst->m = keep.m;
    memcpy(dst->p, src->p, m->n_p * sizeof(double));
    memcpy(dst->u, src->u, m->n_u * sizeof(double));
    memcpy(dst->x, src->x, m->n_x * sizeof(double));
    memcpy(dst->r, src->r, FMU_N_R * sizeof(double));
    memcpy(dst->m, src->m, m->n_z * sizeof(double));
}

static fmu_status not_a_state(fmu_instance *inst, const char *function, const char *what)
{
    return fmu_fail(inst, "%s: %s is not an FMU state of %s instance \"%s\" (not returned by its "
                    "%s, or already freed)", function, what, FMU_MODEL.model_identifier,
                    inst->instance_name, inst->api->get_state);
}

/* The snapshot a get or deserialize writes into: *state if it is one of ours, a new one if it
   is NULL or (with a warning: FMI leaves *state unspecified on input, and importers pass
   uninitialised pointers) not one of ours. */
static fmu_snapshot *target_of(fmu_instance *inst, const char *function, void **state, int *fresh,
                               fmu_status *status)
{
    fmu_snapshot *snap = (fmu_snapshot *)*state;
    *fresh = 0;
    if (snap != NULL && owned(inst, snap)) return snap;
    if (snap != NULL) {
        fmu_log(inst, FMU_WARNING, LOG_STATUS_WARNING,
                "%s: *%s = %p is not an FMU state of this instance (uninitialised, freed, or of "
                "another instance): a new FMU state is allocated in its place and the pointer "
                "given is left alone", function, inst->api->state_arg, *state);
        *status = FMU_WARNING;
    }
    snap = snapshot_new(inst);
    *fresh = 1;
    return snap;
}

fmu_status fmu_get_state(fmu_instance *inst, const char *function, void **state)
{
    fmu_snapshot *snap;
    fmu_status status = FMU_OK;
    int fresh;
    if (state == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, inst->api->state_arg);
    snap = target_of(inst, function, state, &fresh, &status);
    if (snap == NULL) return fmu_fail(inst, "%s: out of memory", function);
    snapshot_copy(snap, &inst->s);
    *state = snap;
    return status;
}

fmu_status fmu_set_state(fmu_instance *inst, const char *function, void *state)
{
    if (state == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, inst->api->state_arg);
    if (!owned(inst, state)) return not_a_state(inst, function, inst->api->state_arg);
    snapshot_copy(&inst->s, (const fmu_snapshot *)state);
    fmu_sync_time(inst);
    fmu_touch(inst);
    return FMU_OK;
}

fmu_status fmu_free_state(fmu_instance *inst, const char *function, void **state)
{
    char what[32];
    if (state == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, inst->api->state_arg);
    if (*state == NULL) return FMU_OK;
    snprintf(what, sizeof what, "*%s", inst->api->state_arg);
    if (!owned(inst, *state)) return not_a_state(inst, function, what);
    snapshot_free(inst, (fmu_snapshot *)*state);
    *state = NULL;
    return FMU_OK;
}

/*
 * Serialised layout (native byte order), FMU_BLOB_VERSION 3:
 *   char[8]  tag "ARNNFMUS"
 *   uint32   format version
 *   uint32   total size in bytes
 *   char[48] GUID of the model (zero padded): a blob of another model is refused
 *   uint32   n_p, n_u, n_x, n_z, interface (0 Co-Simulation, 1 Model Exchange)
 *   int32    machine state, stop_time_defined
 *   double   start_time, stop_time, t_base, h_current, last_successful_time, max_internal_step,
 *            integrator
 *   int64    k
 *   double   p[n_p], u[n_u], x[n_x], m[n_z]
 *   uint64   FNV-1a checksum of all bytes before it
 */
#define FMU_BLOB_TAG "ARNNFMUS"
#define FMU_BLOB_VERSION 3u
#define FMU_GUID_BYTES 48

static size_t header_size(void)
{
    return 8 + 4 + 4 + FMU_GUID_BYTES + 5 * 4 + 2 * 4 + 7 * 8 + 8;
}

size_t fmu_blob_size(void)
{
    const fmu_model *m = &FMU_MODEL;
    return header_size() + (m->n_p + m->n_u + m->n_x + m->n_z) * sizeof(double) + 8;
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

static void serialize(const fmu_instance *inst, const fmu_snapshot *snap, unsigned char *out)
{
    const fmu_model *m = &FMU_MODEL;
    unsigned char *q = out;
    unsigned int version = FMU_BLOB_VERSION, size = (unsigned int)fmu_blob_size();
    unsigned int np = (unsigned int)m->n_p, nu = (unsigned int)m->n_u, nx = (unsigned int)m->n_x;
    unsigned int nz = (unsigned int)m->n_z, interface = (unsigned int)inst->interface;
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
    PUT(q, nz);
    PUT(q, interface);
    PUT(q, ms);
    PUT(q, std);
    PUT(q, snap->start_time);
    PUT(q, snap->stop_time);
    PUT(q, snap->t_base);
    PUT(q, snap->h_current);
    PUT(q, snap->last_successful_time);
    PUT(q, snap->r[FMU_R_MAX_STEP]);
    PUT(q, snap->r[FMU_R_INTEGRATOR]);
    PUT(q, k);
    memcpy(q, snap->p, m->n_p * sizeof(double));
    q += m->n_p * sizeof(double);
    memcpy(q, snap->u, m->n_u * sizeof(double));
    q += m->n_u * sizeof(double);
    memcpy(q, snap->x, m->n_x * sizeof(double));
    q += m->n_x * sizeof(double);
    memcpy(q, snap->m, m->n_z * sizeof(double));
    q += m->n_z * sizeof(double);
    sum = fnv1a(out, (size_t)(q - out));
    PUT(q, sum);
}

/* The machine states an FMU state of the interface may record. */
static int valid_snapshot_state(fmu_interface interface, int ms)
{
    const int common = ST_INSTANTIATED | ST_INITIALIZATION_MODE | ST_TERMINATED | ST_ERROR;
    const int cs = ST_STEP_COMPLETE | ST_STEP_FAILED | ST_STEP_CANCELED;
    const int me = ST_EVENT_MODE | ST_CONTINUOUS_TIME_MODE;
    int allowed = common | (interface == FMU_MODEL_EXCHANGE ? me : cs);
    return ms != 0 && (ms & (ms - 1)) == 0 && (ms & allowed) != 0;
}

/* 0 on success, otherwise fills why (a message) and leaves snap untouched. */
static int deserialize(const fmu_instance *inst, const unsigned char *blob, size_t size,
                       fmu_snapshot *snap, const char **why)
{
    const fmu_model *m = &FMU_MODEL;
    const unsigned char *q = blob;
    unsigned int version, stored_size, np, nu, nx, nz, interface;
    char guid[FMU_GUID_BYTES], own[FMU_GUID_BYTES];
    unsigned long long sum, expected;
    fmu_snapshot tmp;
    double r[FMU_N_R];
    size_t i;
    const size_t body = fmu_blob_size() - 8;

    if (size < header_size() + 8) { *why = "the blob is shorter than the header (truncated?)"; return 1; }
    if (memcmp(q, FMU_BLOB_TAG, 8) != 0) { *why = "the blob does not start with the format tag ARNNFMUS (not an FMU state of this runtime)"; return 1; }
    q += 8;
    GET(q, version);
    GET(q, stored_size);
    if (version != FMU_BLOB_VERSION) { *why = "the blob has an unknown format version"; return 1; }
    if (stored_size != size) { *why = "the blob size does not match the size it records (truncated or padded)"; return 1; }
    if (size != fmu_blob_size()) { *why = "the blob size does not fit this model (a state of another model?)"; return 1; }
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
    GET(q, nz);
    GET(q, interface);
    if (np != m->n_p || nu != m->n_u || nx != m->n_x || nz != m->n_z) { *why = "the blob sizes do not fit this model"; return 1; }
    if (interface != (unsigned int)inst->interface) {
        *why = "the blob was saved by an instance of the other interface (Co-Simulation or Model Exchange)";
        return 1;
    }
    GET(q, tmp.machine_state);
    GET(q, tmp.stop_time_defined);
    GET(q, tmp.start_time);
    GET(q, tmp.stop_time);
    GET(q, tmp.t_base);
    GET(q, tmp.h_current);
    GET(q, tmp.last_successful_time);
    GET(q, r[FMU_R_MAX_STEP]);
    GET(q, r[FMU_R_INTEGRATOR]);
    GET(q, tmp.k);
    if (!valid_snapshot_state(inst->interface, tmp.machine_state)) { *why = "the blob records an invalid machine state"; return 1; }
    if (!(isfinite(tmp.start_time) && isfinite(tmp.stop_time) && isfinite(tmp.t_base)
          && isfinite(tmp.h_current) && tmp.h_current >= 0.0 && isfinite(tmp.last_successful_time)
          && isfinite(r[FMU_R_MAX_STEP]) && r[FMU_R_MAX_STEP] > 0.0 && tmp.k >= 0
          && (r[FMU_R_INTEGRATOR] == FMU_INTEGRATOR_RK4 || r[FMU_R_INTEGRATOR] == FMU_INTEGRATOR_EULER))) {
        *why = "the blob holds a non-finite or out-of-range time or step value";
        return 1;
    }
    for (i = 0; i < m->n_p + m->n_u + m->n_x + m->n_z; i++) {
        double v;
        memcpy(&v, q + i * sizeof(double), sizeof v);
        if (!isfinite(v)) { *why = "the blob holds a non-finite parameter, input or state"; return 1; }
        if (i >= m->n_p + m->n_u + m->n_x && v != 0.0 && v != 1.0 && v != -1.0) {
            *why = "the blob holds a switching mode other than -1, 0 or 1";
            return 1;
        }
    }
    for (i = 0; i < m->n_vars; i++) {
        const fmu_variable *var = &m->vars[i];
        double v;
        if (var->kind != FMU_PARAMETER) continue;
        memcpy(&v, q + (size_t)var->index * sizeof(double), sizeof v);
        if (!fmu_accepts(var, v)) { *why = "the blob holds a parameter outside its accepted range"; return 1; }
    }
    tmp.next = snap->next;
    tmp.p = snap->p;
    tmp.u = snap->u;
    tmp.x = snap->x;
    tmp.r = snap->r;
    tmp.m = snap->m;
    *snap = tmp;
    snap->r[FMU_R_MAX_STEP] = r[FMU_R_MAX_STEP];
    snap->r[FMU_R_INTEGRATOR] = r[FMU_R_INTEGRATOR];
    memcpy(snap->p, q, m->n_p * sizeof(double));
    q += m->n_p * sizeof(double);
    memcpy(snap->u, q, m->n_u * sizeof(double));
    q += m->n_u * sizeof(double);
    memcpy(snap->x, q, m->n_x * sizeof(double));
    q += m->n_x * sizeof(double);
    memcpy(snap->m, q, m->n_z * sizeof(double));
    return 0;
}

fmu_status fmu_serialized_size(fmu_instance *inst, const char *function, void *state, size_t *size)
{
    if (state == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, inst->api->state_arg);
    if (size == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, "size");
    if (!owned(inst, state)) return not_a_state(inst, function, inst->api->state_arg);
    *size = fmu_blob_size();
    return FMU_OK;
}

fmu_status fmu_serialize_state(fmu_instance *inst, const char *function, void *state,
                               unsigned char *out, size_t size)
{
    if (state == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, inst->api->state_arg);
    if (out == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, "serializedState[]");
    if (!owned(inst, state)) return not_a_state(inst, function, inst->api->state_arg);
    if (size < fmu_blob_size()) {
        return fmu_fail(inst, "%s: buffer of %zu bytes is too small, %zu needed (ask %s)", function,
                        size, fmu_blob_size(), inst->api->serialized_size);
    }
    serialize(inst, (const fmu_snapshot *)state, out);
    return FMU_OK;
}

fmu_status fmu_deserialize_state(fmu_instance *inst, const char *function,
                                 const unsigned char *blob, size_t size, void **state)
{
    fmu_snapshot *snap;
    fmu_status status = FMU_OK;
    const char *why = "";
    int fresh;
    if (blob == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, "serializedState[]");
    if (state == NULL) return fmu_fail(inst, "%s: argument %s is NULL", function, inst->api->state_arg);
    snap = target_of(inst, function, state, &fresh, &status);
    if (snap == NULL) return fmu_fail(inst, "%s: out of memory", function);
    if (deserialize(inst, blob, size, snap, &why) != 0) {
        if (fresh) snapshot_free(inst, snap);
        return fmu_fail(inst, "%s: refused: %s", function, why);
    }
    *state = snap;
    return status;
}
