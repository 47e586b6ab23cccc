/* ensemble: statistics on synthetic histories, and clone ensembles (Figs 6-7 physics). */
#include <criterion/criterion.h>
#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "folia/ensemble.h"
#include "folia/scene.h"
#include "core/linalg.h"

#include "testutil.h"

/* ------------------------------------------------------------------------------------
 * Synthetic histories */

static void set_rec(fol_step_record *r, int step, const double F[9])
{
    memset(r, 0, sizeof *r);
    r->step = step;
    r->cells = (size_t)(27 + step);
    if (F) {
        memcpy(r->F, F, sizeof r->F);
        r->detF = fol_det3(F);
        r->fit_cond = 1.5;
    } else {
        for (int i = 0; i < 9; i++)
            r->F[i] = NAN;
        r->detF = NAN;
        r->fit_cond = NAN;
    }
}

/* A set of histories as the stats function takes them. */
typedef struct hset {
    int n;
    fol_step_record **rec;
    size_t *len;
} hset;

static hset hset_new(int n)
{
    hset h = {n, calloc((size_t)n, sizeof(fol_step_record *)), calloc((size_t)n, sizeof(size_t))};
    return h;
}

static void hset_free(hset *h)
{
    for (int c = 0; c < h->n; c++)
        free(h->rec[c]);
    free(h->rec);
    free(h->len);
}

static int hset_stats(const hset *h, fol_ensemble_stats *st, fol_error *err)
{
    return fol_ensemble_compute_stats(h->n, (const fol_step_record *const *)h->rec, h->len, NULL, st,
                                      err);
}

/* n clones, random lengths, F drifting from I; some records without F (not fit steps). */
static hset synthetic(int n, uint64_t seed)
{
    uint64_t s = seed;
    hset h = hset_new(n);
    for (int c = 0; c < n; c++) {
        h.len[c] = 3 + (size_t)(urand(&s) * 40);
        h.rec[c] = malloc(h.len[c] * sizeof **h.rec);
        double F[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
        for (size_t k = 0; k < h.len[c]; k++) {
            if (k > 0)
                for (int i = 0; i < 9; i++)
                    F[i] += 0.02 * (urand(&s) - (i % 4 == 0 ? 0.2 : 0.5));
            int no_fit = k > 0 && urand(&s) < 0.15;
            set_rec(&h.rec[c][k], (int)k, no_fit ? NULL : F);
        }
    }
    return h;
}

/* The documented rules, written out the slow way: value of clone c in row k. */
static const fol_step_record *brute_row(const hset *h, int c, size_t k)
{
    if (k < h->len[c])
        return isfinite(h->rec[c][k].F[0]) ? &h->rec[c][k] : NULL;
    for (size_t j = h->len[c]; j-- > 0;)
        if (isfinite(h->rec[c][j].F[0]))
            return &h->rec[c][j];
    return NULL;
}

static void brute_stats(const double *x, int n, double *mean, double *std)
{
    long double s = 0, q = 0;
    for (int i = 0; i < n; i++) {
        s += x[i];
        q += (long double)x[i] * x[i];
    }
    *mean = (double)(s / n);
    *std = n > 1 ? (double)sqrtl((q - s * s / n) / (n - 1)) : NAN;
}

static void assert_close(double a, double b, double tol, const char *what, size_t k, int i)
{
    if (isnan(b)) {
        cr_assert(isnan(a), "%s row %zu comp %d: %.17g, expected NaN", what, k, i, a);
        return;
    }
    cr_assert(fabs(a - b) <= tol * fmax(1.0, fabs(b)), "%s row %zu comp %d: %.17g vs %.17g", what,
              k, i, a, b);
}

Test(ensemble, statistics_equal_brute_force)
{
    const int n = 37;
    hset h = synthetic(n, 2024);
    /* Clone 5 never produced an F (e.g. too few markers): it must drop out everywhere. */
    for (size_t k = 0; k < h.len[5]; k++)
        set_rec(&h.rec[5][k], (int)k, NULL);
    fol_ensemble_stats st;
    fol_error err = {0};
    cr_assert_eq(hset_stats(&h, &st, &err), FOL_OK, "%s", err.msg);
    size_t maxlen = 0;
    for (int c = 0; c < n; c++)
        maxlen = h.len[c] > maxlen ? h.len[c] : maxlen;
    cr_assert_eq(st.n_steps, maxlen);
    double x[37], mean, std;
    for (size_t k = 0; k < maxlen; k++) {
        int running = 0;
        for (int c = 0; c < n; c++)
            running += k < h.len[c];
        cr_assert_eq(st.n_running[k], running);
        for (int i = 0; i < 10; i++) {
            int m = 0;
            for (int c = 0; c < n; c++) {
                const fol_step_record *r = brute_row(&h, c, k);
                if (r)
                    x[m++] = i < 9 ? r->F[i] : fol_det3(r->F);
            }
            cr_assert_eq(st.n_valid[k], m);
            brute_stats(x, m, &mean, &std);
            if (i < 9) {
                assert_close(st.F_mean[9 * k + i], mean, 1e-13, "F mean", k, i);
                assert_close(st.F_std[9 * k + i], std, 1e-9, "F std", k, i);
            } else {
                assert_close(st.detF_mean[k], mean, 1e-13, "det mean", k, i);
                assert_close(st.detF_std[k], std, 1e-9, "det std", k, i);
            }
        }
    }
    /* Final values: last finite F of each clone. */
    cr_assert_eq(st.n_final, n - 1);
    for (int i = 0; i < 9; i++) {
        int m = 0;
        for (int c = 0; c < n; c++) {
            const fol_step_record *r = brute_row(&h, c, maxlen + 1);
            if (r)
                x[m++] = r->F[i];
        }
        brute_stats(x, m, &mean, &std);
        assert_close(st.final_F_mean[i], mean, 1e-13, "final mean", 0, i);
        assert_close(st.final_F_std[i], std, 1e-9, "final std", 0, i);
        assert_close(st.final_F_sem[i], std / sqrt(m), 1e-9, "final sem", 0, i);
    }
    static const int off[6] = {1, 2, 3, 5, 6, 7};
    for (int i = 0; i < 6; i++) {
        cr_assert_eq(st.offdiag_mean[i], st.final_F_mean[off[i]]);
        cr_assert_eq(st.offdiag_sem[i], st.final_F_sem[off[i]]);
    }
    double cells = 0;
    for (int c = 0; c < n; c++)
        cells += (double)h.rec[c][h.len[c] - 1].cells;
    cr_assert_float_eq(st.final_cells_mean, cells / n, 1e-12);
    fol_ensemble_stats_free(&st);
    hset_free(&h);
}

Test(ensemble, stopped_clones_hold_their_final_value)
{
    hset h = hset_new(2);
    double A[9] = {1.1, 0, 0, 0, 1.0, 0, 0, 0, 1.0}, B[9] = {1.3, 0, 0, 0, 1.2, 0, 0, 0, 1.0};
    double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    h.len[0] = 3;
    h.rec[0] = malloc(3 * sizeof **h.rec);
    set_rec(&h.rec[0][0], 0, I);
    set_rec(&h.rec[0][1], 1, A);
    set_rec(&h.rec[0][2], 2, NULL); /* last record without F: final is record 1 */
    h.len[1] = 5;
    h.rec[1] = malloc(5 * sizeof **h.rec);
    for (int k = 0; k < 5; k++)
        set_rec(&h.rec[1][k], k, k == 4 ? B : I);
    fol_ensemble_stats st;
    cr_assert_eq(hset_stats(&h, &st, NULL), FOL_OK);
    cr_assert_eq(st.n_steps, 5);
    cr_assert_eq(st.n_valid[2], 1);   /* clone 0 has a record 2, but without F */
    cr_assert_eq(st.n_running[3], 1);
    cr_assert_eq(st.n_valid[3], 2);   /* clone 0 holds A */
    cr_assert_float_eq(st.F_mean[9 * 3], (1.1 + 1.0) / 2, 1e-15);
    cr_assert_float_eq(st.F_mean[9 * 4], (1.1 + 1.3) / 2, 1e-15);
    cr_assert_float_eq(st.F_mean[9 * 4 + 4], (1.0 + 1.2) / 2, 1e-15);
    cr_assert_float_eq(st.F_std[9 * 4], sqrt(0.02), 1e-14);
    cr_assert_float_eq(st.detF_mean[4], (1.1 + 1.3 * 1.2) / 2, 1e-15);
    cr_assert(isnan(st.F_std[9 * 2]), "one clone: no sample std");
    cr_assert_float_eq(st.final_F_mean[0], 1.2, 1e-15);
    cr_assert_float_eq(st.final_F_sem[0], sqrt(0.02) / sqrt(2.0), 1e-14);
    fol_ensemble_stats_free(&st);
    hset_free(&h);
}

Test(ensemble, anisotropy_and_eps_ratio_definitions)
{
    hset h = hset_new(4);
    double F[9] = {1.5, 0, 0, 0, 1.1, 0, 0, 0, 1.25};
    for (int c = 0; c < 4; c++) {
        h.len[c] = 1;
        h.rec[c] = malloc(sizeof **h.rec);
        set_rec(h.rec[c], 0, F);
    }
    fol_ensemble_stats st;
    cr_assert_eq(hset_stats(&h, &st, NULL), FOL_OK);
    cr_assert_float_eq(st.aniso_ratio, 0.5 / 0.1, 1e-12);
    cr_assert_float_eq(st.aniso_ratio_xz, 0.5 / 0.25, 1e-12);
    cr_assert_float_eq(st.eps[0], 1.0 / 3.0, 1e-15);
    cr_assert_float_eq(st.eps[1], 1.0 / 11.0, 1e-15);
    cr_assert_float_eq(st.eps_ratio, 3.0 / 11.0, 1e-13);
    cr_assert_float_eq(st.eps_ratio_z, 0.2 / (1.0 / 3.0), 1e-13);
    cr_assert_eq(st.final_F_std[0], 0.0);
    cr_assert_float_eq(st.final_detF_mean, 1.5 * 1.1 * 1.25, 1e-14);
    fol_ensemble_stats_free(&st);
    hset_free(&h);
}

Test(ensemble, bad_histories_are_input_errors)
{
    hset h = hset_new(2);
    fol_ensemble_stats st;
    fol_error err = {0};
    cr_assert_eq(hset_stats(&h, &st, &err), FOL_EINPUT);
    cr_assert(strstr(err.msg, "clone 0") != NULL, "%s", err.msg);
    h.n = 0;
    cr_assert_eq(hset_stats(&h, &st, &err), FOL_EINPUT);
    h.n = 2;
    hset_free(&h);
}

/* ------------------------------------------------------------------------------------
 * Clone ensembles (need the sim module) */

/* The scene defaults (paper, Table 1) for a block of 27 cells grown to doubling. */
static void test_params(fol_params *p, int clones, double kappa)
{
    fol_params_defaults(p);
    p->stages = FOL_STAGE_CELLS | FOL_STAGE_FIT;
    p->cells.initial = FOL_INIT_BLOCK;
    p->cells.kappa[0] = kappa;
    p->cells.n_kappa = 1;
    p->cells.clones = clones;
}

static int same_history(const fol_ensemble *ea, int ca, const fol_ensemble *eb, int cb)
{
    if (ea->len[ca] != eb->len[cb])
        return 0;
    for (size_t k = 0; k < ea->len[ca]; k++) {
        const fol_step_record *x = &ea->hist[ca][k], *y = &eb->hist[cb][k];
        if (x->step != y->step || x->cells != y->cells || x->divisions != y->divisions ||
            memcmp(x->F, y->F, sizeof x->F) || memcmp(&x->detF, &y->detF, sizeof x->detF) ||
            memcmp(&x->dcn, &y->dcn, sizeof x->dcn) ||
            x->relax_growth.iterations != y->relax_growth.iterations ||
            x->relax_division.iterations != y->relax_division.iterations)
            return 0;
    }
    return 1;
}

typedef struct hook_log {
    int done_calls, last_progress, max_index_seen;
    unsigned char seen[64];
} hook_log;

static void on_done(void *ctx, int ci, const fol_sim *sim)
{
    hook_log *l = ctx;
    l->done_calls++;
    if (ci >= 0 && ci < 64 && fol_sim_finished(sim))
        l->seen[ci]++;
}

static void on_progress(void *ctx, int done, int total)
{
    hook_log *l = ctx;
    if (done == l->last_progress + 1 && total > 0)
        l->last_progress = done;
}

Test(ensemble, bitwise_identical_for_1_and_2_threads)
{
    fol_params p;
    test_params(&p, 6, 16.0);
    fol_ensemble r1, r2;
    fol_error err = {0};
    int nt = omp_get_max_threads();
    omp_set_num_threads(1);
    cr_assert_eq(fol_ensemble_run(&p, 0, NULL, &r1, &err), FOL_OK, "%s", err.msg);
    omp_set_num_threads(2);
    hook_log log = {0};
    fol_ensemble_hooks hooks = {.ctx = &log, .on_clone_done = on_done, .on_progress = on_progress};
    cr_assert_eq(fol_ensemble_run(&p, 0, &hooks, &r2, &err), FOL_OK, "%s", err.msg);
    omp_set_num_threads(nt);
    cr_assert_eq(log.done_calls, 6);
    cr_assert_eq(log.last_progress, 6);
    for (int c = 0; c < 6; c++) {
        cr_assert_eq(log.seen[c], 1, "clone %d reported %d times", c, log.seen[c]);
        cr_assert(same_history(&r1, c, &r2, c), "clone %d differs", c);
        cr_assert(r1.len[c] > 1);
    }
    cr_assert_eq(fol_ensemble_summarise(&r1, NULL, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(fol_ensemble_summarise(&r2, NULL, &err), FOL_OK, "%s", err.msg);
    cr_assert(memcmp(r1.stats.final_F_mean, r2.stats.final_F_mean, sizeof r1.stats.final_F_mean) ==
              0);
    cr_assert(memcmp(r1.stats.F_mean, r2.stats.F_mean, 9 * r1.stats.n_steps * sizeof(double)) ==
              0);
    /* Different clones are different runs. */
    cr_assert(!same_history(&r1, 0, &r1, 1));
    /* Any split of the work: a smaller ensemble reproduces the same clones bit for bit
     * (a clone depends on its own index only, not on how many run beside it). */
    fol_ensemble r3;
    p.cells.clones = 3;
    cr_assert_eq(fol_ensemble_run(&p, 0, NULL, &r3, &err), FOL_OK, "%s", err.msg);
    for (int c = 0; c < 3; c++)
        cr_assert(same_history(&r1, c, &r3, c), "clone %d depends on the ensemble size", c);
    fol_ensemble_free(&r3);
    fol_ensemble_free(&r1);
    fol_ensemble_free(&r2);
}

Test(ensemble, errors_name_the_lowest_failing_clone)
{
    fol_params p;
    test_params(&p, 5, 0.0);
    p.relax.max_iter = 1; /* every relaxation hits the cap ... */
    p.relax.on_cap = FOL_CAP_ERROR; /* ... and that is an error */
    fol_ensemble r;
    fol_error err = {0};
    int st = fol_ensemble_run(&p, 0, NULL, &r, &err);
    cr_assert_neq(st, FOL_OK);
    cr_assert(strstr(err.msg, "clone 0:") != NULL, "message: %s", err.msg);
    cr_assert_null(r.hist);
    cr_assert_eq(fol_ensemble_run(&p, 3, NULL, &r, &err), FOL_EINPUT);
}

/* Physics of Figs 6-7 on a 3x3x3 block run to doubling.  Tolerances come from the
 * ensemble's own standard errors: two components agree if their mean difference is within
 * 3 standard errors of the per-clone differences (paired, since the components of one
 * clone are correlated).  40 clones keep the suite fast; the statistics are the same
 * whatever the thread count, so the outcome is deterministic for a given code version. */
#define PHYS_CLONES 40

/* Mean and standard error of F_i - c F_j over the clones' final F. */
static void paired(const fol_ensemble *r, int i, int j, double c, double off, double *mean,
                   double *sem)
{
    int n = r->n_clones;
    double s = 0, q = 0;
    for (int k = 0; k < n; k++) {
        const double *F = r->hist[k][r->len[k] - 1].F;
        s += (F[i] - off) - c * (F[j] - off);
    }
    double m = s / n;
    for (int k = 0; k < n; k++) {
        const double *F = r->hist[k][r->len[k] - 1].F;
        double d = (F[i] - off) - c * (F[j] - off) - m;
        q += d * d;
    }
    *mean = m;
    *sem = sqrt(q / (n - 1) / n);
}

static void check_agree(const fol_ensemble *r, int i, int j, const char *what)
{
    double m, se;
    paired(r, i, j, 1.0, 0.0, &m, &se);
    cr_assert(se > 0 && fabs(m) < 3 * se, "%s: mean difference %.4f, standard error %.4f", what,
              m, se);
}

static void check_offdiag(const fol_ensemble_stats *s)
{
    for (int i = 0; i < 6; i++)
        cr_assert(s->offdiag_sem[i] > 0 && fabs(s->offdiag_mean[i]) < 3 * s->offdiag_sem[i],
                  "off-diagonal %d: mean %.3g, sem %.3g", i, s->offdiag_mean[i],
                  s->offdiag_sem[i]);
}

static void run_physics(fol_ensemble *r, double kappa)
{
    fol_params p;
    test_params(&p, PHYS_CLONES, kappa);
    fol_error err = {0};
    cr_assert_eq(fol_ensemble_run(&p, 0, NULL, r, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(fol_ensemble_summarise(r, NULL, &err), FOL_OK, "%s", err.msg);
    const fol_ensemble_stats *s = &r->stats;
    cr_assert_eq(s->n_final, PHYS_CLONES);
    /* Every clone stopped at doubling, with F fitted at its last step. */
    for (int c = 0; c < PHYS_CLONES; c++) {
        const fol_step_record *last = &r->hist[c][r->len[c] - 1];
        cr_assert(last->cells >= 54, "clone %d stopped at %zu cells", c, last->cells);
        cr_assert(isfinite(last->F[0]) && last->fit_cond >= 1.0);
    }
    const double *F = s->final_F_mean;
    cr_assert(F[0] > 1.0 && F[4] > 1.0 && F[8] > 1.0, "the clone grew");
    cr_assert(s->final_detF_mean > 1.3, "doubling: det F %.3f", s->final_detF_mean);
    /* Per-step means run from the identity to the final mean (stopped clones hold). */
    cr_assert(fabs(s->F_mean[0] - 1.0) < 1e-12 && fabs(s->F_mean[1]) < 1e-12);
    cr_assert_eq(s->F_mean[9 * (s->n_steps - 1)], F[0]);
    cr_assert_eq(s->n_running[0], PHYS_CLONES);
    check_offdiag(s);
}

Test(ensemble, isotropic_growth_at_kappa_0)
{
    fol_ensemble r;
    run_physics(&r, 0.0);
    check_agree(&r, 0, 4, "Fxx vs Fyy");
    check_agree(&r, 0, 8, "Fxx vs Fzz");
    check_agree(&r, 4, 8, "Fyy vs Fzz");
    fol_ensemble_free(&r);
}

Test(ensemble, oriented_growth_at_kappa_16)
{
    fol_ensemble r;
    run_physics(&r, 16.0);
    const fol_ensemble_stats *s = &r.stats;
    const double *F = s->final_F_mean;
    /* The criterion, on the ensemble means: F_xx - 1 > 3 (F_yy - 1).  (In this
     * model the ratio at doubling is near 3.3-3.6, so the margin is a few standard
     * errors at best; the growth anisotropy itself is far beyond them.) */
    cr_assert((F[0] - 1.0) > 3.0 * (F[4] - 1.0), "Fxx %.4f Fyy %.4f", F[0], F[4]);
    cr_assert(s->aniso_ratio > 3.0);
    double m, se;
    paired(&r, 0, 4, 1.0, 0.0, &m, &se);
    cr_assert(m > 3 * se, "Fxx - Fyy = %.4f, standard error %.4f", m, se);
    check_agree(&r, 4, 8, "Fyy vs Fzz");
    cr_assert(s->eps_ratio < 1 / 1.5, "eps_yy / eps_xx = %.3f", s->eps_ratio);
    fol_ensemble_free(&r);
}
