/* bench_stability: cost of the wrinkling-onset analysis.  One JSON object per line:
 *   {"bench":"det", ...}          time per determinant evaluation
 *   {"bench":"onset", ...}        best time per onset point on 1 and 2 threads (the grid's
 *                                 columns are a batch), bitwise equal across them
 *   {"bench":"curve", ...}        the 121-point Fig 8 curve on 1 and 2 threads (best of 20),
 *                                 speedup and
 *                                 bitwise equality (thread counts passed to the library)
 *   {"bench":"tolerance", ...}    error vs time for accuracy settings, relative to the tightest
 * Usage: bench_stability [--quick]   (--quick: fewer repetitions).  Never asserts time. */
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "folia/stability.h"

static double now(void) { return omp_get_wtime(); }

/* CPU time of the process: on a shared machine wall time includes waiting */
static double cpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int die(const fol_error *e)
{
    fprintf(stderr, "bench_stability: %s\n", e->msg);
    return 1;
}

int main(int argc, char **argv)
{
    int quick = argc > 1 && !strcmp(argv[1], "--quick");
    fol_error e;
    fol_stab_params p;
    fol_stab_defaults(&p);
    p.mu_ratio = 10.0;

    /* determinant evaluations */
    {
        int n = quick ? 200000 : 2000000;
        double acc = 0.0, t0 = now();
        for (int i = 0; i < n; i++) {
            double d;
            double kh = 0.01 + 3.0 * (i % 1000) / 1000.0;
            fol_stability_det(0.93, 0.97, kh, 0.3 * kh, p.mu_ratio, &d, NULL);
            acc += d;
        }
        double dt = now() - t0;
        printf("{\"bench\": \"det\", \"evals\": %d, \"ns_per_det\": %.1f, \"checksum\": %.6g}\n", n,
               1e9 * dt / n, acc);
    }

    /* single onset points, 1 and 2 threads */
    const double mrs[] = {1.0, 10.0, 1e2, 1e3, 1e4};
    for (int m = 0; m < 5; m++) {
        p.mu_ratio = mrs[m];
        int reps = quick ? 5 : 50;
        fol_onset o[3];
        double dt[3] = {0};
        for (int th = 1; th <= 2; th++) {
            /* best of reps: on a shared machine the mean mostly measures the others */
            dt[th] = INFINITY;
            for (int r = 0; r < reps; r++) {
                double t0 = now();
                if (fol_stability_onset(&p, FOL_PATH_RATIO, 0.5, th, &o[th], &e))
                    return die(&e);
                dt[th] = fmin(dt[th], now() - t0);
            }
            printf("{\"bench\": \"onset\", \"mu_ratio\": %g, \"eps_ratio\": 0.5, \"threads\": %d, "
                   "\"ms_per_point\": %.4f, \"evals_per_point\": %ld, \"eps_xx\": %.12g}\n",
                   mrs[m], th, 1e3 * dt[th], o[th].evals, o[th].eps_xx);
        }
        printf("{\"bench\": \"onset_speedup\", \"mu_ratio\": %g, \"threads\": 2, \"speedup\": %.3f, "
               "\"bitwise_equal\": %s}\n",
               mrs[m], dt[1] / dt[2], memcmp(&o[1], &o[2], sizeof o[1]) ? "false" : "true");
    }

    /* the Fig 8 curve, 121 points (the scene's), 1 and 2 threads */
    p.mu_ratio = 10.0;
    enum { NC = 121 };
    static fol_onset c1[NC], c2[NC];
    double tc[3] = {0};
    int reps = quick ? 2 : 20;
    for (int th = 1; th <= 2; th++) {
        double best = INFINITY, bcpu = 0.0;
        for (int r = 0; r < reps; r++) {
            double t0 = now(), c0 = cpu();
            if (fol_stability_curve(&p, NC, th, NULL, th == 1 ? c1 : c2, &e))
                return die(&e);
            double dt = now() - t0;
            if (dt < best) { best = dt; bcpu = cpu() - c0; }
        }
        tc[th] = best;
        printf("{\"bench\": \"curve\", \"mu_ratio\": 10, \"points\": %d, \"threads\": %d, "
               "\"s_per_curve\": %.4f, \"ms_per_point\": %.4f, \"cpu_s_per_curve\": %.4f}\n",
               NC, th, best, 1e3 * best / NC, bcpu);
    }
    printf("{\"bench\": \"curve_speedup\", \"threads\": 2, \"speedup\": %.3f, "
           "\"bitwise_equal\": %s}\n",
           tc[1] / tc[2], memcmp(c1, c2, sizeof c1) ? "false" : "true");

    /* error vs time for accuracy settings on a 21-point curve, against the tightest */
    enum { NT = 21 };
    static fol_onset ref[NT], cur[NT];
    const struct { double root_tol, min_tol; int grid; } set[] = {
        {1e-13, 1e-8, 16}, {1e-10, 1e-5, 8}, {1e-8, 1e-4, 6}, {1e-6, 1e-3, 5}, {1e-4, 1e-2, 4}};
    for (int s = 0; s < 5; s++) {
        fol_stab_params q = p;
        q.root_tol = set[s].root_tol;
        q.min_tol = set[s].min_tol;
        q.grid = set[s].grid;
        double t0 = now();
        if (fol_stability_curve(&q, NT, 1, NULL, s == 0 ? ref : cur, &e))
            return die(&e);
        double dt = now() - t0;
        double err = 0.0;
        long evals = 0;
        for (int i = 0; i < NT; i++) {
            const fol_onset *a = s == 0 ? &ref[i] : &cur[i];
            double lead_ref = fmax(ref[i].eps_xx, ref[i].eps_yy), lead = fmax(a->eps_xx, a->eps_yy);
            double r = fabs(lead - lead_ref) / lead_ref;
            if (r > err) err = r;
            evals += a->evals;
        }
        printf("{\"bench\": \"tolerance\", \"mu_ratio\": 10, \"points\": %d, \"root_tol\": %g, "
               "\"min_tol\": %g, \"grid\": %d, \"ms_per_point\": %.4f, \"evals_per_point\": %ld, "
               "\"max_rel_err_eps\": %.3g}\n",
               NT, q.root_tol, q.min_tol, q.grid, 1e3 * dt / NT, evals / NT, err);
    }
    return 0;
}
