/*
 * lifecycle_driver.c -- run an FMU binary through many complete instance life cycles, for the
 * leak test (under valgrind memcheck).  Usage: lifecycle_driver <lib.so> <guid> <cycles>
 *
 * Each cycle: instantiate, setup, init, a refused SetReal (NaN, error path), reset, init again,
 * doStep, FMU state get / serialize / deserialize / set / free (twice), a corrupted blob refused,
 * terminate, free.  The allocation callbacks count live blocks: the driver exits non-zero if any
 * block allocated through them is still live at the end.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static long live_blocks = 0;
static long errors_logged = 0;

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

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env; (void)name; (void)category; (void)message;
    if (status == fmi2Error) errors_logged++;
}

#define LOAD(name) \
    name##TYPE *name = (name##TYPE *)dlsym(lib, #name); \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 2; }

#define CHECK(expr, want) \
    do { if ((expr) != (want)) { fprintf(stderr, "cycle %ld: %s != %s\n", c, #expr, #want); \
         return 3; } } while (0)

int main(int argc, char **argv)
{
    void *lib;
    long c, cycles;
    fmi2CallbackFunctions cb = {logger, count_alloc, count_free, NULL, NULL};
    if (argc != 4) { fprintf(stderr, "usage: %s lib.so guid cycles\n", argv[0]); return 1; }
    cycles = atol(argv[3]);
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    {
        LOAD(fmi2Instantiate) LOAD(fmi2FreeInstance) LOAD(fmi2SetupExperiment)
        LOAD(fmi2EnterInitializationMode) LOAD(fmi2ExitInitializationMode) LOAD(fmi2DoStep)
        LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2Reset) LOAD(fmi2Terminate)
        LOAD(fmi2GetFMUstate) LOAD(fmi2SetFMUstate) LOAD(fmi2FreeFMUstate)
        LOAD(fmi2SerializedFMUstateSize) LOAD(fmi2SerializeFMUstate) LOAD(fmi2DeSerializeFMUstate)
        for (c = 0; c < cycles; c++) {
            fmi2Component inst = fmi2Instantiate("leak", fmi2CoSimulation, argv[2], "", &cb,
                                                 fmi2False, fmi2False);
            fmi2FMUstate s1 = NULL, s2 = NULL, s3 = NULL;
            fmi2ValueReference vr0 = 0;
            fmi2Real nan_value = NAN, value = 0.0;
            size_t size = 0;
            fmi2Byte *blob;
            if (!inst) { fprintf(stderr, "cycle %ld: instantiate failed\n", c); return 3; }
            CHECK(fmi2SetupExperiment(inst, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
            CHECK(fmi2SetReal(inst, &vr0, 1, &nan_value), fmi2Error);
            CHECK(fmi2Reset(inst), fmi2OK);
            CHECK(fmi2SetupExperiment(inst, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
            CHECK(fmi2EnterInitializationMode(inst), fmi2OK);
            CHECK(fmi2ExitInitializationMode(inst), fmi2OK);
            CHECK(fmi2DoStep(inst, 0.0, 1e-3, fmi2True), fmi2OK);
            CHECK(fmi2GetReal(inst, &vr0, 1, &value), fmi2OK);
            CHECK(fmi2GetFMUstate(inst, &s1), fmi2OK);
            CHECK(fmi2GetFMUstate(inst, &s1), fmi2OK); /* overwrite in place */
            CHECK(fmi2SerializedFMUstateSize(inst, s1, &size), fmi2OK);
            blob = (fmi2Byte *)malloc(size);
            CHECK(fmi2SerializeFMUstate(inst, s1, blob, size), fmi2OK);
            CHECK(fmi2DeSerializeFMUstate(inst, blob, size, &s2), fmi2OK);
            CHECK(fmi2SetFMUstate(inst, s2), fmi2OK);
            blob[size / 2] ^= 1;
            CHECK(fmi2DeSerializeFMUstate(inst, blob, size, &s3), fmi2Error);
            CHECK(s3 == NULL, 1);
            free(blob);
            CHECK(fmi2SetFMUstate(inst, s1), fmi2OK); /* out of Error again */
            CHECK(fmi2DoStep(inst, 1e-3, 1e-3, fmi2True), fmi2OK);
            CHECK(fmi2FreeFMUstate(inst, &s1), fmi2OK);
            CHECK(fmi2FreeFMUstate(inst, &s2), fmi2OK);
            CHECK(fmi2Terminate(inst), fmi2OK);
            fmi2FreeInstance(inst);
        }
    }
    dlclose(lib);
    printf("cycles=%ld live_blocks=%ld errors_logged=%ld\n", cycles, live_blocks, errors_logged);
    return live_blocks == 0 ? 0 : 4;
}
