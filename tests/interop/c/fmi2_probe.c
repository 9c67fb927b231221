/*
 * fmi2_probe.c -- a test probe: an FMI 2.0 binary that records how a master calls it.
 *
 * Built as binaries/linux64/<id>.so of a copy of an FMU whose real binary was renamed
 * <id>_real.so (tests/interop/probe.py does both).  Every fmi2* function is forwarded to the
 * real binary, found next to this one; fmi2Instantiate, fmi2SetDebugLogging,
 * fmi2SetupExperiment, fmi2DoStep, fmi2EnterInitializationMode, fmi2ExitInitializationMode,
 * fmi2Terminate and fmi2FreeInstance
 * also append one line with their arguments (doubles with %.17g, so they read back exactly) to
 * the file named by the environment variable FMI2_PROBE_LOG.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef PROBE_REAL
#error "compile with -DPROBE_REAL='\"<id>_real.so\"'"
#endif

static void *real_library(void)
{
    static void *handle = NULL;
    if (handle == NULL) {
        Dl_info info;
        char path[4096];
        char *slash;
        if (!dladdr((void *)real_library, &info) || strlen(info.dli_fname) + strlen(PROBE_REAL) >= sizeof path) {
            abort();
        }
        strcpy(path, info.dli_fname);
        slash = strrchr(path, '/');
        strcpy(slash ? slash + 1 : path, PROBE_REAL);
        handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
        if (handle == NULL) {
            fprintf(stderr, "fmi2_probe: %s\n", dlerror());
            abort();
        }
    }
    return handle;
}

static void record(const char *format, ...) __attribute__((format(printf, 1, 2)));

#include <stdarg.h>
static void record(const char *format, ...)
{
    const char *name = getenv("FMI2_PROBE_LOG");
    FILE *f;
    va_list ap;
    if (name == NULL || (f = fopen(name, "a")) == NULL) return;
    va_start(ap, format);
    vfprintf(f, format, ap);
    va_end(ap);
    fputc('\n', f);
    fclose(f);
}

#define REAL(fn) ((fn##TYPE *)dlsym(real_library(), #fn))

const char *fmi2GetTypesPlatform(void) { return REAL(fmi2GetTypesPlatform)(); }
const char *fmi2GetVersion(void) { return REAL(fmi2GetVersion)(); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    record("fmi2SetDebugLogging loggingOn=%d nCategories=%zu", (int)on, n);
    return REAL(fmi2SetDebugLogging)(c, on, n, cat);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    record("fmi2Instantiate instanceName=%s fmuType=%d resourceLocation=%s visible=%d loggingOn=%d",
           instanceName ? instanceName : "(null)", (int)fmuType, resources ? resources : "(null)",
           (int)visible, (int)loggingOn);
    return REAL(fmi2Instantiate)(instanceName, fmuType, guid, resources, functions, visible, loggingOn);
}

void fmi2FreeInstance(fmi2Component c) { record("fmi2FreeInstance"); REAL(fmi2FreeInstance)(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    record("fmi2SetupExperiment toleranceDefined=%d tolerance=%.17g startTime=%.17g "
           "stopTimeDefined=%d stopTime=%.17g", (int)toleranceDefined, tolerance, startTime,
           (int)stopTimeDefined, stopTime);
    return REAL(fmi2SetupExperiment)(c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{ record("fmi2EnterInitializationMode"); return REAL(fmi2EnterInitializationMode)(c); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{ record("fmi2ExitInitializationMode"); return REAL(fmi2ExitInitializationMode)(c); }
fmi2Status fmi2Terminate(fmi2Component c) { record("fmi2Terminate"); return REAL(fmi2Terminate)(c); }
fmi2Status fmi2Reset(fmi2Component c) { record("fmi2Reset"); return REAL(fmi2Reset)(c); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{ return REAL(fmi2GetReal)(c, vr, n, v); }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{ return REAL(fmi2GetInteger)(c, vr, n, v); }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{ return REAL(fmi2GetBoolean)(c, vr, n, v); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{ return REAL(fmi2GetString)(c, vr, n, v); }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{ return REAL(fmi2SetReal)(c, vr, n, v); }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{ return REAL(fmi2SetInteger)(c, vr, n, v); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{ return REAL(fmi2SetBoolean)(c, vr, n, v); }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{ return REAL(fmi2SetString)(c, vr, n, v); }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { return REAL(fmi2GetFMUstate)(c, s); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return REAL(fmi2SetFMUstate)(c, s); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { return REAL(fmi2FreeFMUstate)(c, s); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size)
{ return REAL(fmi2SerializedFMUstateSize)(c, s, size); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size)
{ return REAL(fmi2SerializeFMUstate)(c, s, b, size); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s)
{ return REAL(fmi2DeSerializeFMUstate)(c, b, size, s); }

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk,
                                        const fmi2Real dk[], fmi2Real du[])
{ return REAL(fmi2GetDirectionalDerivative)(c, u, nu, k, nk, dk, du); }

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{ return REAL(fmi2SetRealInputDerivatives)(c, vr, n, order, v); }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[])
{ return REAL(fmi2GetRealOutputDerivatives)(c, vr, n, order, v); }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    record("fmi2DoStep currentCommunicationPoint=%.17g communicationStepSize=%.17g "
           "noSetFMUStatePriorToCurrentPoint=%d", t, h, (int)noSetPrior);
    return REAL(fmi2DoStep)(c, t, h, noSetPrior);
}
fmi2Status fmi2CancelStep(fmi2Component c) { return REAL(fmi2CancelStep)(c); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
{ return REAL(fmi2GetStatus)(c, s, v); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{ return REAL(fmi2GetRealStatus)(c, s, v); }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{ return REAL(fmi2GetIntegerStatus)(c, s, v); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{ return REAL(fmi2GetBooleanStatus)(c, s, v); }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{ return REAL(fmi2GetStringStatus)(c, s, v); }
