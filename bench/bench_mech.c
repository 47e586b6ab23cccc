/* bench_mech: throughput of the peridynamic forces, relaxation cost after a growth step,
 * memory per cell, and position error against the relaxation tolerance.
 *
 *   bench_mech [N ...]        default: 1000 10000 100000
 *   env BENCH_REPS=k          force evaluations per round of a throughput measurement
 *                             (default: about 5e7 bond-iterations)
 *   env BENCH_TOLSTUDY=0      skip the tolerance study (run at the smallest N)
 *   env BENCH_FORCE_ONLY=1    only the force throughput (e.g. under callgrind)
 *   env BENCH_SKIN=s          relax.skin in r0 (default 0.5)
 *   env BENCH_DAMPING=s       relax.damping (default 0.5)
 *
 * One JSON object per line.  Throughput counts directed bonds (sum_j |H_j|, unbroken)
 * times force evaluations per second, per thread; 1 and 2 threads in the same process,
 * alternately, best of ROUNDS rounds each, for the reference passes (fol_peri_forces)
 * and the relaxation loop's kernels (fol_peri_bound_forces: portable, AVX2, AVX-512). */
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include "bench/blob.h"
#include "cells/grid.h"
#include "cells/peri.h"
#include "cells/peri_bound.h"
#include "cells/relax.h"

#define R0 1e-5
#define ROUNDS 5 /* throughput: best of this many rounds per thread count */
static const fol_mech_params MECH = {.E = 1e3, .nu = 0.45, .r0 = R0, .delta0 = 1.05, .s_max = 1.15};

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static long peak_rss_kb(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_maxrss;
}

/* Peak RSS since the last reset_peak_rss [KiB] (VmHWM), or -1 where /proc has none. */
static long phase_peak_rss_kb(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    long kb = -1;
    while (f && fgets(line, sizeof line, f))
        if (sscanf(line, "VmHWM: %ld kB", &kb) == 1)
            break;
    if (f)
        fclose(f);
    return kb;
}

/* Start a new peak (Linux: writing 5 to clear_refs resets VmHWM to the current RSS), so
 * the relaxation's peak is not the force benchmark's. */
static void reset_peak_rss(void)
{
    FILE *f = fopen("/proc/self/clear_refs", "w");
    if (f) {
        fputs("5", f);
        fclose(f);
    }
}

static void make_blob(fol_clone *c, size_t n, uint64_t seed)
{
    fol_clone_init(c, n, NULL);
    if (blob_fcc(c, n, R0)) {
        fprintf(stderr, "out of memory\n");
        exit(1);
    }
    for (size_t j = 0; j < c->n; j++)
        c->g[j] = (cbrt(2.0) - 1.0) * blob_uniform(&seed);
}

static void throughput(fol_clone *c, int reps_env)
{
    size_t n = c->n;
    fol_peri p;
    fol_peri_init(&p);
    fol_nlist nl;
    fol_nlist_init(&nl);
    fol_grid *g;
    fol_grid_create(&g, NULL);
    double skin = 0.5 * R0;
    fol_peri_setup(&p, c, &MECH, NULL);
    fol_grid_build(g, c->pos, n, p.hz_max + skin, NULL);
    fol_clone_permute(c, fol_grid_order(g), NULL, NULL);
    fol_grid_reindex(g);
    fol_peri_setup(&p, c, &MECH, NULL);
    double *rc = malloc(n * sizeof *rc), *f = malloc(3 * n * sizeof *f);
    for (size_t j = 0; j < n; j++)
        rc[j] = p.node[j].hz + skin;
    fol_grid_neighbours(g, c->pos, rc, &nl, NULL);
    /* sticky flags, as inside fol_relax */
    uint8_t *flag = calloc((size_t)nl.start[n] + 1, 1);
    fol_peri_forces(&p, c->pos, &nl, flag, f);
    size_t bonds = fol_peri_bonds(&p, c->pos, &nl, flag);
    size_t cand = (size_t)nl.start[n];
    int reps = reps_env > 0 ? reps_env : (int)(5e7 / (double)(bonds + 1)) + 1;
    /* The relaxation loop's kernels on the bound list, against the reference
     * fol_peri_forces: same flags, bitwise the same forces. */
    double *fk = malloc(3 * n * sizeof *fk);
    const int kernels[] = {0, FOL_KERNEL_PORTABLE, FOL_KERNEL_AVX2, FOL_KERNEL_AVX512};
    double rate[4][3] = {{0}};
    for (int kk = 0; kk < 4; kk++) {
        int kernel = kernels[kk];
        const char *name = kernel ? fol_peri_kernel_name(kernel) : "reference";
        if (kernel) {
            p.kernel = kernel;
            if (fol_peri_kernel(&p) != kernel)
                continue; /* the CPU cannot run it */
            fol_peri_bind(&p, &nl, flag, 1, NULL);
            fol_peri_forces(&p, c->pos, &nl, flag, f); /* the bind reordered the rows */
            fol_peri_bound_forces(&p, c->pos, fk);
            int same = memcmp(fk, f, 3 * n * sizeof *f) == 0;
            printf("{\"bench\":\"force_kernel_check\",\"cells\":%zu,\"kernel\":\"%s\","
                   "\"bitwise_equal_to_reference\":%s}\n", n, name, same ? "true" : "false");
        }
        /* 1 and 2 threads alternately, ROUNDS times: the best round of each (the host's
         * load drifts during a run; the best round is the least disturbed one) */
        double best[3] = {0, INFINITY, INFINITY};
        for (int round = 0; round < ROUNDS; round++)
            for (int th = 1; th <= 2; th++) {
                omp_set_num_threads(th);
                if (kernel) /* one part per thread, as the relaxer binds */
                    fol_peri_bind(&p, &nl, flag, th, NULL);
                double t0 = now();
                for (int r = 0; r < reps; r++) {
                    if (kernel)
                        fol_peri_bound_forces(&p, c->pos, fk);
                    else
                        fol_peri_forces(&p, c->pos, &nl, flag, f);
                }
                double dt = now() - t0;
                best[th] = dt < best[th] ? dt : best[th];
            }
        for (int th = 1; th <= 2; th++) {
            double dt = best[th];
            rate[kk][th] = (double)bonds * reps / dt;
            printf("{\"bench\":\"force_throughput\",\"kernel\":\"%s\",\"cells\":%zu,\"threads\":%d,"
                   "\"directed_bonds\":%zu,\"list_entries\":%zu,\"sliced_slots\":%lld,\"evaluations\":%d,"
                   "\"rounds\":%d,\"best_seconds\":%.4f,\"bond_iter_per_s\":%.4g,\"bond_iter_per_s_per_core\":%.4g}\n",
                   name, n, th, bonds, cand, kernel ? (long long)p.sell->off[p.sell->nslice] : 0LL, reps,
                   ROUNDS, dt, rate[kk][th], rate[kk][th] / th);
            fflush(stdout);
        }
        printf("{\"bench\":\"force_speedup\",\"kernel\":\"%s\",\"cells\":%zu,\"speedup_2_vs_1\":%.3f}\n",
               name, n, rate[kk][2] / rate[kk][1]);
    }
    free(fk);
    omp_set_num_threads(2);
    free(rc);
    free(f);
    free(flag);
    fol_grid_destroy(g);
    fol_nlist_free(&nl);
    fol_peri_free(&p);
}

static int relax_timed(fol_relaxer *r, fol_clone *c, const fol_relax_params *rp,
                       const char *what, int threads)
{
    omp_set_num_threads(threads);
    fol_relax_stats st;
    fol_error err;
    double t0 = now();
    int rc = fol_relax(r, c, &MECH, rp, &st, &err);
    double dt = now() - t0;
    printf("{\"bench\":\"relax\",\"phase\":\"%s\",\"cells\":%zu,\"threads\":%d,\"tol\":%g,\"damping\":%g,\"status\":%d,"
           "\"iterations\":%d,\"rebuilds\":%d,\"mass_updates\":%d,\"residual\":%.3g,\"capped\":%d,\"seconds\":%.3f,"
           "\"seconds_per_iteration\":%.3g}\n",
           what, c->n, threads, rp->tol, rp->damping, rc, st.iterations, st.rebuilds, st.remasses, st.residual,
           st.capped, dt, st.iterations ? dt / st.iterations : 0.0);
    if (rc)
        fprintf(stderr, "%s\n", err.msg);
    fflush(stdout);
    return rc;
}


/* Positions by cell id (the relaxer reorders cells). */
static double *by_id(const fol_clone *c)
{
    double *p = malloc(3 * c->n * sizeof *p);
    for (size_t j = 0; j < c->n; j++)
        memcpy(p + 3 * c->id[j], c->pos + 3 * j, 3 * sizeof(double));
    return p;
}

static void tol_study(const fol_clone *eq, const fol_relax_params *rp0)
{
    /* Reference: the growth step relaxed to 1e-9. */
    fol_clone ref;
    fol_clone_copy(&ref, eq, NULL);
    for (size_t j = 0; j < ref.n; j++)
        ref.g[j] += 0.01;
    fol_relax_params rp = *rp0;
    rp.tol = 1e-9;
    rp.max_iter = 200000;
    fol_relaxer *r;
    fol_relaxer_create(&r, NULL);
    relax_timed(r, &ref, &rp, "tol_reference", 2);
    double *yref = by_id(&ref);
    /* displacement scale of the step itself */
    double *y0 = by_id(eq), step = 0.0;
    for (size_t i = 0; i < 3 * ref.n; i += 3)
        step = fmax(step, sqrt(pow(yref[i] - y0[i], 2) + pow(yref[i + 1] - y0[i + 1], 2) +
                               pow(yref[i + 2] - y0[i + 2], 2)));
    const double tols[] = {1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 1e-6};
    for (size_t t = 0; t < sizeof tols / sizeof *tols; t++) {
        fol_clone c;
        fol_clone_copy(&c, eq, NULL);
        for (size_t j = 0; j < c.n; j++)
            c.g[j] += 0.01;
        rp.tol = tols[t];
        fol_relax_stats st;
        double t0 = now();
        fol_relax(r, &c, &MECH, &rp, &st, NULL);
        double dt = now() - t0;
        double *y = by_id(&c), err = 0.0, rms = 0.0;
        for (size_t i = 0; i < 3 * c.n; i += 3) {
            double d2 = pow(y[i] - yref[i], 2) + pow(y[i + 1] - yref[i + 1], 2) + pow(y[i + 2] - yref[i + 2], 2);
            err = fmax(err, sqrt(d2));
            rms += d2;
        }
        rms = sqrt(rms / (double)c.n);
        printf("{\"bench\":\"tolerance\",\"cells\":%zu,\"tol\":%g,\"iterations\":%d,\"seconds\":%.3f,"
               "\"max_pos_error_r0\":%.3g,\"rms_pos_error_r0\":%.3g,\"max_step_displacement_r0\":%.3g}\n",
               c.n, tols[t], st.iterations, dt, err / R0, rms / R0, step / R0);
        fflush(stdout);
        free(y);
        fol_clone_free(&c);
    }
    free(yref);
    free(y0);
    fol_relaxer_destroy(r);
    fol_clone_free(&ref);
}

int main(int argc, char **argv)
{
    size_t sizes[16] = {1000, 10000, 100000};
    int ns = 3;
    if (argc > 1) {
        ns = 0;
        for (int i = 1; i < argc && ns < 16; i++)
            sizes[ns++] = (size_t)strtod(argv[i], NULL);
    }
    const char *e = getenv("BENCH_REPS");
    int reps = e ? atoi(e) : 0;
    e = getenv("BENCH_TOLSTUDY");
    int tolstudy = e ? atoi(e) : 1;
    fol_relax_params rp = {.tol = 1e-4, .max_iter = 100000, .on_cap = FOL_CAP_WARN, .skin = 0.5, .damping = 0.5,
                           .path_tol = 1e-2};
    e = getenv("BENCH_FORCE_ONLY");
    int force_only = e ? atoi(e) : 0;
    e = getenv("BENCH_SKIN");
    if (e)
        rp.skin = atof(e);
    e = getenv("BENCH_DAMPING");
    if (e)
        rp.damping = atof(e);
    for (int s = 0; s < ns; s++) {
        fol_clone c;
        make_blob(&c, sizes[s], 12345);
        throughput(&c, reps);
        if (force_only) {
            fol_clone_free(&c);
            continue;
        }
        reset_peak_rss();
        fol_relaxer *r;
        fol_relaxer_create(&r, NULL);
        /* Initial equilibrium of the random-growth blob (untimed for the goal). */
        relax_timed(r, &c, &rp, "initial", 2);
        fol_clone eq;
        fol_clone_copy(&eq, &c, NULL);
        /* the same growth step on 1 and 2 threads (bitwise the same relaxation) */
        double sec[3];
        for (int th = 1; th <= 2; th++) {
            fol_clone_free(&c);
            fol_clone_copy(&c, &eq, NULL);
            for (size_t j = 0; j < c.n; j++)
                c.g[j] += 0.01;
            double t0 = now();
            relax_timed(r, &c, &rp, "growth_step", th);
            sec[th] = now() - t0;
        }
        printf("{\"bench\":\"relax_speedup\",\"cells\":%zu,\"speedup_2_vs_1\":%.3f}\n", c.n,
               sec[1] / sec[2]);
        size_t bytes = fol_clone_bytes(&c) + fol_relaxer_bytes(r);
        printf("{\"bench\":\"memory\",\"cells\":%zu,\"clone_bytes_per_cell\":%.1f,"
               "\"relaxer_bytes_per_cell\":%.1f,\"total_bytes_per_cell\":%.1f,"
               "\"process_peak_rss_bytes_per_cell\":%.1f,\"relaxation_peak_rss_bytes_per_cell\":%.1f}\n",
               c.n, (double)fol_clone_bytes(&c) / c.n, (double)fol_relaxer_bytes(r) / c.n,
               (double)bytes / c.n, 1024.0 * peak_rss_kb() / c.n, 1024.0 * phase_peak_rss_kb() / c.n);
        fflush(stdout);
        if (tolstudy && s == 0)
            tol_study(&eq, &rp);
        fol_relaxer_destroy(r);
        fol_clone_free(&eq);
        fol_clone_free(&c);
    }
    return 0;
}
