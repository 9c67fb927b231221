/*
 * lifecycle_driver3.c -- run an FMI 3.0 FMU binary through many complete instance life cycles,
 * for the leak test under valgrind memcheck (FMI 3.0 has no allocation callbacks: memcheck is
 * the count).  Usage: lifecycle_driver3 <lib.so> <token> <vr input> <n input> <vr output>
 * <n output> <cycles>
 *
 * Each cycle: a refused instantiation (wrong token), instantiate, a refused SetFloat64 (NaN),
 * reset, initialisation, doStep, FMU state get / serialize / deserialize / set / free, a
 * corrupted blob refused, directional and adjoint derivatives, terminate, free.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

static long errors_logged = 0;

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    (void)env; (void)category; (void)message;
    if (status == fmi3Error) errors_logged++;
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
    fmi3ValueReference vin, vout;
    size_t nin, nout, size = 0, i;
    double u[64], y[64], seed[64], sens[64];
    fmi3Boolean ev, term, early;
    double last;
    if (argc != 8) {
        fprintf(stderr, "usage: %s lib token vr_in n_in vr_out n_out cycles\n", argv[0]);
        return 1;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    vin = (fmi3ValueReference)atoi(argv[3]);
    nin = (size_t)atoi(argv[4]);
    vout = (fmi3ValueReference)atoi(argv[5]);
    nout = (size_t)atoi(argv[6]);
    cycles = atol(argv[7]);
    if (nin > 64 || nout > 64) return 1;
    {
        LOAD(fmi3InstantiateCoSimulation) LOAD(fmi3FreeInstance) LOAD(fmi3EnterInitializationMode)
        LOAD(fmi3ExitInitializationMode) LOAD(fmi3SetFloat64) LOAD(fmi3GetFloat64) LOAD(fmi3Reset)
        LOAD(fmi3DoStep) LOAD(fmi3GetFMUState) LOAD(fmi3SetFMUState) LOAD(fmi3FreeFMUState)
        LOAD(fmi3SerializedFMUStateSize) LOAD(fmi3SerializeFMUState) LOAD(fmi3DeserializeFMUState)
        LOAD(fmi3GetDirectionalDerivative) LOAD(fmi3GetAdjointDerivative) LOAD(fmi3Terminate)
        for (c = 0; c < cycles; c++) {
            fmi3Instance inst;
            fmi3FMUState st = NULL, st2 = NULL;
            unsigned char *blob;
            CHECK(fmi3InstantiateCoSimulation("x", "{bad}", "", 0, 0, 0, 0, NULL, 0, NULL, logger,
                                              NULL) == NULL, 1);
            inst = fmi3InstantiateCoSimulation("driver", argv[2], "", 0, 0, 0, 0, NULL, 0, NULL,
                                               logger, NULL);
            CHECK(inst != NULL, 1);
            for (i = 0; i < nin; i++) u[i] = (i == 0) ? NAN : 0.1 * (double)i;
            CHECK(fmi3SetFloat64(inst, &vin, 1, u, nin), fmi3Error);
            CHECK(fmi3Reset(inst), fmi3OK);
            u[0] = 0.05;
            CHECK(fmi3SetFloat64(inst, &vin, 1, u, nin), fmi3OK);
            CHECK(fmi3EnterInitializationMode(inst, 0, 0.0, 0.0, 1, 1.0), fmi3OK);
            CHECK(fmi3ExitInitializationMode(inst), fmi3OK);
            CHECK(fmi3DoStep(inst, 0.0, 1e-3, 1, &ev, &term, &early, &last), fmi3OK);
            CHECK(fmi3GetFMUState(inst, &st), fmi3OK);
            CHECK(fmi3SerializedFMUStateSize(inst, st, &size), fmi3OK);
            blob = (unsigned char *)malloc(size);
            CHECK(fmi3SerializeFMUState(inst, st, blob, size), fmi3OK);
            CHECK(fmi3DeserializeFMUState(inst, blob, size, &st2), fmi3OK);
            CHECK(fmi3DoStep(inst, 1e-3, 1e-3, 1, &ev, &term, &early, &last), fmi3OK);
            CHECK(fmi3SetFMUState(inst, st2), fmi3OK);
            CHECK(fmi3GetFloat64(inst, &vout, 1, y, nout), fmi3OK);
            for (i = 0; i < nin; i++) seed[i] = 1.0;
            CHECK(fmi3GetDirectionalDerivative(inst, &vout, 1, &vin, 1, seed, nin, sens, nout),
                  fmi3OK);
            for (i = 0; i < nout; i++) seed[i] = 1.0;
            CHECK(fmi3GetAdjointDerivative(inst, &vout, 1, &vin, 1, seed, nout, sens, nin), fmi3OK);
            CHECK(fmi3FreeFMUState(inst, &st), fmi3OK);
            blob[size / 2] ^= 0x5a;
            CHECK(fmi3DeserializeFMUState(inst, blob, size, &st), fmi3Error);
            free(blob);
            CHECK(fmi3Reset(inst), fmi3OK);
            CHECK(fmi3FreeFMUState(inst, &st2), fmi3OK);
            CHECK(fmi3EnterInitializationMode(inst, 0, 0.0, 0.0, 0, 0.0), fmi3OK);
            CHECK(fmi3ExitInitializationMode(inst), fmi3OK);
            CHECK(fmi3DoStep(inst, 0.0, 1e-3, 1, &ev, &term, &early, &last), fmi3OK);
            CHECK(fmi3Terminate(inst), fmi3OK);
            fmi3FreeInstance(inst);
        }
    }
    printf("cycles=%ld errors_logged=%ld\n", cycles, errors_logged);
    dlclose(lib);
    return 0;
}
