/*
 * libm_probe.c -- evaluate the C library's sin, cos and exp on the doubles of a file, to compare
 * glibc's with mingw-w64's (the same source built with gcc and with mingw-w64).
 * Usage: libm_probe <in> <out>: <in> holds n doubles, <out> gets n rows sin(x), cos(x), exp(x);
 * both native-endian binary.
 */
#include <math.h>
#include <stdio.h>

int main(int argc, char **argv)
{
    /* through pointers, so that the compiler calls each function (no sincos, no builtins) */
    double (*volatile fn[3])(double) = {sin, cos, exp};
    FILE *in, *out;
    double x, y[3];
    int j;
    if (argc != 3) { fprintf(stderr, "usage: %s <in> <out>\n", argv[0]); return 1; }
    in = fopen(argv[1], "rb");
    out = fopen(argv[2], "wb");
    if (!in || !out) { fprintf(stderr, "libm_probe: cannot open the files\n"); return 2; }
    while (fread(&x, sizeof x, 1, in) == 1) {
        for (j = 0; j < 3; j++) y[j] = fn[j](x);
        fwrite(y, sizeof y, 1, out);
    }
    return fclose(out) == 0 ? 0 : 2;
}
