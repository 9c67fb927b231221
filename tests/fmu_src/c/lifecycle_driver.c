/*
 * lifecycle_driver.c -- run an FMU binary through many complete instance life cycles, for the
 * leak test under valgrind memcheck; one cycle for every API (FMI 2.0 and 3.0, Co-Simulation and
 * Model Exchange), written once over a table of the operations each version provides.
 *
 * Usage: lifecycle_driver <2|3> <cs|me> <lib.so> <token> <vr_in> <n_in> <vr_out> <n_out> <n_x>
 *                         <n_z> <cycles>
 * (FMI 2.0: the n_in inputs are the consecutive value references from vr_in, likewise the
 * outputs; FMI 3.0: vr_in and vr_out are array variables of n_in and n_out elements.)
 *
 * Each cycle: a refused instantiation (wrong token), instantiate, a refused set (NaN), reset,
 * set, initialisation, a step (Co-Simulation doStep; Model Exchange: event update, Continuous-
 * Time Mode, time, states, derivatives, event indicators, completed integrator step), a read,
 * the directional derivative, FMU state get / get in place / serialize / deserialize / set /
 * free, a corrupted blob refused, terminate, free.  FMI 2.0's allocation callbacks count live
 * blocks (the driver exits non-zero if one is left); FMI 3.0 allocates with the C library, which
 * memcheck counts.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"

static long live_blocks = 0;
static long errors_logged = 0;
static void *lib;
static int me;

static void *count_alloc(size_t n, size_t size)
{
    void *p = calloc(n == 0 ? 1 : n, size == 0 ? 1 : size);
    if (p) live_blocks++;
    return p;
}

static void count_free(void *p)
{
    if (p) live_blocks--;
    free(p);
}

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                    fmi2String category, fmi2String message, ...)
{
    (void)env; (void)name; (void)category; (void)message;
    if (status == fmi2Error) errors_logged++;
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                    fmi3String message)
{
    (void)env; (void)category; (void)message;
    if (status == fmi3Error) errors_logged++;
}

static void *fn(const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) { fprintf(stderr, "missing %s\n", name); exit(2); }
    return f;
}

#define CALL(version, name) ((fmi##version##name##TYPE *)fn("fmi" #version #name))

/* ---------------------------------------------------------------- the operations, per version */

typedef struct {
    void *(*instantiate)(const char *token);
    int (*set)(void *c, unsigned vr, size_t n, const double *v);
    int (*get)(void *c, unsigned vr, size_t n, double *v);
    int (*reset)(void *c);
    int (*initialize)(void *c);
    int (*step)(void *c, double t, double h);
    int (*me_step)(void *c, double t, double *x, size_t nx, double *z, size_t nz);
    int (*directional)(void *c, unsigned out, size_t n_out, unsigned in, size_t n_in, double *seed, double *r);
    int (*get_state)(void *c, void **s);
    int (*set_state)(void *c, void *s);
    int (*free_state)(void *c, void **s);
    int (*serialize)(void *c, void *s, unsigned char **blob, size_t *size);
    int (*deserialize)(void *c, const unsigned char *blob, size_t size, void **s);
    int (*terminate)(void *c);
    void (*free_instance)(void *c);
} api;

static fmi2CallbackFunctions cb2 = {logger2, count_alloc, count_free, NULL, NULL};

static void *i2(const char *token)
{
    return CALL(2, Instantiate)("leak", me ? fmi2ModelExchange : fmi2CoSimulation, token, "", &cb2,
                                fmi2False, fmi2False);
}
static void refs(unsigned vr, size_t n, unsigned *out) { size_t i; for (i = 0; i < n; i++) out[i] = vr + (unsigned)i; }
static int set2(void *c, unsigned vr, size_t n, const double *v) { unsigned r[64]; refs(vr, n, r); return CALL(2, SetReal)(c, r, n, v); }
static int get2(void *c, unsigned vr, size_t n, double *v) { unsigned r[64]; refs(vr, n, r); return CALL(2, GetReal)(c, r, n, v); }
static int reset2(void *c) { return CALL(2, Reset)(c); }
static int init2(void *c)
{
    int st = CALL(2, SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    st |= CALL(2, EnterInitializationMode)(c);
    return st | CALL(2, ExitInitializationMode)(c);
}
static int step2(void *c, double t, double h) { return CALL(2, DoStep)(c, t, h, fmi2True); }
static int me_step2(void *c, double t, double *x, size_t nx, double *z, size_t nz)
{
    fmi2EventInfo info;
    fmi2Boolean enter, term;
    int st = CALL(2, NewDiscreteStates)(c, &info);
    st |= CALL(2, EnterContinuousTimeMode)(c);
    st |= CALL(2, SetTime)(c, t);
    st |= CALL(2, GetContinuousStates)(c, x, nx);
    st |= CALL(2, SetContinuousStates)(c, x, nx);
    st |= CALL(2, GetDerivatives)(c, x, nx);
    st |= CALL(2, GetEventIndicators)(c, z, nz);
    st |= CALL(2, CompletedIntegratorStep)(c, fmi2True, &enter, &term);
    return st | CALL(2, EnterEventMode)(c);
}
static int dir2(void *c, unsigned out, size_t n_out, unsigned in, size_t n_in, double *seed, double *r)
{
    unsigned ro[64], ri[64];
    refs(out, n_out, ro);
    refs(in, n_in, ri);
    return CALL(2, GetDirectionalDerivative)(c, ro, n_out, ri, n_in, seed, r);
}
static int gs2(void *c, void **s) { return CALL(2, GetFMUstate)(c, s); }
static int ss2(void *c, void *s) { return CALL(2, SetFMUstate)(c, s); }
static int fs2(void *c, void **s) { return CALL(2, FreeFMUstate)(c, s); }
static int ser2(void *c, void *s, unsigned char **blob, size_t *size)
{
    int st = CALL(2, SerializedFMUstateSize)(c, s, size);
    *blob = (unsigned char *)malloc(*size);
    return st | CALL(2, SerializeFMUstate)(c, s, (fmi2Byte *)*blob, *size);
}
static int des2(void *c, const unsigned char *b, size_t n, void **s) { return CALL(2, DeSerializeFMUstate)(c, (const fmi2Byte *)b, n, s); }
static int term2(void *c) { return CALL(2, Terminate)(c); }
static void free2(void *c) { CALL(2, FreeInstance)(c); }

static void *i3(const char *token)
{
    if (me) return CALL(3, InstantiateModelExchange)("leak", token, "", 0, 0, NULL, logger3);
    return CALL(3, InstantiateCoSimulation)("leak", token, "", 0, 0, 0, 0, NULL, 0, NULL, logger3, NULL);
}
static int set3(void *c, unsigned vr, size_t n, const double *v) { return CALL(3, SetFloat64)(c, &vr, 1, v, n); }
static int get3(void *c, unsigned vr, size_t n, double *v) { return CALL(3, GetFloat64)(c, &vr, 1, v, n); }
static int reset3(void *c) { return CALL(3, Reset)(c); }
static int init3(void *c)
{
    int st = CALL(3, EnterInitializationMode)(c, 0, 0.0, 0.0, 1, 1.0);
    return st | CALL(3, ExitInitializationMode)(c);
}
static int step3(void *c, double t, double h)
{
    fmi3Boolean ev, term, early;
    double last;
    return CALL(3, DoStep)(c, t, h, 1, &ev, &term, &early, &last);
}
static int me_step3(void *c, double t, double *x, size_t nx, double *z, size_t nz)
{
    fmi3Boolean a, b, d, e, f;
    double next;
    int st = CALL(3, UpdateDiscreteStates)(c, &a, &b, &d, &e, &f, &next);
    st |= CALL(3, EnterContinuousTimeMode)(c);
    st |= CALL(3, SetTime)(c, t);
    st |= CALL(3, GetContinuousStates)(c, x, nx);
    st |= CALL(3, SetContinuousStates)(c, x, nx);
    st |= CALL(3, GetContinuousStateDerivatives)(c, x, nx);
    st |= CALL(3, GetEventIndicators)(c, z, nz);
    st |= CALL(3, CompletedIntegratorStep)(c, 1, &a, &b);
    return st | CALL(3, EnterEventMode)(c);
}
static int dir3(void *c, unsigned out, size_t n_out, unsigned in, size_t n_in, double *seed, double *r)
{
    return CALL(3, GetDirectionalDerivative)(c, &out, 1, &in, 1, seed, n_in, r, n_out);
}
static int gs3(void *c, void **s) { return CALL(3, GetFMUState)(c, s); }
static int ss3(void *c, void *s) { return CALL(3, SetFMUState)(c, s); }
static int fs3(void *c, void **s) { return CALL(3, FreeFMUState)(c, s); }
static int ser3(void *c, void *s, unsigned char **blob, size_t *size)
{
    int st = CALL(3, SerializedFMUStateSize)(c, s, size);
    *blob = (unsigned char *)malloc(*size);
    return st | CALL(3, SerializeFMUState)(c, s, *blob, *size);
}
static int des3(void *c, const unsigned char *b, size_t n, void **s) { return CALL(3, DeserializeFMUState)(c, b, n, s); }
static int term3(void *c) { return CALL(3, Terminate)(c); }
static void free3(void *c) { CALL(3, FreeInstance)(c); }

static const api API2 = {i2, set2, get2, reset2, init2, step2, me_step2, dir2, gs2, ss2, fs2, ser2, des2, term2, free2};
static const api API3 = {i3, set3, get3, reset3, init3, step3, me_step3, dir3, gs3, ss3, fs3, ser3, des3, term3, free3};

/* ---------------------------------------------------------------- one cycle, for every API */

#define CHECK(expr, want) \
    do { if ((expr) != (want)) { fprintf(stderr, "cycle %ld: %s != %s\n", c, #expr, #want); \
         return 3; } } while (0)

int main(int argc, char **argv)
{
    const api *a;
    long c, cycles;
    unsigned vin, vout;
    size_t nin, nout, nx, nz, size = 0, i;
    double u[64], y[64], seed[64], sens[64], x[1024], z[64];
    if (argc != 12) {
        fprintf(stderr, "usage: %s 2|3 cs|me lib token vr_in n_in vr_out n_out n_x n_z cycles\n", argv[0]);
        return 1;
    }
    a = argv[1][0] == '3' ? &API3 : &API2;
    me = strcmp(argv[2], "me") == 0;
    lib = dlopen(argv[3], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    vin = (unsigned)atoi(argv[5]);
    nin = (size_t)atoi(argv[6]);
    vout = (unsigned)atoi(argv[7]);
    nout = (size_t)atoi(argv[8]);
    nx = (size_t)atoi(argv[9]);
    nz = (size_t)atoi(argv[10]);
    cycles = atol(argv[11]);
    if (nin > 64 || nout > 64 || nx > 1024 || nz > 64) return 1;
    for (c = 0; c < cycles; c++) {
        void *inst, *s1 = NULL, *s2 = NULL, *s3 = NULL;
        unsigned char *blob;
        CHECK(a->instantiate("{bad}") == NULL, 1);
        inst = a->instantiate(argv[4]);
        CHECK(inst != NULL, 1);
        for (i = 0; i < nin; i++) u[i] = (i == 0) ? NAN : 0.1 * (double)i;
        CHECK(a->set(inst, vin, nin, u), 3);
        CHECK(a->reset(inst), 0);
        u[0] = 0.05;
        CHECK(a->set(inst, vin, nin, u), 0);
        CHECK(a->initialize(inst), 0);
        if (me) CHECK(a->me_step(inst, 1e-3, x, nx, z, nz), 0);
        else CHECK(a->step(inst, 0.0, 1e-3), 0);
        CHECK(a->get(inst, vout, nout, y), 0);
        for (i = 0; i < nin; i++) seed[i] = 1.0;
        CHECK(a->directional(inst, vout, nout, vin, nin, seed, sens), 0);
        CHECK(a->get_state(inst, &s1), 0);
        CHECK(a->get_state(inst, &s1), 0); /* overwrite in place */
        CHECK(a->serialize(inst, s1, &blob, &size), 0);
        CHECK(a->deserialize(inst, blob, size, &s2), 0);
        CHECK(a->set_state(inst, s2), 0);
        blob[size / 2] ^= 1;
        CHECK(a->deserialize(inst, blob, size, &s3), 3);
        CHECK(s3 == NULL, 1);
        free(blob);
        CHECK(a->set_state(inst, s1), 0); /* out of Error again */
        if (!me) CHECK(a->step(inst, 1e-3, 1e-3), 0);
        CHECK(a->free_state(inst, &s1), 0);
        CHECK(a->free_state(inst, &s2), 0);
        CHECK(a->get_state(inst, &s3), 0); /* left to the instance: freed with it */
        CHECK(a->terminate(inst), 0);
        a->free_instance(inst);
    }
    dlclose(lib);
    printf("cycles=%ld live_blocks=%ld errors_logged=%ld\n", cycles, live_blocks, errors_logged);
    return live_blocks == 0 ? 0 : 4;
}
