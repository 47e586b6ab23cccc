/* Tests of the growth module (eqns 1-5), without mechanics: distributions of initial
 * sizes, rates and division directions; conservation of volume, markers and labels in
 * division; independence from memory order; synchrony measure Delta CN (eqn 4). */
#include <criterion/criterion.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "folia/scene.h"
#include "cells/growth.h"
#include "folia/params.h"

#include "testutil.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* The scene defaults (paper, Table 1) with the cells stage only. */
static void paper_defaults(fol_params *p)
{
    fol_params_defaults(p);
    p->stages = FOL_STAGE_CELLS;
}

static double cdf_g(double g, const void *ctx) { (void)ctx; return g / FOL_G_MAX; }
static double cdf_t(double t, const void *ctx) { return fol_vmf_cdf_t(*(const double *)ctx, t); }

/* Normal(m, s) conditioned on > lo. */
struct trunc { double m, s, lo; };
static double phi_cdf(double z) { return 0.5 * erfc(-z / sqrt(2.0)); }
static double cdf_trunc(double r, const void *ctx)
{
    const struct trunc *t = ctx;
    double a = phi_cdf((t->lo - t->m) / t->s);
    return (phi_cdf((r - t->m) / t->s) - a) / (1.0 - a);
}

static void streams(fol_growth_streams *st, const fol_params *p, int clone)
{
    cr_assert_eq(fol_growth_streams_init(st, p->seed, 0, clone, NULL), FOL_OK);
}

Test(growth, initial_block_sizes_markers_lattice)
{
    fol_params p;
    paper_defaults(&p);
    p.cells.initial = FOL_INIT_BLOCK;
    p.cells.block_n = 20;
    fol_growth_streams st;
    streams(&st, &p, 0);
    fol_clone c;
    fol_clone_init(&c, 0, NULL);
    cr_assert_eq(fol_growth_initial_clone(&c, &p.cells, p.mech.r0, &st, NULL), FOL_OK);
    cr_assert_eq(c.n, 8000);
    cr_assert_eq(c.n_markers, 8000);
    double *g = malloc(c.n * sizeof *g);
    double cx[3] = {0, 0, 0};
    for (size_t i = 0; i < c.n; i++) {
        cr_assert(c.g[i] >= 0.0 && c.g[i] < FOL_G_MAX);
        cr_assert_eq(c.marker[i], (int32_t)i);
        cr_assert_eq(c.label[i], (int32_t)i);
        cr_assert_eq(c.parent[i], -1);
        cr_assert_eq(c.birth[i], 0);
        cr_assert_eq(c.radius[i], p.mech.r0);
        cr_assert(c.rate[i] >= p.cells.r_min);
        for (int d = 0; d < 3; d++) {
            cx[d] += c.pos[3 * i + d];
            /* lattice: coordinates are odd multiples of r0 (n even) */
            double q = c.pos[3 * i + d] / p.mech.r0;
            cr_assert(fabs(q - round(q)) < 1e-9 && ((long)round(q) & 1));
            cr_assert_eq(c.marker_ref[3 * i + d], c.pos[3 * i + d]);
        }
        g[i] = c.g[i];
    }
    for (int d = 0; d < 3; d++)
        cr_assert(fabs(cx[d]) < 1e-12);
    cr_assert_gt(ks_pvalue(g, c.n, cdf_g, NULL), 1e-3); /* eqn 1 */
    /* nearest-neighbour spacing 2 r0 along x */
    cr_assert(fabs(c.pos[3] - c.pos[0] - 2.0 * p.mech.r0) < 1e-15);
    free(g);
    fol_clone_free(&c);

    p.cells.equal_initial = 1;
    p.cells.block_n = 3;
    streams(&st, &p, 0);
    fol_clone_init(&c, 0, NULL);
    cr_assert_eq(fol_growth_initial_clone(&c, &p.cells, p.mech.r0, &st, NULL), FOL_OK);
    cr_assert_eq(c.n, 27);
    for (size_t i = 0; i < c.n; i++)
        cr_assert_eq(c.g[i], 0.0);
    fol_clone_free(&c);
}

Test(growth, rates_clamped_normal)
{
    fol_params p;
    paper_defaults(&p);
    fol_rng r;
    fol_rng_init(&r, 4, 0, 0, FOL_STREAM_RATES, NULL);
    enum { N = 40000 };
    double *v = malloc(N * sizeof *v);
    size_t m = 0, atom = 0;
    for (int i = 0; i < N; i++) {
        double x = fol_growth_draw_rate(&p.cells, &r);
        cr_assert(x >= p.cells.r_min);
        if (x == p.cells.r_min)
            atom++;
        else
            v[m++] = x;
    }
    double pa = phi_cdf((p.cells.r_min - p.cells.r_mean) / p.cells.r_std);
    double se = sqrt(pa * (1 - pa) / N);
    cr_assert(fabs((double)atom / N - pa) < 5 * se, "atom %g vs %g", (double)atom / N, pa);
    struct trunc t = {p.cells.r_mean, p.cells.r_std, p.cells.r_min};
    cr_assert_gt(ks_pvalue(v, m, cdf_trunc, &t), 1e-3);
    free(v);
}

Test(growth, division_conserves_volume_and_marker)
{
    fol_params p;
    paper_defaults(&p);
    double r0 = p.mech.r0;
    for (int clone = 0; clone < 50; clone++) {
        fol_growth_streams st;
        streams(&st, &p, clone);
        fol_clone c;
        fol_clone_init(&c, 0, NULL);
        cr_assert_eq(fol_growth_initial_clone(&c, &p.cells, r0, &st, NULL), FOL_OK);
        double y0[3] = {1e-6, -2e-6, 3e-6};
        memcpy(c.pos, y0, sizeof y0);
        c.g[0] = FOL_G_MAX;
        double v_parent = pow((1.0 + c.g[0]) * c.radius[0], 3);
        int nd = -1;
        cr_assert_eq(fol_growth_divide(&c, &p.cells, 2.0, 7, &st, &nd, NULL), FOL_OK);
        cr_assert_eq(nd, 1);
        cr_assert_eq(c.n, 2);
        double v_d = 0.0;
        int markers = 0;
        for (int i = 0; i < 2; i++) {
            v_d += pow((1.0 + c.g[i]) * c.radius[i], 3);
            cr_assert_eq(c.g[i], 0.0);
            cr_assert_eq(c.parent[i], 0);
            cr_assert_eq(c.birth[i], 7);
            cr_assert_eq(c.label[i], -1); /* fewer than four cells: not yet labelled */
            cr_assert(c.id[i] >= 1);
            cr_assert(c.rate[i] >= p.cells.r_min);
            if (c.marker[i] >= 0) {
                cr_assert_eq(c.marker[i], 0);
                markers++;
            }
        }
        cr_assert(c.id[0] != c.id[1]);
        cr_assert(fabs(v_d - v_parent) <= 1e-14 * v_parent, "volume %g vs %g", v_d, v_parent);
        cr_assert_eq(markers, 1);
        /* daughters at y +- r0 x, |x| = 1 */
        double dd = 0.0;
        for (int d = 0; d < 3; d++) {
            cr_assert(fabs(0.5 * (c.pos[d] + c.pos[3 + d]) - y0[d]) < 1e-20);
            dd += (c.pos[d] - c.pos[3 + d]) * (c.pos[d] - c.pos[3 + d]);
        }
        cr_assert(fabs(sqrt(dd) - 2.0 * r0) < 1e-15);
        fol_clone_free(&c);
    }
}

Test(growth, division_directions_are_vmf_and_marker_fair)
{
    fol_params p;
    paper_defaults(&p);
    p.cells.initial = FOL_INIT_BLOCK;
    p.cells.block_n = 16;
    double kappa = 16.0;
    const double mu_in[3] = {0.2, 0.9, -0.4};
    memcpy(p.cells.mu, mu_in, sizeof mu_in);
    double mu[3];
    fol_vmf_normalize_mu(mu_in, mu, NULL);
    fol_growth_streams st;
    streams(&st, &p, 3);
    fol_clone c;
    fol_clone_init(&c, 0, NULL);
    cr_assert_eq(fol_growth_initial_clone(&c, &p.cells, p.mech.r0, &st, NULL), FOL_OK);
    size_t n0 = c.n;
    double *before = malloc(3 * n0 * sizeof *before);
    memcpy(before, c.pos, 3 * n0 * sizeof *before);
    for (size_t i = 0; i < n0; i++)
        c.g[i] = FOL_G_MAX + 0.001;
    int nd;
    cr_assert_eq(fol_growth_divide(&c, &p.cells, kappa, 1, &st, &nd, NULL), FOL_OK);
    cr_assert_eq((size_t)nd, n0);
    double *t = malloc(n0 * sizeof *t);
    size_t kept_a = 0;
    for (size_t q = 0; q < n0; q++) {
        /* block ids are creation order = index order, so B of cell q is n0 + q */
        size_t b = n0 + q;
        cr_assert_eq(c.parent[b], (int64_t)q);
        cr_assert_eq(c.parent[q], (int64_t)q);
        double x[3], dd = 0.0;
        for (int d = 0; d < 3; d++) {
            x[d] = (c.pos[3 * q + d] - c.pos[3 * b + d]) / (2.0 * p.mech.r0);
            dd += (x[d] - mu[d]) * (x[d] - mu[d]);
        }
        t[q] = 0.5 * dd;
        cr_assert((c.marker[q] >= 0) != (c.marker[b] >= 0));
        kept_a += c.marker[q] >= 0;
        cr_assert_eq(c.label[q], c.label[b]);
        cr_assert_eq(c.label[q], (int32_t)q);
    }
    cr_assert_gt(ks_pvalue(t, n0, cdf_t, &kappa), 1e-3);
    double frac = (double)kept_a / (double)n0;
    cr_assert(fabs(frac - 0.5) < 5 * sqrt(0.25 / n0), "marker to daughter A: %g", frac);
    free(t);
    free(before);
    fol_clone_free(&c);
}

/* Compare cells of two clones matched by id. */
static void assert_same_by_id(const fol_clone *a, const fol_clone *b)
{
    cr_assert_eq(a->n, b->n);
    cr_assert_eq(a->next_id, b->next_id);
    int64_t *where = malloc((size_t)a->next_id * sizeof *where);
    for (size_t i = 0; i < b->n; i++)
        where[b->id[i]] = (int64_t)i;
    for (size_t i = 0; i < a->n; i++) {
        size_t j = (size_t)where[a->id[i]];
        cr_assert_eq(b->id[j], a->id[i]);
        cr_assert(memcmp(a->pos + 3 * i, b->pos + 3 * j, 3 * sizeof(double)) == 0);
        cr_assert(memcmp(&a->g[i], &b->g[j], sizeof(double)) == 0);
        cr_assert(memcmp(&a->rate[i], &b->rate[j], sizeof(double)) == 0);
        cr_assert_eq(a->marker[i], b->marker[j]);
        cr_assert_eq(a->label[i], b->label[j]);
        cr_assert_eq(a->parent[i], b->parent[j]);
        cr_assert_eq(a->birth[i], b->birth[j]);
    }
    free(where);
}

Test(growth, division_independent_of_memory_order)
{
    fol_params p;
    paper_defaults(&p);
    p.cells.initial = FOL_INIT_BLOCK;
    p.cells.block_n = 5;
    fol_growth_streams sa, sb;
    streams(&sa, &p, 0);
    fol_clone a, b;
    fol_clone_init(&a, 0, NULL);
    cr_assert_eq(fol_growth_initial_clone(&a, &p.cells, p.mech.r0, &sa, NULL), FOL_OK);
    for (int step = 1; step <= 20; step++) {
        fol_growth_grow(&a);
        cr_assert_eq(fol_growth_divide(&a, &p.cells, 2.0, step, &sa, NULL, NULL), FOL_OK);
    }
    fol_clone_copy(&b, &a, NULL);
    sb = sa;
    /* reverse-and-rotate permutation of b */
    size_t *perm = malloc(b.n * sizeof *perm);
    for (size_t i = 0; i < b.n; i++)
        perm[i] = (b.n - 1 - i + 7) % b.n;
    cr_assert_eq(fol_clone_permute(&b, perm, NULL, NULL), FOL_OK);
    for (int step = 21; step <= 60; step++) {
        fol_growth_grow(&a);
        fol_growth_grow(&b);
        int da, db;
        cr_assert_eq(fol_growth_divide(&a, &p.cells, 2.0, step, &sa, &da, NULL), FOL_OK);
        cr_assert_eq(fol_growth_divide(&b, &p.cells, 2.0, step, &sb, &db, NULL), FOL_OK);
        cr_assert_eq(da, db);
    }
    cr_assert_gt(a.n, 125);
    assert_same_by_id(&a, &b);
    free(perm);
    fol_clone_free(&a);
    fol_clone_free(&b);
}

Test(growth, lineage_markers_labels_from_one_cell)
{
    fol_params p;
    paper_defaults(&p);
    fol_growth_streams st;
    streams(&st, &p, 5);
    fol_clone c;
    fol_clone_init(&c, 0, NULL);
    cr_assert_eq(fol_growth_initial_clone(&c, &p.cells, p.mech.r0, &st, NULL), FOL_OK);
    int32_t *label_of = calloc(1 << 16, sizeof *label_of);
    int labelled_at = -1;
    size_t n_labels = 0;
    for (int step = 1; c.n < 300; step++) {
        cr_assert_lt(step, 5000);
        for (size_t i = 0; i < c.n; i++)
            label_of[c.id[i]] = c.label[i];
        fol_growth_grow(&c);
        int nd;
        cr_assert_eq(fol_growth_divide(&c, &p.cells, 2.0, step, &st, &nd, NULL), FOL_OK);
        size_t nm = 0;
        for (size_t i = 0; i < c.n; i++) {
            if (c.marker[i] >= 0) {
                cr_assert_eq(c.marker[i], 0);
                nm++;
            }
            if (c.birth[i] == step && labelled_at >= 0)
                cr_assert_eq(c.label[i], label_of[c.parent[i]], "daughter inherits label");
        }
        cr_assert_eq(nm, 1, "one fiducial marker, step %d", step);
        if (labelled_at < 0 && c.n >= 4) {
            labelled_at = step;
            n_labels = c.n;
            cr_assert(n_labels >= 4 && n_labels <= 6);
        }
        for (size_t i = 0; i < c.n; i++) {
            if (labelled_at < 0)
                cr_assert_eq(c.label[i], -1);
            else
                cr_assert(c.label[i] >= 0 && (size_t)c.label[i] < n_labels);
        }
    }
    free(label_of);
    fol_clone_free(&c);
}

/* Grow without mechanics, recording Delta CN per step (record 0 = step 0, dcn 0). */
static size_t run_counts(const fol_params *p, size_t target, double *dcn, size_t cap)
{
    fol_growth_streams st;
    streams(&st, p, 0);
    fol_clone c;
    fol_clone_init(&c, 0, NULL);
    cr_assert_eq(fol_growth_initial_clone(&c, &p->cells, p->mech.r0, &st, NULL), FOL_OK);
    size_t k = 0;
    dcn[k++] = 0.0;
    while (c.n < target && k < cap) {
        size_t prev = c.n;
        fol_growth_grow(&c);
        cr_assert_eq(fol_growth_divide(&c, &p->cells, 2.0, (int)k, &st, NULL, NULL), FOL_OK);
        dcn[k++] = fol_dcn(prev, c.n);
    }
    fol_clone_free(&c);
    return k;
}

Test(growth, synchrony_moving_max_dcn)
{
    fol_params p;
    paper_defaults(&p);
    int w = fol_dcn_window(&p.cells);
    cr_assert_eq(w, 26);
    enum { CAP = 4000 };
    double *dcn = malloc(CAP * sizeof *dcn), *mm = malloc(CAP * sizeof *mm);

    /* Perfect synchrony: every cell divides in the same step once per cycle. */
    p.cells.r_std = 0.0;
    p.cells.equal_initial = 1;
    size_t n = run_counts(&p, 256, dcn, CAP);
    cr_assert_eq(fol_dcn_moving_max(dcn, n, w, mm, NULL), FOL_OK);
    size_t first = 0;
    while (first < n && dcn[first] == 0.0)
        first++;
    cr_assert_eq(first, 26, "first division at step %zu", first);
    for (size_t k = 0; k < n; k++) {
        cr_assert(dcn[k] == 0.0 || dcn[k] == 1.0);
        if (k >= first)
            cr_assert_eq(mm[k], 1.0, "moving max at step %zu = %g", k, mm[k]);
    }

    /* Paper defaults (asynchronous, Fig. 3): the moving max falls below 1 and stays. */
    paper_defaults(&p);
    n = run_counts(&p, 200, dcn, CAP);
    cr_assert_eq(fol_dcn_moving_max(dcn, n, w, mm, NULL), FOL_OK);
    cr_assert_eq(mm[n - 1] < 0.5, 1, "final moving max %g", mm[n - 1]);
    for (size_t k = n - w; k < n; k++)
        cr_assert_lt(mm[k], 1.0);
    free(dcn);
    free(mm);
}

Test(growth, moving_max_brute_force)
{
    fol_rng r;
    fol_rng_init(&r, 8, 0, 0, 0, NULL);
    double v[300], out[300];
    for (int i = 0; i < 300; i++)
        v[i] = (i % 17 == 0) ? 0.5 : fol_rng_uniform(&r) * (i % 5);
    for (int w = 1; w < 40; w += 3) {
        cr_assert_eq(fol_dcn_moving_max(v, 300, w, out, NULL), FOL_OK);
        for (int k = 0; k < 300; k++) {
            double m = -INFINITY;
            for (int j = k - w + 1 < 0 ? 0 : k - w + 1; j <= k; j++)
                m = fmax(m, v[j]);
            cr_assert_eq(out[k], m);
        }
    }
    fol_error e;
    cr_assert_eq(fol_dcn_moving_max(v, 300, 0, out, &e), FOL_EINPUT);
    cr_assert_eq(fol_dcn(4, 8), 1.0);
    cr_assert_eq(fol_dcn(5, 5), 0.0);
    cr_assert(fabs(FOL_G_MAX - (cbrt(2.0) - 1.0)) < 1e-16);
    cr_assert(fabs(pow(1.0 + FOL_G_MAX, 3) - 2.0) < 1e-15);
}

Test(growth, rejects_bad_parameters)
{
    fol_params p;
    fol_error e;
    paper_defaults(&p);
    cr_assert_eq(fol_growth_check(&p.cells, p.mech.r0, &e), FOL_OK);
    cr_assert_eq(fol_growth_check(&p.cells, 0.0, &e), FOL_EINPUT);
    p.cells.r_min = 0.0;
    cr_assert_eq(fol_growth_check(&p.cells, p.mech.r0, &e), FOL_EINPUT);
    paper_defaults(&p);
    p.cells.mu[0] = 0.0;
    cr_assert_eq(fol_growth_check(&p.cells, p.mech.r0, &e), FOL_EINPUT);
    paper_defaults(&p);
    p.cells.kappa[0] = -1.0;
    cr_assert_eq(fol_growth_check(&p.cells, p.mech.r0, &e), FOL_EINPUT);
    paper_defaults(&p);
    p.cells.initial = FOL_INIT_BLOCK;
    p.cells.block_n = 0;
    cr_assert_eq(fol_growth_check(&p.cells, p.mech.r0, &e), FOL_EINPUT);
    cr_assert(strlen(e.msg) > 0);
}
