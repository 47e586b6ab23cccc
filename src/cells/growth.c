#include "cells/growth.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int fol_growth_streams_init(fol_growth_streams *s, uint64_t seed, int kappa_index,
                            int clone_index, fol_error *err)
{
    int rc = fol_rng_init(&s->sizes, seed, kappa_index, clone_index, FOL_STREAM_SIZES, err);
    if (!rc) rc = fol_rng_init(&s->rates, seed, kappa_index, clone_index, FOL_STREAM_RATES, err);
    if (!rc) rc = fol_rng_init(&s->directions, seed, kappa_index, clone_index, FOL_STREAM_DIRECTIONS, err);
    if (!rc) rc = fol_rng_init(&s->markers, seed, kappa_index, clone_index, FOL_STREAM_MARKERS, err);
    return rc;
}

int fol_growth_check(const fol_cells_params *cp, double r0, fol_error *err)
{
    if (!(r0 > 0.0) || !isfinite(r0))
        return fol_error_set(err, FOL_EINPUT, "cell radius r0 must be finite and > 0, got %g", r0);
    if (cp->initial != FOL_INIT_SINGLE && cp->initial != FOL_INIT_BLOCK)
        return fol_error_set(err, FOL_EINPUT, "unknown initial clone kind %d", cp->initial);
    if (cp->initial == FOL_INIT_BLOCK && (cp->block_n < 1 || cp->block_n > 1000))
        return fol_error_set(err, FOL_EINPUT, "initial block size n must be in [1, 1000], got %d", cp->block_n);
    if (!isfinite(cp->r_mean) || !isfinite(cp->r_std) || !isfinite(cp->r_min))
        return fol_error_set(err, FOL_EINPUT, "growth rate parameters must be finite");
    if (!(cp->r_min > 0.0))
        return fol_error_set(err, FOL_EINPUT, "r_min must be > 0 (cells must grow), got %g", cp->r_min);
    if (cp->r_std < 0.0)
        return fol_error_set(err, FOL_EINPUT, "r_std must be >= 0, got %g", cp->r_std);
    if (!(cp->r_mean > 0.0))
        return fol_error_set(err, FOL_EINPUT, "r_mean must be > 0, got %g", cp->r_mean);
    double mu[3];
    int rc = fol_vmf_normalize_mu(cp->mu, mu, err);
    if (rc)
        return rc;
    if (cp->sampler != FOL_VMF_WOOD && cp->sampler != FOL_VMF_INVERSE)
        return fol_error_set(err, FOL_EINPUT, "unknown vMF sampler %d", cp->sampler);
    if (cp->n_kappa < 1 || cp->n_kappa > FOL_MAX_LIST)
        return fol_error_set(err, FOL_EINPUT, "need 1..%d kappa values, got %d", FOL_MAX_LIST, cp->n_kappa);
    for (int i = 0; i < cp->n_kappa; i++)
        if (!isfinite(cp->kappa[i]) || cp->kappa[i] < 0.0)
            return fol_error_set(err, FOL_EINPUT, "kappa[%d] = %g must be finite and >= 0", i, cp->kappa[i]);
    if (cp->clones < 1)
        return fol_error_set(err, FOL_EINPUT, "clones per kappa must be >= 1, got %d", cp->clones);
    if (cp->stop_cells < 0 || !(cp->stop_factor >= 0.0) || !isfinite(cp->stop_factor) || cp->max_steps < 0)
        return fol_error_set(err, FOL_EINPUT, "stopping rules must be >= 0 (stop_cells %ld, stop_factor %g, max_steps %d)",
                             cp->stop_cells, cp->stop_factor, cp->max_steps);
    return FOL_OK;
}

/* Eqn 2: r ~ N(r_mean, r_std), r := r_min below r_min. */
double fol_growth_draw_rate(const fol_cells_params *cp, fol_rng *rates)
{
    double r = cp->r_mean + cp->r_std * fol_rng_normal(rates);
    return r < cp->r_min ? cp->r_min : r;
}

static int cmp_pair(const void *a, const void *b)
{
    const int64_t *x = a, *y = b;
    return (x[0] > y[0]) - (x[0] < y[0]);
}

/* Sort indices by cell id (ids are unique, so the order is total and deterministic). */
static int sort_by_id(size_t *idx, size_t m, const int64_t *id, fol_error *err)
{
    int64_t (*pairs)[2] = malloc((m ? m : 1) * sizeof *pairs);
    if (!pairs)
        return fol_error_set(err, FOL_ENOMEM, "out of memory sorting %zu cells", m);
    for (size_t q = 0; q < m; q++) {
        pairs[q][0] = id[idx[q]];
        pairs[q][1] = (int64_t)idx[q];
    }
    qsort(pairs, m, sizeof *pairs, cmp_pair);
    for (size_t q = 0; q < m; q++)
        idx[q] = (size_t)pairs[q][1];
    free(pairs);
    return FOL_OK;
}

/* Labels 0..n-1 by id once the clone first has >= 4 cells (Fig. 5). */
static int assign_labels(fol_clone *c, fol_error *err)
{
    if (c->n < 4 || c->label[0] >= 0)
        return FOL_OK;
    size_t *idx = malloc(c->n * sizeof *idx);
    if (!idx)
        return fol_error_set(err, FOL_ENOMEM, "out of memory labelling %zu cells", c->n);
    for (size_t i = 0; i < c->n; i++)
        idx[i] = i;
    int rc = sort_by_id(idx, c->n, c->id, err);
    if (rc) {
        free(idx);
        return rc;
    }
    for (size_t k = 0; k < c->n; k++)
        c->label[idx[k]] = (int32_t)k;
    free(idx);
    return FOL_OK;
}

int fol_growth_initial_clone(fol_clone *c, const fol_cells_params *cp, double r0,
                             fol_growth_streams *st, fol_error *err)
{
    int rc = fol_growth_check(cp, r0, err);
    if (rc)
        return rc;
    int n = cp->initial == FOL_INIT_BLOCK ? cp->block_n : 1;
    size_t total = (size_t)n * n * n;
    rc = fol_clone_reserve(c, total, err);
    if (rc)
        return rc;
    double h = 2.0 * r0, off = 0.5 * (n - 1);
    int32_t m = 0;
    for (int k = 0; k < n; k++)
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) {
                double y[3] = {(i - off) * h, (j - off) * h, (k - off) * h};
                /* eqn 1: g ~ U(g_min = 0, g_max) */
                double g = cp->equal_initial ? 0.0 : FOL_G_MAX * fol_rng_uniform(&st->sizes);
                double r = fol_growth_draw_rate(cp, &st->rates);
                rc = fol_clone_push(c, y, g, r, r0, -1, m, -1, 0, NULL, err);
                if (rc)
                    return rc;
                m++;
            }
    rc = fol_clone_set_marker_reference(c, err);
    if (rc)
        return rc;
    return assign_labels(c, err);
}

void fol_growth_grow(fol_clone *c)
{
    for (size_t i = 0; i < c->n; i++)
        c->g[i] += c->rate[i]; /* eqn 3 */
}

size_t fol_growth_due(const fol_clone *c)
{
    size_t m = 0;
    for (size_t i = 0; i < c->n; i++)
        m += c->g[i] >= FOL_G_MAX;
    return m;
}

int fol_growth_divide(fol_clone *c, const fol_cells_params *cp, double kappa, int step,
                      fol_growth_streams *st, int *divisions, fol_error *err)
{
    if (divisions)
        *divisions = 0;
    double mu[3];
    int rc = fol_vmf_normalize_mu(cp->mu, mu, err);
    if (rc)
        return rc;
    if (!isfinite(kappa) || kappa < 0.0)
        return fol_error_set(err, FOL_EINPUT, "kappa = %g must be finite and >= 0", kappa);
    size_t m = fol_growth_due(c);
    if (m == 0)
        return FOL_OK;
    if (c->n + m > (size_t)INT32_MAX)
        return fol_error_set(err, FOL_EINPUT, "clone would exceed %d cells", INT32_MAX);
    rc = fol_clone_reserve(c, c->n + m, err);
    if (rc)
        return rc;
    size_t *idx = malloc(m * sizeof *idx);
    if (!idx)
        return fol_error_set(err, FOL_ENOMEM, "out of memory for %zu divisions", m);
    size_t k = 0;
    for (size_t i = 0; i < c->n; i++)
        if (c->g[i] >= FOL_G_MAX)
            idx[k++] = i;
    rc = sort_by_id(idx, m, c->id, err);
    if (rc) {
        free(idx);
        return rc;
    }
    for (size_t q = 0; q < m; q++) {
        size_t i = idx[q];
        double x[3];
        fol_vmf_sample(&st->directions, mu, kappa, cp->sampler, x); /* eqn 5 */
        double y[3], r = c->radius[i];
        memcpy(y, c->pos + 3 * i, sizeof y);
        int64_t pid = c->id[i];
        int32_t label = c->label[i], mk = c->marker[i];
        int32_t mk_a = -1, mk_b = -1;
        if (mk >= 0) {
            if (fol_rng_u32(&st->markers) & 1u)
                mk_b = mk;
            else
                mk_a = mk;
        }
        double rate_a = fol_growth_draw_rate(cp, &st->rates);
        double rate_b = fol_growth_draw_rate(cp, &st->rates);
        /* Daughter A replaces the parent in place. */
        for (int d = 0; d < 3; d++)
            c->pos[3 * i + d] = y[d] + r * x[d];
        c->g[i] = 0.0;
        c->rate[i] = rate_a;
        c->marker[i] = mk_a;
        c->id[i] = c->next_id++;
        c->parent[i] = pid;
        c->birth[i] = step;
        double yb[3] = {y[0] - r * x[0], y[1] - r * x[1], y[2] - r * x[2]};
        rc = fol_clone_push(c, yb, 0.0, rate_b, r, label, mk_b, pid, step, NULL, err);
        if (rc) {
            free(idx);
            return rc;
        }
    }
    free(idx);
    if (divisions)
        *divisions = (int)m;
    return assign_labels(c, err);
}

double fol_dcn(size_t cn_prev, size_t cn)
{
    return log2((double)cn) - log2((double)cn_prev); /* eqn 4 */
}

int fol_dcn_window(const fol_cells_params *cp)
{
    double w = cp->r_mean > 0.0 ? round(FOL_G_MAX / cp->r_mean) : 1.0;
    if (!(w >= 1.0))
        return 1;
    return w > 1e9 ? 1000000000 : (int)w;
}

int fol_dcn_moving_max(const double *dcn, size_t n, int window, double *out, fol_error *err)
{
    if (window < 1)
        return fol_error_set(err, FOL_EINPUT, "moving-max window must be >= 1, got %d", window);
    if (n == 0)
        return FOL_OK;
    /* Monotone deque of indices with decreasing values: O(n). */
    size_t *dq = malloc(n * sizeof *dq);
    if (!dq)
        return fol_error_set(err, FOL_ENOMEM, "out of memory for a moving max of %zu values", n);
    size_t head = 0, tail = 0;
    for (size_t k = 0; k < n; k++) {
        while (tail > head && dcn[dq[tail - 1]] <= dcn[k])
            tail--;
        dq[tail++] = k;
        if (dq[head] + (size_t)window <= k)
            head++;
        out[k] = dcn[dq[head]];
    }
    free(dq);
    return FOL_OK;
}
