/* bench_fit: eqn 8 in O(m) against the literal O(m^2) pair sums; the fit of many clones as
 * one batch (fol_fit_points_batch) on 1 and 2 threads, with the speedup and whether the
 * results are bitwise equal; and the wall time of a Fig 6-like ensemble (3x3x3 block to
 * doubling, kappa = 0, 1, 2, 4, 6, 16).
 *
 *   bench_fit [--fit] [--batch] [--ensemble] [--clones N] [--max-m M] [--max-pairs-m M]
 *
 * Without --fit/--batch/--ensemble all parts run; --clones (default 300) sizes the batch
 * and the ensemble.  One JSON object per line on stdout; no
 * timing is asserted. */
#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "folia/ensemble.h"
#include "folia/scene.h"
#include "folia/fit.h"

#include "../tests/testutil.h" /* urand */

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

typedef int (*fit_fn)(const double *, const double *, size_t, double *, double *, fol_error *);

/* Seconds per call: repeat until at least min_time has passed. */
static double time_fit(fit_fn f, const double *ref, const double *cur, size_t m, double min_time,
                       double F[9], int *reps_out)
{
    int reps = 0;
    double t0 = now(), t;
    do {
        fol_error err = {0};
        if (f(ref, cur, m, F, NULL, &err) != FOL_OK) {
            fprintf(stderr, "bench_fit: %s\n", err.msg);
            exit(1);
        }
        reps++;
        t = now() - t0;
    } while (t < min_time);
    *reps_out = reps;
    return t / reps;
}

static void bench_fit(size_t max_m, size_t max_pairs_m)
{
    uint64_t s = 1;
    double *ref = malloc(3 * max_m * sizeof *ref), *cur = malloc(3 * max_m * sizeof *cur);
    if (!ref || !cur)
        exit(1);
    for (size_t j = 0; j < 3 * max_m; j++) {
        ref[j] = 1e-3 * urand(&s);
        cur[j] = (j % 3 == 0 ? 1.4 : 1.1) * ref[j] + 1e-5 * (urand(&s) - 0.5);
    }
    for (size_t m = 100; m <= max_m; m *= 10) {
        double Fa[9], Fb[9];
        int ra, rb = 0;
        double ta = time_fit(fol_fit_points, ref, cur, m, 0.2, Fa, &ra), tb = NAN;
        if (m <= max_pairs_m)
            tb = time_fit(fol_fit_points_pairs, ref, cur, m, 0.2, Fb, &rb);
        double dmax = 0;
        if (m <= max_pairs_m)
            for (int i = 0; i < 9; i++)
                dmax = fmax(dmax, fabs(Fa[i] - Fb[i]));
        printf("{\"bench\":\"fit\",\"m\":%zu,\"threads\":%d,\"linear_s\":%.6e,\"linear_reps\":%d",
               m, omp_get_max_threads(), ta, ra);
        if (m <= max_pairs_m)
            printf(",\"pairs_s\":%.6e,\"pairs_reps\":%d,\"ratio_pairs_over_linear\":%.1f,"
                   "\"max_abs_diff\":%.3e",
                   tb, rb, tb / ta, dmax);
        printf(",\"Fxx\":%.6f}\n", Fa[0]);
        fflush(stdout);
    }
    free(ref);
    free(cur);
}

/* Best seconds of a batch fit of `clones` marker sets on `threads` threads, over 0.5 s of
 * repetitions (on a shared machine the mean mostly measures the other processes). */
static double time_batch(int clones, const double *const *ref, const double *const *cur,
                         const size_t *m, int threads, double *F, double *cond)
{
    double t0 = now(), best = INFINITY;
    do {
        fol_error err = {0};
        double t1 = now();
        if (fol_fit_points_batch((size_t)clones, ref, cur, m, threads, F, cond, NULL, &err)) {
            fprintf(stderr, "bench_fit: %s\n", err.msg);
            exit(1);
        }
        best = fmin(best, now() - t1);
    } while (now() - t0 < 0.5);
    return best;
}

/* The final fit of `clones` clones: m markers each (27: a Fig 6 block's fiducial cells;
 * 1000 and 10000: large clones), each set its own random affine map. */
static void bench_batch(int clones)
{
    static const size_t ms[] = {27, 1000, 10000};
    for (int k = 0; k < 3; k++) {
        size_t mk = ms[k];
        double *pts = malloc(6 * mk * (size_t)clones * sizeof *pts);
        const double **ref = malloc((size_t)clones * sizeof *ref), **cur = malloc((size_t)clones * sizeof *cur);
        size_t *m = malloc((size_t)clones * sizeof *m);
        double *F[3] = {NULL, malloc(9 * (size_t)clones * sizeof(double)), malloc(9 * (size_t)clones * sizeof(double))};
        double *cond[3] = {NULL, malloc((size_t)clones * sizeof(double)), malloc((size_t)clones * sizeof(double))};
        if (!pts || !ref || !cur || !m || !F[1] || !F[2] || !cond[1] || !cond[2])
            exit(1);
        uint64_t s = 7;
        for (int c = 0; c < clones; c++) {
            double *r = pts + 6 * mk * (size_t)c, *y = r + 3 * mk;
            double a = 1.2 + 0.2 * urand(&s), b = 1.0 + 0.1 * urand(&s);
            for (size_t j = 0; j < 3 * mk; j++) {
                r[j] = 1e-4 * urand(&s);
                y[j] = (j % 3 == 0 ? a : b) * r[j] + 1e-7 * (urand(&s) - 0.5);
            }
            ref[c] = r;
            cur[c] = y;
            m[c] = mk;
        }
        double t[3];
        for (int th = 1; th <= 2; th++)
            t[th] = time_batch(clones, ref, cur, m, th, F[th], cond[th]);
        int same = !memcmp(F[1], F[2], 9 * (size_t)clones * sizeof(double)) &&
                   !memcmp(cond[1], cond[2], (size_t)clones * sizeof(double));
        printf("{\"bench\":\"fit_batch\",\"clones\":%d,\"markers\":%zu,\"s_1_thread\":%.6e,"
               "\"s_2_threads\":%.6e,\"speedup\":%.3f,\"bitwise_equal\":%s}\n",
               clones, mk, t[1], t[2], t[1] / t[2], same ? "true" : "false");
        fflush(stdout);
        free(pts); free(ref); free(cur); free(m);
        for (int th = 1; th <= 2; th++) {
            free(F[th]);
            free(cond[th]);
        }
    }
}

/* The Fig 6 scene's parameters: the scene defaults with a block start and six kappas. */
static void fig6_params(fol_params *p, int clones)
{
    static const double kappas[] = {0, 1, 2, 4, 6, 16};
    fol_params_defaults(p);
    p->stages = FOL_STAGE_CELLS | FOL_STAGE_FIT;
    p->cells.initial = FOL_INIT_BLOCK;
    p->cells.n_kappa = 6;
    for (int i = 0; i < 6; i++)
        p->cells.kappa[i] = kappas[i];
    p->cells.clones = clones;
}

static int bench_ensemble(int clones)
{
    fol_params p;
    fig6_params(&p, clones);
    double total = 0;
    for (int k = 0; k < p.cells.n_kappa; k++) {
        fol_ensemble r;
        fol_error err = {0};
        double t0 = now();
        if (fol_ensemble_run(&p, k, NULL, &r, &err) != FOL_OK || fol_ensemble_summarise(&r, NULL, &err) != FOL_OK) {
            fprintf(stderr, "bench_fit: %s\n", err.msg);
            return 1;
        }
        double t = now() - t0;
        total += t;
        const fol_ensemble_stats *s = &r.stats;
        printf("{\"bench\":\"ensemble\",\"kappa\":%g,\"clones\":%d,\"threads\":%d,\"wall_s\":%.3f,"
               "\"mean_steps\":%.1f,\"mean_cells\":%.1f,\"Fxx\":%.4f,\"Fyy\":%.4f,\"Fzz\":%.4f,"
               "\"Fxx_sem\":%.4f,\"detF\":%.4f,\"aniso_ratio\":%.3f,\"eps_ratio\":%.3f}\n",
               r.kappa, clones, omp_get_max_threads(), t, s->final_step_mean,
               s->final_cells_mean, s->final_F_mean[0], s->final_F_mean[4], s->final_F_mean[8],
               s->final_F_sem[0], s->final_detF_mean, s->aniso_ratio, s->eps_ratio);
        fflush(stdout);
        fol_ensemble_free(&r);
    }
    printf("{\"bench\":\"ensemble_total\",\"kappas\":%d,\"clones\":%d,\"threads\":%d,"
           "\"wall_s\":%.3f,\"goal_s\":30}\n",
           p.cells.n_kappa, clones, omp_get_max_threads(), total);
    return 0;
}

int main(int argc, char **argv)
{
    int do_fit = 0, do_batch = 0, do_ens = 0, clones = 300;
    size_t max_m = 100000, max_pairs_m = 10000;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--fit"))
            do_fit = 1;
        else if (!strcmp(argv[i], "--batch"))
            do_batch = 1;
        else if (!strcmp(argv[i], "--ensemble"))
            do_ens = 1;
        else if (!strcmp(argv[i], "--clones") && i + 1 < argc)
            clones = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--max-m") && i + 1 < argc)
            max_m = (size_t)atol(argv[++i]);
        else if (!strcmp(argv[i], "--max-pairs-m") && i + 1 < argc)
            max_pairs_m = (size_t)atol(argv[++i]);
        else {
            fprintf(stderr,
                    "usage: %s [--fit] [--batch] [--ensemble] [--clones N] [--max-m M] [--max-pairs-m M]\n",
                    argv[0]);
            return 2;
        }
    }
    if (!do_fit && !do_batch && !do_ens)
        do_fit = do_batch = do_ens = 1;
    if (clones < 1 || max_m < 100)
        return 2;
    if (do_fit)
        bench_fit(max_m, max_pairs_m);
    if (do_batch)
        bench_batch(clones);
    if (do_ens && bench_ensemble(clones))
        return 1;
    return 0;
}
