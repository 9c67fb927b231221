/*
 * fmu_driver3.c -- run one FMI 3.0 Co-Simulation binary through a script read from stdin and
 * print what it computes: fmu_driver.c for FMI 3.0.  One source, two builds: natively with gcc
 * (dlopen) for the binaries/x86_64-linux .so, and with mingw-w64 (LoadLibrary) into a .exe that
 * runs the binaries/x86_64-windows .dll under Wine.  Usage:
 *
 *     fmu_driver3 <binary> <instantiation-token> <resource-path> < script
 *
 * It instantiates (fmi3InstantiateCoSimulation: not visible, logging off, no event mode, no early
 * return, no intermediate update), then runs the script, one command per line:
 *
 *     set <vr> <bits> ...   fmi3SetFloat64 of one variable, all its elements (an array in
 *                           row-major order): a parameter or start value before "init", an input
 *                           after it (held until set again)
 *     get <vr>:<n> ...      the variables read (fmi3GetFloat64, vr with its n elements) and
 *                           printed from now on
 *     init                  fmi3EnterInitializationMode (no tolerance, startTime 0, no stop
 *                           time), fmi3ExitInitializationMode, print a row
 *     step <bits> <k>       k calls of fmi3DoStep of that communication step, a row after each
 *
 * and at the end of the script fmi3Terminate and fmi3FreeInstance.  Every real in the script is
 * given as the 16 hex digits of its IEEE 754 bits, so that both builds read the same double
 * whatever their C library's strtod does.  A row is the current time (the driver's sum of the
 * steps, as fmu_driver.c) and every element read, printed with %.17g (which round-trips a double
 * exactly).
 *
 * Any call that does not return fmi3OK (or an instantiate that returns NULL), and a step that
 * asks for event handling, termination or returned early, ends the run: the driver names the
 * call, the status and the script line on stderr, frees the instance and exits with status 3.
 * The FMU's log messages go to stderr.  Exit 1: bad usage or script, 2: the binary or one of its
 * functions cannot be loaded.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"
#include "driver_platform.h"

#define MAX_GET 1024
#define MAX_VALUES 4096

static const char *status_name(fmi3Status s)
{
    static const char *names[] = {"fmi3OK", "fmi3Warning", "fmi3Discard", "fmi3Error",
                                  "fmi3Fatal"};
    return (s >= fmi3OK && s <= fmi3Fatal) ? names[s] : "(not an fmi3Status)";
}

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    (void)env;
    fprintf(stderr, "[%s] %s: %s\n", status_name(status), category, message);
}

/* The FMI functions the driver calls, looked up by name. */
static fmi3InstantiateCoSimulationTYPE *instantiate;
static fmi3FreeInstanceTYPE *free_instance;
static fmi3EnterInitializationModeTYPE *enter_initialization_mode;
static fmi3ExitInitializationModeTYPE *exit_initialization_mode;
static fmi3SetFloat64TYPE *set_float64;
static fmi3GetFloat64TYPE *get_float64;
static fmi3DoStepTYPE *do_step;
static fmi3TerminateTYPE *terminate;

static int load(void *lib)
{
    const driver_symbol table[] = {
        {(void **)&instantiate, "fmi3InstantiateCoSimulation"},
        {(void **)&free_instance, "fmi3FreeInstance"},
        {(void **)&enter_initialization_mode, "fmi3EnterInitializationMode"},
        {(void **)&exit_initialization_mode, "fmi3ExitInitializationMode"},
        {(void **)&set_float64, "fmi3SetFloat64"},
        {(void **)&get_float64, "fmi3GetFloat64"},
        {(void **)&do_step, "fmi3DoStep"},
        {(void **)&terminate, "fmi3Terminate"},
    };
    return load_symbols(lib, table, sizeof table / sizeof table[0], "fmu_driver3");
}

static fmi3Instance inst;
static long line_no;

/* Stop the run if a call did not return fmi3OK. */
static void check(fmi3Status s, const char *call)
{
    if (s == fmi3OK) return;
    fprintf(stderr, "fmu_driver3: %s returned %s (script line %ld)\n", call, status_name(s),
            line_no);
    free_instance(inst);
    exit(3);
}

static void print_row(double t, const fmi3ValueReference *vr, size_t n_vr, size_t n_values)
{
    static fmi3Float64 values[MAX_VALUES];
    size_t i;
    check(get_float64(inst, vr, n_vr, values, n_values), "fmi3GetFloat64");
    printf("%.17g", t);
    for (i = 0; i < n_values; i++) printf(" %.17g", values[i]);
    putchar('\n');
}

int main(int argc, char **argv)
{
    static fmi3ValueReference get[MAX_GET];
    static fmi3Float64 values[MAX_VALUES];
    size_t n_get = 0, n_get_values = 0;
    char line[65536];
    double t = 0.0;
    void *lib;

    if (argc != 4) {
        fprintf(stderr, "usage: %s <binary> <instantiation-token> <resource-path> < script\n",
                argv[0]);
        return 1;
    }
    lib = open_library(argv[1]);
    if (lib == NULL) {
        fprintf(stderr, "fmu_driver3: cannot load %s\n", argv[1]);
        return 2;
    }
    if (!load(lib)) return 2;
    inst = instantiate("driver", argv[2], argv[3], fmi3False, fmi3False, fmi3False, fmi3False,
                       NULL, 0, NULL, logger, NULL);
    if (inst == NULL) {
        fprintf(stderr, "fmu_driver3: fmi3InstantiateCoSimulation returned NULL\n");
        return 3;
    }

    while (fgets(line, sizeof line, stdin) != NULL) {
        char *word = strtok(line, " \t\r\n");
        line_no++;
        if (word == NULL) continue;
        if (strcmp(word, "set") == 0) {
            char *vr = strtok(NULL, " \t\r\n"), *bits;
            fmi3ValueReference r;
            size_t n = 0;
            if (vr == NULL) break;
            r = (fmi3ValueReference)strtoul(vr, NULL, 10);
            while ((bits = strtok(NULL, " \t\r\n")) != NULL) {
                if (n == MAX_VALUES) {
                    fprintf(stderr, "fmu_driver3: more than %d values to set\n", MAX_VALUES);
                    return 1;
                }
                values[n++] = from_bits(bits);
            }
            if (n == 0) break;
            check(set_float64(inst, &r, 1, values, n), "fmi3SetFloat64");
        } else if (strcmp(word, "get") == 0) {
            char *item;
            n_get_values = 0;
            for (n_get = 0; (item = strtok(NULL, " \t\r\n")) != NULL; n_get++) {
                char *colon = strchr(item, ':');
                if (colon == NULL) {
                    fprintf(stderr, "fmu_driver3: \"%s\" is not <vr>:<n>\n", item);
                    return 1;
                }
                if (n_get == MAX_GET) {
                    fprintf(stderr, "fmu_driver3: more than %d value references to get\n", MAX_GET);
                    return 1;
                }
                get[n_get] = (fmi3ValueReference)strtoul(item, NULL, 10);
                n_get_values += strtoul(colon + 1, NULL, 10);
            }
            if (n_get_values > MAX_VALUES) {
                fprintf(stderr, "fmu_driver3: more than %d values to get\n", MAX_VALUES);
                return 1;
            }
        } else if (strcmp(word, "init") == 0) {
            check(enter_initialization_mode(inst, fmi3False, 0.0, 0.0, fmi3False, 0.0),
                  "fmi3EnterInitializationMode");
            check(exit_initialization_mode(inst), "fmi3ExitInitializationMode");
            print_row(t, get, n_get, n_get_values);
        } else if (strcmp(word, "step") == 0) {
            char *bits = strtok(NULL, " \t\r\n"), *count = strtok(NULL, " \t\r\n");
            double h;
            long k, n;
            if (bits == NULL || count == NULL) break;
            h = from_bits(bits);
            n = strtol(count, NULL, 10);
            for (k = 0; k < n; k++) {
                fmi3Boolean event = fmi3False, stop = fmi3False, early = fmi3False;
                fmi3Float64 last = 0.0;
                check(do_step(inst, t, h, fmi3True, &event, &stop, &early, &last), "fmi3DoStep");
                if (event || stop || early) {
                    fprintf(stderr, "fmu_driver3: fmi3DoStep set eventHandlingNeeded %d, "
                            "terminateSimulation %d, earlyReturn %d (script line %ld)\n",
                            (int)event, (int)stop, (int)early, line_no);
                    free_instance(inst);
                    return 3;
                }
                t += h;
                print_row(t, get, n_get, n_get_values);
            }
        } else {
            break;
        }
    }
    if (!feof(stdin)) {
        fprintf(stderr, "fmu_driver3: script line %ld is not a command\n", line_no);
        free_instance(inst);
        return 1;
    }
    check(terminate(inst), "fmi3Terminate");
    free_instance(inst);
    fflush(stdout);
    return 0;
}
