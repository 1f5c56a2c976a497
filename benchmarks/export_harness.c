/*
 * Replay and timing harness for exported controller code (P.h / P.c of `dobtsmc export`).
 *
 * Build (PFX = the export prefix):
 *   gcc -std=c99 -O2 -DPFX=dobtsmc '-DPFX_HEADER="dobtsmc.h"' -I DIR -o replay export_harness.c DIR/dobtsmc.c -lm
 * Usage:  replay VECTORS.csv [REPEATS]
 *
 * Reads the golden vectors (header t,<y names...>,u), replays them once from P_init(y_0)
 * and prints the largest |u - u_golden|; then, if REPEATS > 0, times REPEATS whole replays
 * (P_init + one P_step per row, inputs converted to P_real_t beforehand) with
 * clock_gettime(CLOCK_MONOTONIC).  Output, one "key value" per line:
 *   samples N / max_abs_diff D / max_abs_u U / ns_per_step_median M / ns_per_step_min m
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include PFX_HEADER

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define F(name) CAT(PFX, name)
#define NY CAT(PFX, _NY)
typedef F(_real_t) real_t;
typedef F(_state_t) state_t;

static double now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Reads the rows into y (n x NY, as real_t) and ug (golden u); returns n or -1. */
static long read_vectors(const char *path, real_t **y, double **ug) {
    FILE *f = fopen(path, "r");
    char line[8192];
    long n = 0, cap = 1024;
    int ncol = 1;
    if (f == NULL || fgets(line, sizeof line, f) == NULL) return -1;
    for (char *p = line; *p; ++p) ncol += (*p == ',');
    if (ncol != NY + 2) { fprintf(stderr, "%s: %d columns, expected t + %d y + u\n", path, ncol, NY); return -1; }
    *y = malloc(sizeof(real_t) * NY * (size_t)cap);
    *ug = malloc(sizeof(double) * (size_t)cap);
    while (fgets(line, sizeof line, f) != NULL) {
        char *p = line, *end;
        if (n == cap) {
            cap *= 2;
            *y = realloc(*y, sizeof(real_t) * NY * (size_t)cap);
            *ug = realloc(*ug, sizeof(double) * (size_t)cap);
        }
        strtod(p, &end);                                   /* t */
        for (int j = 0; j < NY; ++j) { p = end + 1; (*y)[n * NY + j] = (real_t)strtod(p, &end); }
        p = end + 1;
        (*ug)[n] = strtod(p, &end);
        if (end == p) break;
        ++n;
    }
    fclose(f);
    return n;
}

int main(int argc, char **argv) {
    real_t *y = NULL;
    double *ug = NULL, worst = 0.0, peak = 0.0, *runs;
    volatile double sink = 0.0;
    state_t s;
    long n, repeats = argc > 2 ? atol(argv[2]) : 0;
    if (argc < 2) { fprintf(stderr, "usage: %s VECTORS.csv [REPEATS]\n", argv[0]); return 2; }
    n = read_vectors(argv[1], &y, &ug);
    if (n <= 0) { fprintf(stderr, "cannot read %s\n", argv[1]); return 2; }
    F(_init)(&s, y);
    for (long k = 0; k < n; ++k) {
        double d = fabs((double)F(_step)(&s, y + k * NY) - ug[k]);
        if (!(d <= worst)) worst = d;                      /* NaN counts as the worst */
        if (fabs(ug[k]) > peak) peak = fabs(ug[k]);
    }
    printf("samples %ld\nmax_abs_diff %.17g\nmax_abs_u %.17g\n", n, worst, peak);
    if (repeats <= 0) return 0;
    runs = malloc(sizeof(double) * (size_t)repeats);
    for (long r = 0; r < repeats; ++r) {
        double acc = 0.0, t0 = now_ns();
        F(_init)(&s, y);
        for (long k = 0; k < n; ++k) acc += (double)F(_step)(&s, y + k * NY);
        runs[r] = (now_ns() - t0) / (double)n;
        sink += acc;
    }
    qsort(runs, (size_t)repeats, sizeof(double), cmp);
    printf("ns_per_step_median %.4f\nns_per_step_min %.4f\n", runs[repeats / 2], runs[0]);
    return sink == sink ? 0 : 0;
}
