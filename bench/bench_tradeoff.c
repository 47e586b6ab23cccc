/* bench_tradeoff: speed against accuracy, stage by stage (issue 8).
 *
 * For each stage, sweep one accuracy knob at a time and
 * print one JSON object per line
 *   {"stage", "knob", "setting", "series", "seconds", "cpu_seconds", "error", "error_kind", ...}
 * against a reference run at the tightest setting:
 *   relax     relax.tol 1e-2 .. 1e-10: grow 3x3x3 blocks (kappa 4, cells + fit) to doubling;
 *             error = max |F - F_ref| of the final F and max |y - y_ref| / r0 of the final
 *             cell positions matched by id; reference relax.tol = 1e-11 (the residual floor
 *             of double precision is near 1e-12).  Same seed and clone index: divisions
 *             happen at the same steps (growth does not depend on mechanics) and the same
 *             random draws go to the same cells (division order is by id).
 *   ensemble  cells.clones 10 .. 1000 (fol_ensemble_run): error = max_i final_F_sem (the
 *             statistical error of the mean F); also the deviation from the largest run.
 *   stability root_tol, min_tol, grid (fol_stab_params), one at a time with the others at the
 *             paper values (root_tol 1e-10, min_tol 1e-5, grid 8): seconds per onset point,
 *             error = max relative error in eps_c (the leading compression) over the points
 *             mu_f/mu_s = 10 with eps_yy/eps_xx = 0, 0.5, 1 and mu_f/mu_s = 1000, ratio 0.5.
 *   planes    sampler (wood/inverse) x samples 1e2 .. 1e7 at kappa = 2 (Fig 4):
 *             error = max abs error of the 9 class fractions against the exact fractions
 *             (numerical integration of the vMF density over the cut-angle classes).
 *   preset    accuracy = draft|paper|reference from a scene text: a small ensemble (cells +
 *             fit) and the Fig 9 chain onset (ratio from the ensemble), plus the stability
 *             points above; errors against the tightest settings.
 *   relax     (ensemble mean) the same N clones at each tol: bias of the mean F against
 *             relax.tol 1e-9, to be read against its noise sqrt(2) sem.
 * usage: bench_tradeoff [--quick] [--only STAGE]   Timings are wall and process CPU time
 * of this process; on a loaded machine they are noisy.  Never asserts time. */
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "folia/ensemble.h"
#include "folia/fit.h"
#include "cells/growth.h"
#include "cells/relax.h"
#include "folia/vmf.h"
#include "folia/scene.h"
#include "folia/sim.h"
#include "folia/stability.h"

static double now(void) { return omp_get_wtime(); }

static double cpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int quick;

static void die(const char *what, const fol_error *e)
{
    fprintf(stderr, "bench_tradeoff: %s: %s\n", what, e->msg);
    exit(1);
}

/* ---- scene parameters ------------------------------------------------------------- */

static const char *CLONE_SCENE =
    "[scene]\nstages = cells, fit\nseed = 1\n"
    "[cells]\ninitial = block\nblock_n = 3\nkappa = 4\nstop_factor = 2\n";

static fol_params scene_params(const char *text, const char *accuracy)
{
    char buf[1024];
    snprintf(buf, sizeof buf, "%s", text);
    if (accuracy) {
        /* insert "accuracy = X" into [scene] */
        char *s = strstr(buf, "[scene]\n");
        char rest[1024];
        snprintf(rest, sizeof rest, "%s", s + 8);
        snprintf(s + 8, sizeof buf - (size_t)(s + 8 - buf), "accuracy = %s\n%s", accuracy, rest);
    }
    fol_scene sc;
    fol_error e = {0};
    if (fol_scene_parse(&sc, buf, "bench_tradeoff", NULL, 0, &e))
        die("scene", &e);
    fol_params p = sc.p;
    fol_scene_free(&sc);
    return p;
}

/* ---- relaxation ------------------------------------------------------------------- */

typedef struct {
    double F[9];
    size_t n;
    int64_t max_id;
    double *pos_by_id; /* 3 (max_id + 1), NAN where no cell */
    long iters;
    int capped;
} clone_result;

static void grow(const fol_params *p, int clone_index, clone_result *out, double *sec,
                 double *csec)
{
    fol_error e = {0};
    fol_sim *s = NULL;
    double t0 = now(), c0 = cpu();
    if (fol_sim_create(&s, p, 0, clone_index, &e))
        die("sim create", &e);
    long iters = 0;
    int capped = 0;
    fol_step_record r;
    while (!fol_sim_finished(s)) {
        if (fol_sim_step(s, &r, &e))
            die("sim step", &e);
        iters += r.relax_growth.iterations + r.relax_division.iterations;
        capped += r.relax_growth.capped + r.relax_division.capped;
    }
    *sec = now() - t0;
    *csec = cpu() - c0;
    const fol_step_record *h = fol_sim_history(s);
    memcpy(out->F, h[fol_sim_history_len(s) - 1].F, sizeof out->F);
    const fol_clone *c = fol_sim_clone(s);
    out->n = c->n;
    out->max_id = c->next_id;
    out->pos_by_id = malloc(3 * (size_t)(c->next_id + 1) * sizeof(double));
    for (int64_t i = 0; i < 3 * (c->next_id + 1); i++)
        out->pos_by_id[i] = NAN;
    for (size_t j = 0; j < c->n; j++)
        memcpy(out->pos_by_id + 3 * c->id[j], c->pos + 3 * j, 3 * sizeof(double));
    out->iters = iters;
    out->capped = capped;
    fol_sim_destroy(s);
}

static double f_err(const double *a, const double *b)
{
    double m = 0.0;
    for (int i = 0; i < 9; i++) {
        double d = fabs(a[i] - b[i]);
        if (!(d <= m))
            m = d;
    }
    return m;
}

/* max |y - y_ref| / r0 over cells matched by id; INFINITY when the id sets differ */
static double pos_err(const clone_result *a, const clone_result *ref, double r0)
{
    if (a->max_id != ref->max_id || a->n != ref->n)
        return INFINITY;
    double m = 0.0;
    for (int64_t i = 0; i <= a->max_id; i++) {
        const double *x = a->pos_by_id + 3 * i, *y = ref->pos_by_id + 3 * i;
        if (isnan(x[0]) != isnan(y[0]))
            return INFINITY;
        if (isnan(x[0]))
            continue;
        double d = sqrt((x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]) +
                        (x[2] - y[2]) * (x[2] - y[2])) / r0;
        if (d > m)
            m = d;
    }
    return m;
}

/* One relaxation from a fixed out-of-equilibrium state: the doubled clone of the reference
 * run after three growth substeps without relaxing, relaxed at each tol; error against the
 * same state relaxed at 1e-11 (positions by id, and F fitted from the markers).  Unlike the
 * whole growth this isolates the static error of one relaxation. */
static void relax_copy(const fol_clone *start, const fol_params *p, double tol, fol_clone *out,
                       double *sec, double *csec, fol_relax_stats *st)
{
    fol_error e = {0};
    memset(out, 0, sizeof *out);
    if (fol_clone_copy(out, start, &e))
        die("clone copy", &e);
    fol_relaxer *rx = NULL;
    if (fol_relaxer_create(&rx, &e))
        die("relaxer", &e);
    fol_relax_params rp = p->relax;
    rp.tol = tol;
    rp.max_iter = 200000;
    double t0 = now(), c0 = cpu();
    if (fol_relax(rx, out, &p->mech, &rp, st, &e))
        die("relax", &e);
    *sec = now() - t0;
    *csec = cpu() - c0;
    fol_relaxer_destroy(rx);
}

static double clone_pos_err(const fol_clone *a, const fol_clone *b, double r0)
{
    /* cells may be reordered: match by id (ids are < next_id) */
    int64_t m = a->next_id;
    long *ix = malloc((size_t)(m + 1) * sizeof(long));
    for (int64_t i = 0; i <= m; i++)
        ix[i] = -1;
    for (size_t j = 0; j < b->n; j++)
        ix[b->id[j]] = (long)j;
    double d = 0.0;
    for (size_t j = 0; j < a->n; j++) {
        long k = ix[a->id[j]];
        if (k < 0) {
            d = INFINITY;
            break;
        }
        double s = 0.0;
        for (int q = 0; q < 3; q++) {
            double x = a->pos[3 * j + q] - b->pos[3 * k + q];
            s += x * x;
        }
        d = fmax(d, sqrt(s) / r0);
    }
    free(ix);
    return d;
}

static void bench_relax_once(const fol_params *p0)
{
    fol_params p = *p0;
    p.relax.tol = 1e-11;
    p.relax.max_iter = 200000;
    fol_error e = {0};
    fol_sim *s = NULL;
    if (fol_sim_create(&s, &p, 0, 0, &e))
        die("sim create", &e);
    while (!fol_sim_finished(s))
        if (fol_sim_step(s, NULL, &e))
            die("sim step", &e);
    fol_clone start = {0};
    if (fol_clone_copy(&start, fol_sim_clone(s), &e))
        die("clone copy", &e);
    fol_sim_destroy(s);
    for (int k = 0; k < 3; k++)
        fol_growth_grow(&start);
    fol_clone ref;
    double sec, csec, Fref[9], F[9];
    fol_relax_stats st;
    relax_copy(&start, &p, 1e-11, &ref, &sec, &csec, &st);
    if (fol_fit_clone(&ref, Fref, NULL, &e))
        die("fit", &e);
    printf("{\"stage\": \"relax\", \"knob\": \"relax.tol\", \"setting\": 1e-11, \"series\": "
           "\"one relaxation (reference)\", \"seconds\": %.5f, \"cpu_seconds\": %.5f, \"cells\": %zu, "
           "\"iterations\": %d, \"residual\": %.3e, \"reference\": true}\n",
           sec, csec, ref.n, st.iterations, st.residual);
    for (int k = 2; k <= 10; k++) {
        fol_clone c;
        double tol = pow(10.0, -k);
        relax_copy(&start, &p, tol, &c, &sec, &csec, &st);
        if (fol_fit_clone(&c, F, NULL, &e))
            die("fit", &e);
        double ep = clone_pos_err(&c, &ref, p.mech.r0);
        printf("{\"stage\": \"relax\", \"knob\": \"relax.tol\", \"setting\": %g, \"series\": "
               "\"one relaxation (positions)\", \"seconds\": %.5f, \"cpu_seconds\": %.5f, \"error\": "
               "%.3e, \"error_kind\": \"max |y - y_ref| / r0 after one relaxation of %zu cells from "
               "the same state\", \"F_error\": %.3e, \"iterations\": %d, \"residual\": %.3e}\n",
               tol, sec, csec, ep, c.n, f_err(F, Fref), st.iterations, st.residual);
        fflush(stdout);
        fol_clone_free(&c);
    }
    fol_clone_free(&ref);
    fol_clone_free(&start);
}

static void bench_relax(void)
{
    omp_set_num_threads(1);
    fol_params p = scene_params(CLONE_SCENE, NULL);
    int nclones = quick ? 2 : 4;
    p.relax.max_iter = 200000;
    clone_result ref[8];
    double rsec = 0.0, rcpu = 0.0;
    long riters = 0;
    p.relax.tol = 1e-11;
    for (int c = 0; c < nclones; c++) {
        double s, cs;
        grow(&p, c, &ref[c], &s, &cs);
        rsec += s;
        rcpu += cs;
        riters += ref[c].iters;
        if (ref[c].capped)
            fprintf(stderr, "bench_tradeoff: reference clone %d capped\n", c);
    }
    printf("{\"stage\": \"relax\", \"knob\": \"relax.tol\", \"setting\": 1e-11, \"series\": "
           "\"reference\", \"seconds\": %.4f, \"cpu_seconds\": %.4f, \"clones\": %d, "
           "\"cells\": %zu, \"iterations_per_clone\": %ld, \"reference\": true}\n",
           rsec / nclones, rcpu / nclones, nclones, ref[0].n, riters / nclones);
    fflush(stdout);
    for (int k = 2; k <= 10; k++) {
        p.relax.tol = pow(10.0, -k);
        double sec = 0.0, csec = 0.0, ef = 0.0, ep = 0.0;
        long iters = 0;
        int capped = 0;
        for (int c = 0; c < nclones; c++) {
            clone_result r;
            double s, cs;
            grow(&p, c, &r, &s, &cs);
            sec += s;
            csec += cs;
            iters += r.iters;
            capped += r.capped;
            ef = fmax(ef, f_err(r.F, ref[c].F));
            ep = fmax(ep, pos_err(&r, &ref[c], p.mech.r0));
            free(r.pos_by_id);
        }
        printf("{\"stage\": \"relax\", \"knob\": \"relax.tol\", \"setting\": %g, \"series\": "
               "\"relax.tol (F)\", \"seconds\": %.4f, \"cpu_seconds\": %.4f, \"error\": %.3e, "
               "\"error_kind\": \"max |F - F_ref| of the final F, worst of %d clones\", "
               "\"pos_error_r0\": %.3e, \"iterations_per_clone\": %ld, \"capped\": %d}\n",
               p.relax.tol, sec / nclones, csec / nclones, ef, nclones, ep, iters / nclones,
               capped);
        printf("{\"stage\": \"relax\", \"knob\": \"relax.tol\", \"setting\": %g, \"series\": "
               "\"relax.tol (positions)\", \"seconds\": %.4f, \"cpu_seconds\": %.4f, \"error\": "
               "%.3e, \"error_kind\": \"max |y - y_ref| / r0 over cells matched by id, worst of "
               "%d clones\"}\n",
               p.relax.tol, sec / nclones, csec / nclones, ep, nclones);
        fflush(stdout);
    }
    /* the floor: the same tol (1e-7) with E perturbed by 1e-14 relative (rounding level;
     * the equilibrium does not depend on E): how far apart do two runs end? */
    {
        fol_params q = p;
        q.relax.tol = 1e-7;
        double ef = 0.0, ep = 0.0, sec = 0.0, csec = 0.0;
        for (int c = 0; c < nclones; c++) {
            clone_result a, b;
            double s1, c1;
            grow(&q, c, &a, &s1, &c1);
            fol_params q2 = q;
            q2.mech.E *= 1.0 + 1e-14;
            grow(&q2, c, &b, &s1, &c1);
            sec += s1;
            csec += c1;
            ef = fmax(ef, f_err(a.F, b.F));
            ep = fmax(ep, pos_err(&a, &b, p.mech.r0));
            free(a.pos_by_id);
            free(b.pos_by_id);
        }
        printf("{\"stage\": \"relax\", \"knob\": \"mech.E * (1 + 1e-14)\", \"setting\": 1e-7, "
               "\"series\": \"rounding-level perturbation\", \"seconds\": %.4f, \"cpu_seconds\": %.4f, "
               "\"error\": %.3e, \"error_kind\": \"max |F - F'| of the final F between E and "
               "E (1 + 1e-14) at relax.tol 1e-7, worst of %d clones\", \"pos_error_r0\": %.3e}\n",
               sec / nclones, csec / nclones, ef, nclones, ep);
        fflush(stdout);
    }
    for (int c = 0; c < nclones; c++)
        free(ref[c].pos_by_id);
    bench_relax_once(&p);
}

/* ---- ensemble size ------------------------------------------------------------------ */

static void bench_ensemble(void)
{
    omp_set_num_threads(2);
    fol_params p = scene_params(CLONE_SCENE, NULL);
    const int sizes[] = {10, 30, 100, 300, 1000};
    int ns = quick ? 3 : 5;
    fol_ensemble res[5];
    double sec[5], csec[5];
    for (int i = 0; i < ns; i++) {
        p.cells.clones = sizes[i];
        fol_error e = {0};
        double t0 = now(), c0 = cpu();
        if (fol_ensemble_run(&p, 0, NULL, &res[i], &e) || fol_ensemble_summarise(&res[i], NULL, &e))
            die("ensemble", &e);
        sec[i] = now() - t0;
        csec[i] = cpu() - c0;
    }
    const double *big = res[ns - 1].stats.final_F_mean;
    for (int i = 0; i < ns; i++) {
        const fol_ensemble_stats *st = &res[i].stats;
        double sem = 0.0;
        for (int q = 0; q < 9; q++)
            sem = fmax(sem, st->final_F_sem[q]);
        printf("{\"stage\": \"ensemble\", \"knob\": \"cells.clones\", \"setting\": %d, \"series\": "
               "\"ensemble size\", \"seconds\": %.4f, \"cpu_seconds\": %.4f, \"threads\": 2, "
               "\"error\": %.3e, \"error_kind\": \"max_ij final_F_sem (standard error of the mean "
               "final F)\", \"sem_Fxx\": %.3e, \"sem_Fyy\": %.3e, \"F_xx\": %.6f, \"F_yy\": %.6f, "
               "\"F_zz\": %.6f, \"dev_from_largest\": %.3e, \"largest\": %d}\n",
               sizes[i], sec[i], csec[i], sem, st->final_F_sem[0], st->final_F_sem[4],
               st->final_F_mean[0], st->final_F_mean[4], st->final_F_mean[8],
               i == ns - 1 ? 0.0 : f_err(st->final_F_mean, big), sizes[ns - 1]);
        fflush(stdout);
    }
    for (int i = 0; i < ns; i++)
        fol_ensemble_free(&res[i]);
}

/* relax.tol against the ensemble mean: single clones decorrelate (see bench_relax), so the
 * question is whether a loose tolerance biases the mean F.  Same N clones (same seeds) at
 * each tol and at 1e-9; error = max over the diagonal of |mean F - mean F_ref|, to be read
 * against the noise sqrt(2) sem of a difference of two independent means. */
static void bench_relax_ensemble(void)
{
    omp_set_num_threads(2);
    fol_params p = scene_params(CLONE_SCENE, NULL);
    p.cells.clones = quick ? 30 : 200;
    p.relax.max_iter = 200000;
    fol_error e = {0};
    fol_ensemble ref;
    p.relax.tol = 1e-9;
    double t0 = now(), c0 = cpu();
    if (fol_ensemble_run(&p, 0, NULL, &ref, &e) || fol_ensemble_summarise(&ref, NULL, &e))
        die("ensemble", &e);
    printf("{\"stage\": \"relax\", \"knob\": \"relax.tol\", \"setting\": 1e-9, \"series\": "
           "\"ensemble mean (reference)\", \"clones\": %d, \"seconds\": %.3f, \"cpu_seconds\": %.3f, "
           "\"F_diag\": [%.6f, %.6f, %.6f], \"sem_diag\": [%.2e, %.2e, %.2e], \"reference\": true}\n",
           p.cells.clones, now() - t0, cpu() - c0, ref.stats.final_F_mean[0], ref.stats.final_F_mean[4],
           ref.stats.final_F_mean[8], ref.stats.final_F_sem[0], ref.stats.final_F_sem[4],
           ref.stats.final_F_sem[8]);
    fflush(stdout);
    const double tols[] = {1e-2, 1e-3, 1e-4, 1e-5, 1e-7};
    for (int k = 0; k < 5; k++) {
        p.relax.tol = tols[k];
        fol_ensemble res;
        t0 = now();
        c0 = cpu();
        if (fol_ensemble_run(&p, 0, NULL, &res, &e) || fol_ensemble_summarise(&res, NULL, &e))
            die("ensemble", &e);
        double sec = now() - t0, csec = cpu() - c0;
        double d = 0.0, z = 0.0, sem = 0.0;
        for (int q = 0; q < 9; q += 4) {
            double dq = fabs(res.stats.final_F_mean[q] - ref.stats.final_F_mean[q]);
            double sq = sqrt(0.5 * (res.stats.final_F_sem[q] * res.stats.final_F_sem[q] +
                                    ref.stats.final_F_sem[q] * ref.stats.final_F_sem[q]));
            d = fmax(d, dq);
            sem = fmax(sem, sq);
            z = fmax(z, dq / (sqrt(2.0) * sq));
        }
        /* per-clone decorrelation: rms over clones of F_xx - F_xx,ref against the spread */
        double rms = 0.0;
        for (int c = 0; c < res.n_clones; c++) {
            double a = res.hist[c][res.len[c] - 1].F[0], b = ref.hist[c][ref.len[c] - 1].F[0];
            rms += (a - b) * (a - b);
        }
        rms = sqrt(rms / res.n_clones);
        printf("{\"stage\": \"relax\", \"knob\": \"relax.tol\", \"setting\": %g, \"series\": "
               "\"relax.tol (ensemble mean F)\", \"clones\": %d, \"seconds\": %.3f, \"cpu_seconds\": "
               "%.3f, \"cpu_seconds_per_clone\": %.4f, \"error\": %.3e, \"error_kind\": \"max_i |mean "
               "F_ii - mean F_ii,ref| over %d clones (relax.tol 1e-9 reference)\", \"sem\": %.3e, "
               "\"z\": %.2f, \"rms_clone_Fxx_diff\": %.3e, \"std_Fxx\": %.3e, \"F_diag\": [%.6f, "
               "%.6f, %.6f]}\n",
               tols[k], p.cells.clones, sec, csec, csec / p.cells.clones, d, p.cells.clones, sem, z,
               rms, ref.stats.final_F_std[0], res.stats.final_F_mean[0], res.stats.final_F_mean[4],
               res.stats.final_F_mean[8]);
        fflush(stdout);
        fol_ensemble_free(&res);
    }
    fol_ensemble_free(&ref);
}

/* ---- stability ---------------------------------------------------------------------- */

typedef struct {
    double mu_ratio, eps_ratio;
} stab_point;
static const stab_point POINTS[] = {{10, 0.0}, {10, 0.5}, {10, 1.0}, {1000, 0.5}};
#define NPOINTS 4

static double lead(const fol_onset *o) { return fmax(o->eps_xx, o->eps_yy); }

/* eps_c at every point; returns seconds per point (best of reps) */
static double stab_run(const fol_stab_params *base, double eps[NPOINTS], double *cpu_per,
                       long *evals)
{
    int reps = quick ? 1 : 3;
    double best = INFINITY, bestc = 0.0;
    long ev = 0;
    for (int r = 0; r < reps; r++) {
        double t0 = now(), c0 = cpu();
        ev = 0;
        for (int i = 0; i < NPOINTS; i++) {
            fol_stab_params q = *base;
            q.mu_ratio = POINTS[i].mu_ratio;
            fol_onset o;
            fol_error e = {0};
            if (fol_stability_onset(&q, FOL_PATH_RATIO, POINTS[i].eps_ratio, 0, &o, &e))
                die("onset", &e);
            eps[i] = lead(&o);
            ev += o.evals;
        }
        double dt = now() - t0;
        if (dt < best) {
            best = dt;
            bestc = cpu() - c0;
        }
    }
    *cpu_per = bestc / NPOINTS;
    *evals = ev / NPOINTS;
    return best / NPOINTS;
}

static double eps_err(const double *a, const double *ref)
{
    double m = 0.0;
    for (int i = 0; i < NPOINTS; i++)
        m = fmax(m, fabs(a[i] - ref[i]) / ref[i]);
    return m;
}

static fol_stab_params stab_tightest(void)
{
    fol_stab_params q;
    fol_stab_defaults(&q);
    q.root_tol = 1e-14;
    q.min_tol = 1e-9;
    q.grid = 32;
    return q;
}

static double STAB_REF[NPOINTS];

static void stab_line(const char *knob, double setting, const char *series, const fol_stab_params *q)
{
    double eps[NPOINTS], cp;
    long ev;
    double s = stab_run(q, eps, &cp, &ev);
    printf("{\"stage\": \"stability\", \"knob\": \"%s\", \"setting\": %g, \"series\": \"%s\", "
           "\"seconds\": %.6f, \"cpu_seconds\": %.6f, \"error\": %.3e, \"error_kind\": \"max relative "
           "error in eps_c over %d onset points\", \"root_tol\": %g, \"min_tol\": %g, \"grid\": %d, "
           "\"evals_per_point\": %ld}\n",
           knob, setting, series, s, cp, eps_err(eps, STAB_REF), NPOINTS, q->root_tol, q->min_tol,
           q->grid, ev);
    fflush(stdout);
}

static void stab_reference(void)
{
    static int done;
    if (done)
        return;
    fol_stab_params q = stab_tightest();
    double cp;
    long ev;
    double s = stab_run(&q, STAB_REF, &cp, &ev);
    printf("{\"stage\": \"stability\", \"knob\": \"all\", \"setting\": 0, \"series\": \"reference\", "
           "\"seconds\": %.6f, \"cpu_seconds\": %.6f, \"root_tol\": %g, \"min_tol\": %g, \"grid\": %d, "
           "\"evals_per_point\": %ld, \"reference\": true, \"eps_c\": [%.15g, %.15g, %.15g, %.15g]}\n",
           s, cp, q.root_tol, q.min_tol, q.grid, ev, STAB_REF[0], STAB_REF[1], STAB_REF[2], STAB_REF[3]);
    fflush(stdout);
    done = 1;
}

/* the sweeps hold the other knobs at the paper values (root_tol 1e-10, min_tol 1e-5,
 * grid 8) so that the time is that of a normal run; the error is against the tightest */
static fol_stab_params stab_paper(void)
{
    fol_stab_params q;
    fol_stab_defaults(&q);
    q.root_tol = 1e-10;
    q.min_tol = 1e-5;
    q.grid = 8;
    return q;
}

static void bench_stability(void)
{
    omp_set_num_threads(1);
    stab_reference();
    for (int k = 2; k <= 13; k += quick ? 2 : 1) {
        fol_stab_params q = stab_paper();
        q.root_tol = pow(10.0, -k);
        stab_line("stability.root_tol", q.root_tol, "stability.root_tol", &q);
    }
    const double mins[] = {5e-2, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8};
    for (int k = 0; k < 8; k += quick ? 2 : 1) {
        fol_stab_params q = stab_paper();
        q.min_tol = mins[k];
        stab_line("stability.min_tol", q.min_tol, "stability.min_tol", &q);
    }
    const int grids[] = {3, 4, 5, 6, 8, 12, 16, 24};
    for (int k = 0; k < 8; k += quick ? 2 : 1) {
        fol_stab_params q = stab_paper();
        q.grid = grids[k];
        stab_line("stability.grid", q.grid, "stability.grid", &q);
    }
}

/* ---- vMF / Fig 4 -------------------------------------------------------------------- */

/* P(angle < theta) in the sagittal (equivalently transverse) cut for mu = e1:
 * angle = atan2(|w|, s |sin phi|), w = mu.x, s = sqrt(1 - w^2), phi uniform, so for fixed w
 * the fraction of phi with angle < theta is 1 - (2/pi) asin(|w| / (s tan theta)) when
 * |w| < sin theta, else 0.  Substituting w = +-sin(theta) sin(v), v in [0, pi/2], makes
 * the integrand smooth (the square-root edge at |w| = sin theta becomes linear); composite
 * Simpson on n intervals. */
static double vmf_pdf_w(double kappa, double w)
{
    if (kappa == 0.0)
        return 0.5;
    if (kappa < 1e-3)
        return 0.5 * (1.0 + kappa * w); /* first order, good to kappa^2 */
    /* kappa e^{kappa w} / (2 sinh kappa) = kappa e^{kappa (w - 1)} / (1 - e^{-2 kappa}) */
    return kappa * exp(kappa * (w - 1.0)) / (-expm1(-2.0 * kappa));
}

static double frac_below(double kappa, double theta, int n)
{
    double st = sin(theta), tt = tan(theta);
    double sum = 0.0, h = (M_PI / 2) / n;
    for (int i = 0; i <= n; i++) {
        double v = i * h, w = st * sin(v), s = sqrt(1.0 - w * w);
        double c = w / (s * tt);
        if (c > 1.0)
            c = 1.0;
        double q = 1.0 - (2.0 / M_PI) * asin(c);
        double f = (vmf_pdf_w(kappa, w) + vmf_pdf_w(kappa, -w)) * q * st * cos(v);
        double wt = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
        sum += wt * f;
    }
    return sum * h / 3.0;
}

/* exact fractions[cut][class] for mu = e1 */
static void exact_fractions(double kappa, int n, double fr[FOL_NCUTS][3])
{
    double p30 = frac_below(kappa, M_PI / 6, n), p60 = frac_below(kappa, M_PI / 3, n);
    for (int c = 0; c < 2; c++) { /* sagittal, transverse: same by symmetry about mu */
        fr[c][0] = p30;
        fr[c][1] = p60 - p30;
        fr[c][2] = 1.0 - p60;
    }
    for (int k = 0; k < 3; k++) /* coronal: the angle is the azimuth folded: uniform */
        fr[2][k] = 1.0 / 3.0;
}

static void bench_planes(void)
{
    const double kappa = 2.0, mu[3] = {1, 0, 0};
    double ex[FOL_NCUTS][3], ex2[FOL_NCUTS][3];
    exact_fractions(kappa, 4000, ex);
    exact_fractions(kappa, 8000, ex2);
    double qerr = 0.0;
    for (int c = 0; c < FOL_NCUTS; c++)
        for (int k = 0; k < 3; k++)
            qerr = fmax(qerr, fabs(ex[c][k] - ex2[c][k]));
    printf("{\"stage\": \"planes\", \"knob\": \"exact\", \"kappa\": %g, \"sagittal\": [%.12f, %.12f, "
           "%.12f], \"coronal\": [%.12f, %.12f, %.12f], \"quadrature_change_n4000_to_8000\": %.2e}\n",
           kappa, ex[0][0], ex[0][1], ex[0][2], ex[2][0], ex[2][1], ex[2][2], qerr);
    fflush(stdout);
    const char *names[2] = {"wood", "inverse"};
    int kmax = quick ? 6 : 7;
    int reps = 4;
    static fol_plane_stats st;
    for (int smp = 0; smp < 2; smp++)
        for (int k = 2; k <= kmax; k++) {
            size_t n = (size_t)llround(pow(10.0, k));
            double sec = 0.0, csec = 0.0, rms = 0.0, emax = 0.0, sig = 0.0;
            for (int r = 0; r < reps; r++) {
                fol_rng rng;
                fol_error e = {0};
                fol_rng_init(&rng, 1, 0, 100 * k + r, FOL_STREAM_DIRECTIONS, &e);
                double t0 = now(), c0 = cpu();
                if (fol_plane_stats_sample(&rng, mu, kappa, smp, n, 90, NULL, &st, &e))
                    die("planes", &e);
                sec += now() - t0;
                csec += cpu() - c0;
                double m = 0.0;
                for (int c = 0; c < FOL_NCUTS; c++)
                    for (int q = 0; q < 3; q++) {
                        m = fmax(m, fabs(st.fractions[c][q] - ex[c][q]));
                        sig = fmax(sig, sqrt(ex[c][q] * (1 - ex[c][q]) / (double)n));
                    }
                rms += m * m;
                emax = fmax(emax, m);
            }
            char series[64];
            snprintf(series, sizeof series, "vMF samples (%s)", names[smp]);
            printf("{\"stage\": \"planes\", \"knob\": \"planes.samples\", \"setting\": %zu, "
                   "\"sampler\": \"%s\", \"series\": \"%s\", \"seconds\": %.6f, \"cpu_seconds\": %.6f, "
                   "\"error\": %.3e, \"error_kind\": \"max abs error of the 9 class fractions vs "
                   "exact, rms over %d streams\", \"worst\": %.3e, \"binomial_sigma\": %.3e, "
                   "\"ns_per_sample\": %.2f}\n",
                   n, names[smp], series, sec / reps, csec / reps, sqrt(rms / reps), reps, emax, sig,
                   1e9 * sec / reps / (double)n);
            fflush(stdout);
        }
}

/* ---- presets -------------------------------------------------------------------------- */

static void bench_presets(void)
{
    omp_set_num_threads(2);
    stab_reference();
    int clones = quick ? 8 : 20;
    /* the three presets, and the draft with the proposed stability.root_tol 1e-8 */
    const char *acc[4] = {"draft", "paper", "reference", "draft"};
    const char *label[4] = {"draft", "paper", "reference", "draft, root_tol 1e-8 (proposed)"};
    char text[1024];
    snprintf(text, sizeof text,
             "[scene]\nstages = cells, fit, stability\nseed = 1\n"
             "[cells]\ninitial = block\nblock_n = 3\nkappa = 4\nstop_factor = 2\nclones = %d\n"
             "[stability]\nmu_ratio = 10\npath = fit\n", clones);
    /* the truth: relax.tol 1e-10 (1e-11 stalls at the residual floor in some states), tightest stability */
    fol_params t = scene_params(text, "reference");
    t.relax.tol = 1e-10;
    t.relax.max_iter = 200000;
    fol_ensemble truth;
    fol_error e = {0};
    double t0 = now();
    if (fol_ensemble_run(&t, 0, NULL, &truth, &e) || fol_ensemble_summarise(&truth, NULL, &e))
        die("truth ensemble", &e);
    double truth_sec = now() - t0;
    fol_stab_params tq = stab_tightest();
    fol_onset to;
    if (fol_stability_onset(&tq, FOL_PATH_RATIO, truth.stats.eps_ratio, 0, &to, &e))
        die("truth onset", &e);
    double truth_chain = lead(&to);
    printf("{\"stage\": \"preset\", \"knob\": \"truth\", \"clones\": %d, \"seconds_cells_fit\": %.3f, "
           "\"relax_tol\": 1e-10, \"eps_ratio\": %.9f, \"eps_c_chain\": %.12f, \"reference\": true}\n",
           clones, truth_sec, truth.stats.eps_ratio, truth_chain);
    fflush(stdout);
    for (int a = 0; a < 4; a++) {
        fol_params p = scene_params(text, acc[a]);
        if (a == 3)
            p.stab.root_tol = 1e-8;
        fol_ensemble res;
        double c0 = cpu();
        t0 = now();
        if (fol_ensemble_run(&p, 0, NULL, &res, &e) || fol_ensemble_summarise(&res, NULL, &e))
            die("preset ensemble", &e);
        double sec = now() - t0, csec = cpu() - c0;
        double ef_mean = f_err(res.stats.final_F_mean, truth.stats.final_F_mean), ef_clone = 0.0;
        for (int c = 0; c < clones; c++) {
            const fol_step_record *h = res.hist[c], *g = truth.hist[c];
            ef_clone = fmax(ef_clone, f_err(h[res.len[c] - 1].F, g[truth.len[c] - 1].F));
        }
        double sem = 0.0;
        for (int q = 0; q < 9; q++)
            sem = fmax(sem, res.stats.final_F_sem[q]);
        /* stability at the fixed points, one thread */
        omp_set_num_threads(1);
        double eps[NPOINTS], cp;
        long ev;
        double ssec = stab_run(&p.stab, eps, &cp, &ev);
        /* the Fig 9 chain: eps_yy/eps_xx (eps_ratio) from this preset's ensemble */
        fol_onset o;
        double c1 = now();
        if (fol_stability_onset(&p.stab, FOL_PATH_RATIO, res.stats.eps_ratio, 0, &o, &e))
            die("preset onset", &e);
        double chain_sec = now() - c1;
        omp_set_num_threads(2);
        printf("{\"stage\": \"preset\", \"knob\": \"scene.accuracy\", \"setting\": \"%s\", "
               "\"series\": \"presets\", \"relax_tol\": %g, \"root_tol\": %g, \"min_tol\": %g, "
               "\"grid\": %d, \"clones\": %d, \"seconds\": %.4f, \"cpu_seconds\": %.4f, "
               "\"seconds_per_clone\": %.4f, \"error\": %.3e, \"error_kind\": \"max |F - F_ref| of "
               "the final F, worst clone\", \"F_mean_error\": %.3e, \"F_sem\": %.3e, "
               "\"seconds_per_onset\": %.6f, \"eps_c_error\": %.3e, \"chain_seconds\": %.6f, "
               "\"eps_c_chain_error\": %.3e}\n",
               label[a], p.relax.tol, p.stab.root_tol, p.stab.min_tol, p.stab.grid, clones, sec, csec,
               sec / clones, ef_clone, ef_mean, sem, ssec, eps_err(eps, STAB_REF), chain_sec,
               fabs(lead(&o) - truth_chain) / truth_chain);
        fflush(stdout);
        fol_ensemble_free(&res);
    }
    fol_ensemble_free(&truth);
}

int main(int argc, char **argv)
{
    const char *only = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--quick"))
            quick = 1;
        else if (!strcmp(argv[i], "--only") && i + 1 < argc)
            only = argv[++i];
        else {
            fprintf(stderr, "usage: bench_tradeoff [--quick] [--only relax|relax_ensemble|ensemble|stability|planes|preset]\n");
            return 2;
        }
    }
    if (!only || !strcmp(only, "planes"))
        bench_planes();
    if (!only || !strcmp(only, "stability"))
        bench_stability();
    if (!only || !strcmp(only, "relax"))
        bench_relax();
    if (!only || !strcmp(only, "relax_ensemble"))
        bench_relax_ensemble();
    if (!only || !strcmp(only, "preset"))
        bench_presets();
    if (!only || !strcmp(only, "ensemble"))
        bench_ensemble();
    return 0;
}
