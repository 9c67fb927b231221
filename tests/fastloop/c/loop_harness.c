/*
 * loop_harness.c -- drives fl_advance (cosim/master/fastloop/loop.c, included) over two fake FMUs, for a
 * run under valgrind.  Fake FMU i has one output y = 10 i + (number of doSteps so far) and one
 * input; fake FMU 1 returns fmi2Discard from its doStep number FAIL_AT (argv[1], -1 never).
 * Prints "rows <n>" then each row "t y0 y1 u0 u1", then "stop <k> <reason> <instance> <call>
 * <status> <op>" or "done".
 */
#include <stdio.h>
#include <stdlib.h>

#include "loop.c"

typedef struct { int index; long long steps; double u; long long fail_at; } fake;

static int get_real(void *c, const unsigned int *vr, size_t n, double *v)
{
    fake *f = (fake *)c;
    size_t i;
    for (i = 0; i < n; i++) v[i] = vr[i] == 0 ? 10.0 * f->index + (double)f->steps : f->u;
    return 0;
}

static int set_real(void *c, const unsigned int *vr, size_t n, const double *v)
{
    fake *f = (fake *)c;
    (void)vr;
    if (n) f->u = v[0];
    return 0;
}

static int do_step(void *c, double t, double h, int b)
{
    fake *f = (fake *)c;
    (void)t; (void)h; (void)b;
    if (f->steps == f->fail_at) return 2;
    f->steps++;
    return 0;
}

int main(int argc, char **argv)
{
    fake f[2] = {{0, 0, 0.0, -1}, {1, 0, 0.0, -1}};
    unsigned int vr_y = 0, vr_u = 1;
    double in0[1] = {0.0}, in1[1] = {0.0}, rec0[2], rec1[2];
    const long long n_steps = 20, every = 3, rows_cap = n_steps / every + 2;
    double *times = (double *)malloc((size_t)rows_cap * sizeof(double));
    double *rows = (double *)malloc((size_t)rows_cap * 4 * sizeof(double));
    unsigned int rec_vr[2] = {0, 1};
    /* Gauss-Seidel: get y of FMU 0 into FMU 1's input, set FMU 1, get y of FMU 1 into FMU 0's, set FMU 0 */
    /* FMI 2.0 transfers: version, function, component, vr, n_vr, buf, n, n_values, no tmp, no picks */
    fl_op ops[4] = {
        {FL_CALL_GET, 0, {2, (void *)get_real, &f[0], &vr_y, 1, in1, 1, 1, NULL, NULL}},
        {FL_CALL_SET, 1, {2, (void *)set_real, &f[1], &vr_u, 1, in1, 1, 1, NULL, NULL}},
        {FL_CALL_GET, 1, {2, (void *)get_real, &f[1], &vr_y, 1, in0, 1, 1, NULL, NULL}},
        {FL_CALL_SET, 0, {2, (void *)set_real, &f[0], &vr_u, 1, in0, 1, 1, NULL, NULL}},
    };
    void *steps[2] = {(void *)do_step, (void *)do_step};
    int versions[2] = {2, 2};
    void *comps[2] = {&f[0], &f[1]};
    fl_input inputs[2] = {{0, 1, in0, 0}, {1, 1, in1, 1}};
    double stats[12] = {0};
    fl_rec rec[2] = {{0, {2, (void *)get_real, &f[0], rec_vr, 2, rec0, 2, 2, NULL, NULL}, 0},
                     {1, {2, (void *)get_real, &f[1], rec_vr, 2, rec1, 2, 2, NULL, NULL}, 2}};
    fl_plan p = {4, ops, 2, steps, versions, comps, 2, inputs, 2, rec, 0.5, 0.25, 1e6, n_steps, every,
                 times, rows, 4, 0, n_steps + 1, stats, NULL, NULL};  /* no statistics window, no limits */
    fl_stop stop;
    long long j, k;
    int stopped = 0;
    f[1].fail_at = argc > 1 ? atoll(argv[1]) : -1;
    for (k = 0; k <= n_steps && !stopped; k += 7) {  /* chunks of 7 steps */
        long long end = k + 7 <= n_steps + 1 ? k + 7 : n_steps + 1;
        stopped = fl_advance(&p, k, end, &stop);
    }
    printf("rows %lld\n", p.n_rows);
    for (j = 0; j < p.n_rows; j++) {
        printf("%.17g %.17g %.17g %.17g %.17g\n", times[j], rows[4 * j], rows[4 * j + 1], rows[4 * j + 2],
               rows[4 * j + 3]);
    }
    if (stopped) printf("stop %lld %d %d %d %d %d\n", stop.k, stop.reason, stop.instance, stop.call, stop.status, stop.op);
    else printf("done\n");
    free(times);
    free(rows);
    return 0;
}
