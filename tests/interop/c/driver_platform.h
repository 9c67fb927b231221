/*
 * driver_platform.h -- what fmu_driver.c (FMI 2.0) and fmu_driver3.c (FMI 3.0) share: loading a
 * binary and its functions by name (dlopen natively, LoadLibrary in the mingw-w64 build), and
 * reading a double from the 16 hex digits of its IEEE 754 bits (so that both builds read the same
 * double whatever their C library's strtod does).
 */
#ifndef DRIVER_PLATFORM_H
#define DRIVER_PLATFORM_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
static void *open_library(const char *path) { return (void *)LoadLibraryA(path); }
static void *find_symbol(void *lib, const char *name)
{
    return (void *)GetProcAddress((HMODULE)lib, name);
}
#else
#include <dlfcn.h>
static void *open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *find_symbol(void *lib, const char *name) { return dlsym(lib, name); }
#endif

/* One function the driver calls: where its pointer goes and its exported name. */
typedef struct {
    void **fn;
    const char *name;
} driver_symbol;

/* Look up every symbol of table[0..n) in lib; 0 (after naming the missing one) if one is absent. */
static int load_symbols(void *lib, const driver_symbol *table, size_t n, const char *driver)
{
    size_t i;
    for (i = 0; i < n; i++) {
        *table[i].fn = find_symbol(lib, table[i].name);
        if (*table[i].fn == NULL) {
            fprintf(stderr, "%s: the binary has no function %s\n", driver, table[i].name);
            return 0;
        }
    }
    return 1;
}

static double from_bits(const char *hex)
{
    unsigned long long bits = strtoull(hex, NULL, 16);
    double x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

#endif
