/*
 * fmu_driver.c -- run one FMI 2.0 Co-Simulation binary through a script read from stdin and
 * print what it computes.  One source, two builds: natively with gcc (dlopen) for the
 * binaries/linux64 .so, and with mingw-w64 (LoadLibrary) into a .exe that runs the
 * binaries/win64 .dll under Wine.  Usage:
 *
 *     fmu_driver <binary> <guid> <resource-uri> < script
 *
 * It instantiates (fmi2CoSimulation, the given GUID and resource location), calls
 * fmi2SetupExperiment(startTime 0, no tolerance, no stop time), then runs the script, one
 * command per line:
 *
 *     set <vr> <bits>     fmi2SetReal of one value: a parameter or start value before "init",
 *                         an input after it (held until set again)
 *     get <vr> ...        the value references read (fmi2GetReal) and printed from now on
 *     init                fmi2EnterInitializationMode, fmi2ExitInitializationMode, print a row
 *     step <bits> <n>     n calls of fmi2DoStep of that communication step, a row after each
 *
 * and at the end of the script fmi2Terminate and fmi2FreeInstance.  Every real in the script
 * is given as the 16 hex digits of its IEEE 754 bits, so that both builds read the same double
 * whatever their C library's strtod does.  A row is the current time and every "get" value,
 * printed with %.17g (which round-trips a double exactly).
 *
 * Any call that does not return fmi2OK (or an instantiate that returns NULL) ends the run:
 * the driver names the call, the status and the script line on stderr, frees the instance and
 * exits with status 3.  The FMU's log messages go to stderr.  Exit 1: bad usage or script,
 * 2: the binary or one of its functions cannot be loaded.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "driver_platform.h"

#define MAX_GET 1024

static const char *status_name(fmi2Status s)
{
    static const char *names[] = {"fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error",
                                  "fmi2Fatal", "fmi2Pending"};
    return (s >= fmi2OK && s <= fmi2Pending) ? names[s] : "(not an fmi2Status)";
}

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list args;
    (void)env;
    fprintf(stderr, "[%s] %s %s: ", status_name(status), name, category);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

/* The FMI functions the driver calls, looked up by name. */
static fmi2InstantiateTYPE *instantiate;
static fmi2FreeInstanceTYPE *free_instance;
static fmi2SetupExperimentTYPE *setup_experiment;
static fmi2EnterInitializationModeTYPE *enter_initialization_mode;
static fmi2ExitInitializationModeTYPE *exit_initialization_mode;
static fmi2SetRealTYPE *set_real;
static fmi2GetRealTYPE *get_real;
static fmi2DoStepTYPE *do_step;
static fmi2TerminateTYPE *terminate;

static int load(void *lib)
{
    const driver_symbol table[] = {
        {(void **)&instantiate, "fmi2Instantiate"},
        {(void **)&free_instance, "fmi2FreeInstance"},
        {(void **)&setup_experiment, "fmi2SetupExperiment"},
        {(void **)&enter_initialization_mode, "fmi2EnterInitializationMode"},
        {(void **)&exit_initialization_mode, "fmi2ExitInitializationMode"},
        {(void **)&set_real, "fmi2SetReal"},
        {(void **)&get_real, "fmi2GetReal"},
        {(void **)&do_step, "fmi2DoStep"},
        {(void **)&terminate, "fmi2Terminate"},
    };
    return load_symbols(lib, table, sizeof table / sizeof table[0], "fmu_driver");
}

static fmi2Component inst;
static long line_no;

/* Stop the run if a call did not return fmi2OK. */
static void check(fmi2Status s, const char *call)
{
    if (s == fmi2OK) return;
    fprintf(stderr, "fmu_driver: %s returned %s (script line %ld)\n", call, status_name(s), line_no);
    free_instance(inst);
    exit(3);
}

static void print_row(double t, const fmi2ValueReference *vr, size_t n)
{
    static fmi2Real values[MAX_GET];
    size_t i;
    check(get_real(inst, vr, n, values), "fmi2GetReal");
    printf("%.17g", t);
    for (i = 0; i < n; i++) printf(" %.17g", values[i]);
    putchar('\n');
}

int main(int argc, char **argv)
{
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    static fmi2ValueReference get[MAX_GET];
    size_t n_get = 0;
    char line[65536];
    double t = 0.0;
    void *lib;

    if (argc != 4) {
        fprintf(stderr, "usage: %s <binary> <guid> <resource-uri> < script\n", argv[0]);
        return 1;
    }
    lib = open_library(argv[1]);
    if (lib == NULL) {
        fprintf(stderr, "fmu_driver: cannot load %s\n", argv[1]);
        return 2;
    }
    if (!load(lib)) return 2;
    inst = instantiate("driver", fmi2CoSimulation, argv[2], argv[3], &callbacks, fmi2False,
                       fmi2False);
    if (inst == NULL) {
        fprintf(stderr, "fmu_driver: fmi2Instantiate returned NULL\n");
        return 3;
    }
    check(setup_experiment(inst, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");

    while (fgets(line, sizeof line, stdin) != NULL) {
        char *word = strtok(line, " \t\r\n");
        line_no++;
        if (word == NULL) continue;
        if (strcmp(word, "set") == 0) {
            char *vr = strtok(NULL, " \t\r\n"), *bits = strtok(NULL, " \t\r\n");
            fmi2ValueReference r;
            fmi2Real x;
            if (vr == NULL || bits == NULL) break;
            r = (fmi2ValueReference)strtoul(vr, NULL, 10);
            x = from_bits(bits);
            check(set_real(inst, &r, 1, &x), "fmi2SetReal");
        } else if (strcmp(word, "get") == 0) {
            char *vr;
            for (n_get = 0; (vr = strtok(NULL, " \t\r\n")) != NULL; n_get++) {
                if (n_get == MAX_GET) {
                    fprintf(stderr, "fmu_driver: more than %d value references to get\n", MAX_GET);
                    return 1;
                }
                get[n_get] = (fmi2ValueReference)strtoul(vr, NULL, 10);
            }
        } else if (strcmp(word, "init") == 0) {
            check(enter_initialization_mode(inst), "fmi2EnterInitializationMode");
            check(exit_initialization_mode(inst), "fmi2ExitInitializationMode");
            print_row(t, get, n_get);
        } else if (strcmp(word, "step") == 0) {
            char *bits = strtok(NULL, " \t\r\n"), *count = strtok(NULL, " \t\r\n");
            double h;
            long k, n;
            if (bits == NULL || count == NULL) break;
            h = from_bits(bits);
            n = strtol(count, NULL, 10);
            for (k = 0; k < n; k++) {
                check(do_step(inst, t, h, fmi2True), "fmi2DoStep");
                t += h;
                print_row(t, get, n_get);
            }
        } else {
            break;
        }
    }
    if (!feof(stdin)) {
        fprintf(stderr, "fmu_driver: script line %ld is not a command\n", line_no);
        free_instance(inst);
        return 1;
    }
    check(terminate(inst), "fmi2Terminate");
    free_instance(inst);
    fflush(stdout);
    return 0;
}
