/*
 * Hand-written scalar C reference of the sampled-data closed loop of the
 * paper's numerical example (eq. 38), used as a speed baseline for the numba
 * engine.  Self-contained C99, no SIMD tricks, no fast-math.
 *
 * Build:  gcc -std=c99 -O2 -march=native -o closed_loop closed_loop.c -lm
 * Usage:  closed_loop CONTROLLER [REPEATS]     CONTROLLER in {tsmc, dobtsmc}
 *
 * Prints one JSON line:
 *   {"controller": ..., "ns_per_step": MEDIAN, "runs_ns_per_step": [...],
 *    "steps": N, "final": [x1, x2, u], "diag": {...}}
 * "diag" holds physics sanity numbers computed (outside the timed region)
 * from the recorded trajectory of the last repeat.
 *
 * Timing: clock_gettime(CLOCK_MONOTONIC) around one whole simulation
 * (N = 200000 sample steps, recording of N+1 rows included); the record
 * buffer is allocated once before any timed region and reused.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* ---- problem data ------------------------------------------------------ */
#define TS      1e-4
#define T_END   20.0
#define NSTEPS  200000          /* T_END / TS */
#define NCOL    15

static const double C1 = 5.0, C2 = 5.0;
static const double ALPHA1 = 3.0 / 7.0, ALPHA2 = 3.0 / 5.0;
static const double TF = 0.1;      /* switching-filter time constant T */
static const double BETA = 3.0;
static const double LDOB = 3.0;
static const double LAM1 = 6.0, LAM2 = 11.0, LAM3 = 6.0;
static const double MU1 = 18.0, MU2 = 6.0, MU3 = 2.0;

/* record columns */
enum { C_T, C_X1, C_X2, C_U, C_UN, C_V, C_Q, C_D1, C_D2,
       C_Z1, C_Z2, C_Z3, C_I, C_H, C_S };

/* ---- helpers ------------------------------------------------------------ */
static inline double sgn(double s) { return (double)((s > 0.0) - (s < 0.0)); }
static inline double spow(double s, double a) { return pow(fabs(s), a) * sgn(s); }

static inline double dist1(double t) { return t >= 5.0 ? 1.0 + 0.3 * cos(2.0 * t) - sin(t) : 0.0; }
static inline double dist2(double t) { return sin(2.0 * t); }

typedef struct { double k1, k2, k3; } dob_gains;

/* ---- stage functions ---------------------------------------------------- */
/* dobtsmc: y = [x1, x2, z1, z2, z3, I] */
static inline void rhs_dob(double t, const double *y, double u,
                           const dob_gains *g, double *dy)
{
    const double x1 = y[0], x2 = y[1], z1 = y[2], z2 = y[3], z3 = y[4];
    const double e1 = z1 - x1;
    const double v1 = -g->k1 * spow(e1, 2.0 / 3.0) - MU1 * e1 + z2;
    const double e2 = z2 - v1;
    const double v2 = -g->k2 * spow(e2, 0.5) - MU2 * e2 + z3;
    const double e3 = z3 - v2;
    const double q = C2 * spow(x2 + z2, ALPHA2) + C1 * spow(x1, ALPHA1) + z3;
    dy[0] = x2 + dist1(t);
    dy[1] = -2.0 * x1 - x2 + exp(x1) + u + dist2(t);
    dy[2] = v1 + x2;
    dy[3] = v2;
    dy[4] = -g->k3 * sgn(e3) - MU3 * e3;
    dy[5] = q;
}

/* tsmc: y = [x1, x2, I] (z2 = z3 = 0) */
static inline void rhs_tsmc(double t, const double *y, double u, double *dy)
{
    const double x1 = y[0], x2 = y[1];
    const double q = C2 * spow(x2, ALPHA2) + C1 * spow(x1, ALPHA1);
    dy[0] = x2 + dist1(t);
    dy[1] = -2.0 * x1 - x2 + exp(x1) + u + dist2(t);
    dy[2] = q;
}

/* ---- simulations -------------------------------------------------------- */
static void simulate_dob(double *rec, const dob_gains *g, double a, double b)
{
    double y[6] = { 1.0, -1.0, 1.0, 0.0, 0.0, 0.0 };
    double k1[6], k2[6], k3[6], k4[6], tmp[6];
    double un = 0.0, h_prev = 0.0;
    const double h2 = 0.5 * TS, h6 = TS / 6.0;

    for (long k = 0; k <= NSTEPS; ++k) {
        const double t = (double)k * TS;
        const double x1 = y[0], x2 = y[1], z2 = y[3], z3 = y[4], I = y[5];
        const double q = C2 * spow(x2 + z2, ALPHA2) + C1 * spow(x1, ALPHA1) + z3;
        const double f = -2.0 * x1 - x2 + exp(x1);
        const double gg = 1.0;
        const double u = (-f - q + un) / gg;
        const double h = x2 + I;
        if (k == 0) h_prev = h;
        const double s = sgn(h - h_prev);
        h_prev = h;
        const double v = -BETA * s;

        double *r = rec + k * NCOL;
        r[C_T] = t;   r[C_X1] = x1; r[C_X2] = x2; r[C_U] = u;  r[C_UN] = un;
        r[C_V] = v;   r[C_Q] = q;   r[C_D1] = dist1(t); r[C_D2] = dist2(t);
        r[C_Z1] = y[2]; r[C_Z2] = z2; r[C_Z3] = z3; r[C_I] = I;
        r[C_H] = h;   r[C_S] = s;

        if (k == NSTEPS) break;

        /* RK4, u held over [t, t + Ts] */
        rhs_dob(t, y, u, g, k1);
        for (int i = 0; i < 6; ++i) tmp[i] = y[i] + h2 * k1[i];
        rhs_dob(t + h2, tmp, u, g, k2);
        for (int i = 0; i < 6; ++i) tmp[i] = y[i] + h2 * k2[i];
        rhs_dob(t + h2, tmp, u, g, k3);
        for (int i = 0; i < 6; ++i) tmp[i] = y[i] + TS * k3[i];
        rhs_dob(t + TS, tmp, u, g, k4);
        for (int i = 0; i < 6; ++i)
            y[i] += h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);

        /* switching filter, exact for held v */
        un = a * un + b * v;
    }
}

static void simulate_tsmc(double *rec, double a, double b)
{
    double y[3] = { 1.0, -1.0, 0.0 };
    double k1[3], k2[3], k3[3], k4[3], tmp[3];
    double un = 0.0, h_prev = 0.0;
    const double h2 = 0.5 * TS, h6 = TS / 6.0;

    for (long k = 0; k <= NSTEPS; ++k) {
        const double t = (double)k * TS;
        const double x1 = y[0], x2 = y[1], I = y[2];
        const double q = C2 * spow(x2, ALPHA2) + C1 * spow(x1, ALPHA1);
        const double f = -2.0 * x1 - x2 + exp(x1);
        const double gg = 1.0;
        const double u = (-f - q + un) / gg;
        const double h = x2 + I;
        if (k == 0) h_prev = h;
        const double s = sgn(h - h_prev);
        h_prev = h;
        const double v = -BETA * s;

        double *r = rec + k * NCOL;
        r[C_T] = t;   r[C_X1] = x1; r[C_X2] = x2; r[C_U] = u;  r[C_UN] = un;
        r[C_V] = v;   r[C_Q] = q;   r[C_D1] = dist1(t); r[C_D2] = dist2(t);
        r[C_Z1] = 0.0; r[C_Z2] = 0.0; r[C_Z3] = 0.0; r[C_I] = I;
        r[C_H] = h;   r[C_S] = s;

        if (k == NSTEPS) break;

        rhs_tsmc(t, y, u, k1);
        for (int i = 0; i < 3; ++i) tmp[i] = y[i] + h2 * k1[i];
        rhs_tsmc(t + h2, tmp, u, k2);
        for (int i = 0; i < 3; ++i) tmp[i] = y[i] + h2 * k2[i];
        rhs_tsmc(t + h2, tmp, u, k3);
        for (int i = 0; i < 3; ++i) tmp[i] = y[i] + TS * k3[i];
        rhs_tsmc(t + TS, tmp, u, k4);
        for (int i = 0; i < 3; ++i)
            y[i] += h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);

        un = a * un + b * v;
    }
}

/* ---- driver -------------------------------------------------------------- */
static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp_double(const void *pa, const void *pb)
{
    const double a = *(const double *)pa, b = *(const double *)pb;
    return (a > b) - (a < b);
}

static void usage(const char *prog)
{
    fprintf(stderr, "usage: %s {tsmc|dobtsmc} [REPEATS]\n", prog);
}

int main(int argc, char **argv)
{
    if (argc < 2 || argc > 3) { usage(argv[0]); return 2; }
    int use_dob;
    if (strcmp(argv[1], "dobtsmc") == 0) use_dob = 1;
    else if (strcmp(argv[1], "tsmc") == 0) use_dob = 0;
    else { usage(argv[0]); return 2; }
    int repeats = 7;
    if (argc == 3) {
        char *end = NULL;
        long r = strtol(argv[2], &end, 10);
        if (end == argv[2] || *end != '\0' || r < 1 || r > 100000) { usage(argv[0]); return 2; }
        repeats = (int)r;
    }

    const dob_gains g = { LAM1 * pow(LDOB, 1.0 / 3.0),
                          LAM2 * pow(LDOB, 1.0 / 2.0),
                          LAM3 * LDOB };
    const double a = exp(-TF * TS);
    const double b = (1.0 - a) / TF;

    const size_t nrow = (size_t)NSTEPS + 1;
    double *rec = malloc(nrow * NCOL * sizeof(double));
    double *runs = malloc((size_t)repeats * sizeof(double));
    double *sorted = malloc((size_t)repeats * sizeof(double));
    if (!rec || !runs || !sorted) { fprintf(stderr, "out of memory\n"); return 1; }
    memset(rec, 0, nrow * NCOL * sizeof(double));   /* fault pages in before timing */

    for (int r = 0; r < repeats; ++r) {
        const double t0 = now_ns();
        if (use_dob) simulate_dob(rec, &g, a, b);
        else simulate_tsmc(rec, a, b);
        const double t1 = now_ns();
        runs[r] = (t1 - t0) / (double)NSTEPS;
    }

    memcpy(sorted, runs, (size_t)repeats * sizeof(double));
    qsort(sorted, (size_t)repeats, sizeof(double), cmp_double);
    const double median = (repeats % 2) ? sorted[repeats / 2]
                          : 0.5 * (sorted[repeats / 2 - 1] + sorted[repeats / 2]);

    /* diagnostics from the recorded trajectory (not timed) */
    const double *last = rec + (size_t)NSTEPS * NCOL;
    double max_abs_x1_after5 = 0.0, sumsq_x1_after5 = 0.0;
    double max_abs_z2md1_last5 = 0.0;
    long n_after5 = 0;
    for (size_t k = 0; k < nrow; ++k) {
        const double *r = rec + k * NCOL;
        if (r[C_T] >= 5.0) {
            const double ax = fabs(r[C_X1]);
            if (ax > max_abs_x1_after5) max_abs_x1_after5 = ax;
            sumsq_x1_after5 += r[C_X1] * r[C_X1];
            ++n_after5;
        }
        if (r[C_T] >= 15.0) {
            const double e = fabs(r[C_Z2] - r[C_D1]);
            if (e > max_abs_z2md1_last5) max_abs_z2md1_last5 = e;
        }
    }

    printf("{\"controller\": \"%s\", \"ns_per_step\": %.3f, \"runs_ns_per_step\": [",
           use_dob ? "dobtsmc" : "tsmc", median);
    for (int r = 0; r < repeats; ++r) printf("%s%.3f", r ? ", " : "", runs[r]);
    printf("], \"steps\": %d, \"final\": [%.17g, %.17g, %.17g], ",
           NSTEPS, last[C_X1], last[C_X2], last[C_U]);
    printf("\"diag\": {\"t_final\": %.17g, \"z2_final\": %.17g, \"d1_final\": %.17g, "
           "\"z3_final\": %.17g, \"I_final\": %.17g, \"un_final\": %.17g, "
           "\"max_abs_x1_after_5s\": %.17g, \"rms_x1_after_5s\": %.17g, "
           "\"max_abs_z2_minus_d1_after_15s\": %.17g}}\n",
           last[C_T], last[C_Z2], last[C_D1], last[C_Z3], last[C_I], last[C_UN],
           max_abs_x1_after5, sqrt(sumsq_x1_after5 / (double)(n_after5 ? n_after5 : 1)),
           max_abs_z2md1_last5);

    free(rec); free(runs); free(sorted);
    return 0;
}
