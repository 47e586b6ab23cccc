/* ensemble: clone ensembles on OpenMP threads and their F statistics (section 3.1). */
#include "folia/ensemble.h"

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <omp.h>

#include "core/linalg.h"

#include "cells/step_record.h"

static int rec_has_F(const fol_step_record *r)
{
    for (int i = 0; i < 9; i++)
        if (!isfinite(r->F[i]))
            return 0;
    return 1;
}

static double rec_detF(const fol_step_record *r)
{
    return isfinite(r->detF) ? r->detF : fol_det3(r->F);
}

/* The clone's last record with a finite F, or NULL. */
static const fol_step_record *final_record(const fol_step_record *h, size_t len)
{
    for (size_t k = len; k-- > 0;)
        if (rec_has_F(&h[k]))
            return &h[k];
    return NULL;
}

/* Two-pass mean and sample standard deviation of v[0..n-1] (in the given order). */
static void mean_std(const double *v, int n, double *mean, double *std, double *sem)
{
    double s = 0.0;
    for (int i = 0; i < n; i++)
        s += v[i];
    double mu = n > 0 ? s / n : NAN;
    double q = 0.0;
    for (int i = 0; i < n; i++)
        q += (v[i] - mu) * (v[i] - mu);
    double sd = n > 1 ? sqrt(q / (n - 1)) : NAN;
    *mean = mu;
    if (std)
        *std = sd;
    if (sem)
        *sem = n > 1 ? sd / sqrt((double)n) : NAN;
}

void fol_ensemble_stats_free(fol_ensemble_stats *st)
{
    if (!st)
        return;
    free(st->F_mean);
    free(st->F_std);
    free(st->detF_mean);
    free(st->detF_std);
    free(st->n_running);
    free(st->n_valid);
    memset(st, 0, sizeof *st);
}

/* Rows k of the per-step arrays, in clone order; v (10 n_clones scratch) is laid out
 * component-major so each mean_std sees the clones of one component contiguously. */
static void step_rows(int n_clones, const fol_step_record *const *hist, const size_t *len,
                      const fol_step_record **fin, double *v, fol_ensemble_stats *st)
{
    for (size_t k = 0; k < st->n_steps; k++) {
        int n = 0, running = 0;
        for (int c = 0; c < n_clones; c++) {
            const fol_step_record *r;
            if (k < len[c]) {
                running++;
                r = &hist[c][k];
            } else {
                r = fin[c]; /* stopped clones hold their final value */
            }
            if (!r || !rec_has_F(r))
                continue;
            for (int i = 0; i < 9; i++)
                v[(size_t)i * n_clones + n] = r->F[i];
            v[(size_t)9 * n_clones + n] = rec_detF(r);
            n++;
        }
        st->n_running[k] = running;
        st->n_valid[k] = n;
        for (int i = 0; i < 9; i++)
            mean_std(v + (size_t)i * n_clones, n, &st->F_mean[9 * k + i], &st->F_std[9 * k + i],
                     NULL);
        mean_std(v + (size_t)9 * n_clones, n, &st->detF_mean[k], &st->detF_std[k], NULL);
    }
}

/* The final values and the ratios of their means (folia/ensemble.h). */
static void final_values(int n_clones, const fol_step_record *const *hist, const size_t *len,
                         const fol_step_record **fin, double *v, fol_ensemble_stats *st)
{
    int n = 0;
    double cells = 0.0, steps = 0.0;
    for (int c = 0; c < n_clones; c++) {
        const fol_step_record *last = &hist[c][len[c] - 1];
        cells += (double)last->cells;
        steps += (double)last->step;
        if (!fin[c])
            continue;
        for (int i = 0; i < 9; i++)
            v[(size_t)i * n_clones + n] = fin[c]->F[i];
        v[(size_t)9 * n_clones + n] = rec_detF(fin[c]);
        n++;
    }
    st->final_cells_mean = cells / n_clones;
    st->final_step_mean = steps / n_clones;
    st->n_final = n;
    for (int i = 0; i < 9; i++)
        mean_std(v + (size_t)i * n_clones, n, &st->final_F_mean[i], &st->final_F_std[i],
                 &st->final_F_sem[i]);
    mean_std(v + (size_t)9 * n_clones, n, &st->final_detF_mean, &st->final_detF_std,
             &st->final_detF_sem);
    static const int off[6] = {1, 2, 3, 5, 6, 7}; /* xy, xz, yx, yz, zx, zy */
    for (int i = 0; i < 6; i++) {
        st->offdiag_mean[i] = st->final_F_mean[off[i]];
        st->offdiag_sem[i] = st->final_F_sem[off[i]];
    }
    const double *Fm = st->final_F_mean;
    st->aniso_ratio = (Fm[0] - 1.0) / (Fm[4] - 1.0);
    st->aniso_ratio_xz = (Fm[0] - 1.0) / (Fm[8] - 1.0);
    for (int i = 0; i < 3; i++)
        st->eps[i] = 1.0 - 1.0 / Fm[4 * i];
    st->eps_ratio = st->eps[1] / st->eps[0];
    st->eps_ratio_z = st->eps[2] / st->eps[0];
}

/* The statistics of the clones with keep[c] != 0, in clone order. */
static int stats_of_kept(int n_clones, const fol_step_record *const *hist, const size_t *len,
                         const uint8_t *keep, fol_ensemble_stats *st, fol_error *err)
{
    const fol_step_record **kh = malloc((size_t)n_clones * sizeof *kh);
    size_t *kl = malloc((size_t)n_clones * sizeof *kl);
    if (!kh || !kl) {
        free(kh);
        free(kl);
        return fol_error_set(err, FOL_ENOMEM, "ensemble statistics: no memory for %d clones", n_clones);
    }
    int nk = 0;
    for (int c = 0; c < n_clones; c++)
        if (keep[c]) {
            kh[nk] = hist[c];
            kl[nk++] = len[c];
        }
    int rc = fol_ensemble_compute_stats(nk, kh, kl, NULL, st, err);
    free(kh);
    free(kl);
    st->n_excluded = n_clones - nk;
    return rc;
}

int fol_ensemble_compute_stats(int n_clones, const fol_step_record *const *hist,
                               const size_t *len, const uint8_t *keep, fol_ensemble_stats *st,
                               fol_error *err)
{
    if (keep && n_clones > 0)
        return stats_of_kept(n_clones, hist, len, keep, st, err);
    memset(st, 0, sizeof *st);
    if (n_clones < 1)
        return fol_error_set(err, FOL_EINPUT, "ensemble statistics: no clones (%d)", n_clones);
    size_t ns = 0;
    for (int c = 0; c < n_clones; c++) {
        if (len[c] == 0 || !hist[c])
            return fol_error_set(err, FOL_EINPUT, "ensemble statistics: clone %d has no history",
                                 c);
        if (len[c] > ns)
            ns = len[c];
    }
    st->n_clones = n_clones;
    st->n_steps = ns;
    st->F_mean = malloc(9 * ns * sizeof(double));
    st->F_std = malloc(9 * ns * sizeof(double));
    st->detF_mean = malloc(ns * sizeof(double));
    st->detF_std = malloc(ns * sizeof(double));
    st->n_running = malloc(ns * sizeof(int));
    st->n_valid = malloc(ns * sizeof(int));
    const fol_step_record **fin = malloc((size_t)n_clones * sizeof *fin);
    double *v = malloc(10 * (size_t)n_clones * sizeof *v); /* 9 components + det, per clone */
    if (!st->F_mean || !st->F_std || !st->detF_mean || !st->detF_std || !st->n_running ||
        !st->n_valid || !fin || !v) {
        free(fin);
        free(v);
        fol_ensemble_stats_free(st);
        return fol_error_set(err, FOL_ENOMEM, "ensemble statistics: no memory for %zu steps",
                             ns);
    }
    for (int c = 0; c < n_clones; c++)
        fin[c] = final_record(hist[c], len[c]);
    step_rows(n_clones, hist, len, fin, v, st);
    final_values(n_clones, hist, len, fin, v, st);
    free(fin);
    free(v);
    return FOL_OK;
}

void fol_ensemble_free(fol_ensemble *res)
{
    if (!res)
        return;
    if (res->hist)
        for (int c = 0; c < res->n_clones; c++)
            free(res->hist[c]);
    free(res->hist);
    free(res->len);
    fol_ensemble_stats_free(&res->stats);
    memset(res, 0, sizeof *res);
}

/* One clone from creation to its stopping rule.  *first_bad is the lowest failing clone
 * index so far: a clone of higher index gives up (its result would be discarded anyway),
 * while every clone below it runs on, so the lowest failing index is found whatever the
 * schedule. */
static int run_clone(const fol_params *p, int kappa_index, int ci, const fol_ensemble_hooks *hooks,
                     const int *first_bad, fol_step_record **hist, size_t *hlen, int *skipped,
                     fol_error *err)
{
    fol_sim *sim = NULL;
    int st = fol_sim_create(&sim, p, kappa_index, ci, err);
    if (st)
        return st;
    while (!fol_sim_finished(sim)) {
        int fb;
#pragma omp atomic read
        fb = *first_bad;
        if (ci > fb) {
            *skipped = 1;
            fol_sim_destroy(sim);
            return FOL_OK;
        }
        if (hooks && hooks->poll && omp_get_thread_num() == 0) {
#pragma omp critical(fol_ensemble_hook)
            hooks->poll(hooks->ctx);
        }
        if (hooks && hooks->stop && *hooks->stop) {
            st = fol_error_set(err, FOL_EINTERRUPT, "interrupted at step %zu",
                               fol_sim_history_len(sim) - 1);
            fol_sim_destroy(sim);
            return st;
        }
        if ((st = fol_sim_step(sim, NULL, err))) {
            fol_sim_destroy(sim);
            return st;
        }
    }
    *hlen = fol_sim_history_len(sim);
    if ((st = fol_step_records_dup(fol_sim_history(sim), *hlen, hist, err))) {
        fol_sim_destroy(sim);
        return st;
    }
    if (hooks && hooks->on_clone_done) {
#pragma omp critical(fol_ensemble_hook)
        hooks->on_clone_done(hooks->ctx, ci, sim);
    }
    fol_sim_destroy(sim);
    return FOL_OK;
}

/* Thread 0, done with the loop, keeps calling hooks->poll until every thread is (without
 * a poll hook the implicit barrier waits).  5 ms between polls: a message from another
 * rank waits no longer, and an idle thread costs nothing measurable. */
static void wait_polling(const fol_ensemble_hooks *hooks, int *finished)
{
    if (!hooks || !hooks->poll || omp_get_thread_num() != 0)
        return;
    for (;;) {
        int f;
#pragma omp atomic read
        f = *finished;
        if (f >= omp_get_num_threads())
            return;
#pragma omp critical(fol_ensemble_hook)
        hooks->poll(hooks->ctx);
        nanosleep(&(struct timespec){0, 5000000}, NULL);
    }
}

int fol_ensemble_run(const fol_params *p, int kappa_index, const fol_ensemble_hooks *hooks,
                     fol_ensemble *res, fol_error *err)
{
    memset(res, 0, sizeof *res);
    if (kappa_index < 0 || kappa_index >= p->cells.n_kappa)
        return fol_error_set(err, FOL_EINPUT, "ensemble: kappa index %d outside 0..%d",
                             kappa_index, p->cells.n_kappa - 1);
    int n = p->cells.clones;
    if (n < 1)
        return fol_error_set(err, FOL_EINPUT, "ensemble: clones = %d, need at least 1", n);
    double kappa = p->cells.kappa[kappa_index];
    res->kappa_index = kappa_index;
    res->kappa = kappa;
    res->n_clones = n;
    fol_step_record **hist = res->hist = calloc((size_t)n, sizeof *hist);
    size_t *len = res->len = calloc((size_t)n, sizeof *len);
    int *status = calloc((size_t)n, sizeof *status);
    fol_error *errs = malloc((size_t)n * sizeof *errs);
    int first_bad = INT_MAX, done = 0;
    int st = hist && len && status && errs ? FOL_OK
                                           : fol_error_set(err, FOL_ENOMEM, "ensemble: no memory for %d clones", n);
    const fol_step_record *const *have = hooks ? hooks->have : NULL;
    for (int ci = 0; !st && have && ci < n; ci++) /* clones finished before a checkpoint */
        if (have[ci]) {
            len[ci] = hooks->have_len[ci];
            st = fol_step_records_dup(have[ci], len[ci], &hist[ci], err);
            done++;
        }
    if (st) {
        free(status);
        free(errs);
        fol_ensemble_free(res);
        return st;
    }

    /* Clones are independent values; their results land in per-clone slots and are
     * reduced in clone order afterwards, so completion order never matters. */
    const uint8_t *mine = hooks ? hooks->mine : NULL;
    int finished = 0; /* threads through the loop */
#pragma omp parallel
    {
#pragma omp for schedule(dynamic, 1) nowait
        for (int ci = 0; ci < n; ci++) {
            int fb;
#pragma omp atomic read
            fb = first_bad;
            if (ci > fb || hist[ci] || (mine && !mine[ci]))
                continue;
            fol_error_clear(&errs[ci]);
            int skipped = 0;
            int rc = run_clone(p, kappa_index, ci, hooks, &first_bad, &hist[ci], &len[ci], &skipped, &errs[ci]);
            status[ci] = rc;
            if (rc) {
#pragma omp critical(fol_ensemble_error)
                if (ci < first_bad) {
#pragma omp atomic write
                    first_bad = ci;
                }
            } else if (!skipped && hooks && hooks->on_progress) {
#pragma omp critical(fol_ensemble_hook)
                hooks->on_progress(hooks->ctx, ++done, n);
            }
        }
#pragma omp atomic update
        finished++;
        wait_polling(hooks, &finished);
    }

    if (first_bad != INT_MAX) {
        st = status[first_bad];
        fol_error_set(err, st, "ensemble kappa = %g, clone %d: %s", kappa, first_bad,
                      errs[first_bad].msg);
    }
    free(status);
    free(errs);
    if (st)
        fol_ensemble_free(res);
    return st;
}

int fol_ensemble_summarise(fol_ensemble *res, const uint8_t *keep, fol_error *err)
{
    fol_ensemble_stats_free(&res->stats);
    return fol_ensemble_compute_stats(res->n_clones, (const fol_step_record *const *)res->hist, res->len, keep,
                                      &res->stats, err);
}
