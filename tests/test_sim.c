/* Tests of one clone run (sim.h): history bookkeeping, stopping rules, the fit stage,
 * bitwise independence from the thread count, checkpoint round trips that continue bit
 * for bit, and refusal of foreign, truncated or corrupted checkpoints. */
#include <criterion/criterion.h>

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "folia/scene.h"
#include "cells/growth.h"
#include "folia/sim.h"

/* The scene defaults (paper, Table 1) with the cells stage only. */
static void paper_defaults(fol_params *p)
{
    fol_params_defaults(p);
    p->stages = FOL_STAGE_CELLS;
}

static fol_sim *make(const fol_params *p, int ki, int ci)
{
    fol_sim *s = NULL;
    fol_error e = {0};
    int rc = fol_sim_create(&s, p, ki, ci, &e);
    cr_assert_eq(rc, FOL_OK, "create: %s", e.msg);
    return s;
}

static void run_to_end(fol_sim *s)
{
    fol_error e = {0};
    while (!fol_sim_finished(s)) {
        int rc = fol_sim_step(s, NULL, &e);
        cr_assert_eq(rc, FOL_OK, "step: %s", e.msg);
    }
}

static void blob(const fol_sim *s, void **b, size_t *n)
{
    fol_error e = {0};
    cr_assert_eq(fol_sim_serialize(s, b, n, &e), FOL_OK, "%s", e.msg);
}

Test(sim, history_and_invariants_single_cell)
{
    fol_params p;
    paper_defaults(&p);
    p.cells.stop_factor = 0.0;
    p.cells.stop_cells = 24;
    fol_sim *s = make(&p, 0, 0);
    cr_assert_eq(fol_sim_kappa(s), 2.0);
    cr_assert_eq(fol_sim_history_len(s), 1);
    run_to_end(s);
    const fol_clone *c = fol_sim_clone(s);
    cr_assert_geq(c->n, 24);
    size_t len = fol_sim_history_len(s);
    const fol_step_record *h = fol_sim_history(s);
    cr_assert_eq(h[0].step, 0);
    cr_assert_eq(h[0].cells, 1);
    for (size_t k = 1; k < len; k++) {
        cr_assert_eq(h[k].step, (int)k);
        cr_assert_eq(h[k].cells, h[k - 1].cells + (size_t)h[k].divisions);
        cr_assert(fabs(h[k].dcn - (log2((double)h[k].cells) - log2((double)h[k - 1].cells))) < 1e-15);
        if (h[k].divisions == 0)
            cr_assert_eq(h[k].relax_division.iterations, 0);
        else if (h[k].cells > 2)
            cr_assert_gt(h[k].relax_division.iterations, 0, "division moves cells off equilibrium");
        for (int q = 0; q < 2; q++) { /* the growth relaxation before a division: growth_tol */
            const fol_relax_stats *r = q ? &h[k].relax_division : &h[k].relax_growth;
            double tol = !q && h[k].divisions > 0 ? p.relax.growth_tol : p.relax.tol;
            cr_assert(r->capped || r->residual < tol, "step %zu residual %g", k, r->residual);
        }
        cr_assert(isnan(h[k].F[0]) && isnan(h[k].detF) && isnan(h[k].fit_cond));
    }
    /* One fiducial marker (the initial cell), labels 0..3+ once >= 4 cells. */
    size_t nm = 0;
    for (size_t i = 0; i < c->n; i++) {
        nm += c->marker[i] >= 0;
        cr_assert(c->label[i] >= 0 && c->label[i] < 6);
        for (int d = 0; d < 3; d++)
            cr_assert(isfinite(c->pos[3 * i + d]));
    }
    cr_assert_eq(nm, 1);
    fol_sim_destroy(s);
}

Test(sim, stopping_rules)
{
    fol_params p;
    paper_defaults(&p);
    p.cells.initial = FOL_INIT_BLOCK;
    p.cells.block_n = 2;
    fol_sim *s = make(&p, 0, 0);
    run_to_end(s);
    cr_assert_geq(fol_sim_clone(s)->n, 16); /* stop_factor 2 of 8 cells */
    size_t len = fol_sim_history_len(s);
    cr_assert_lt(fol_sim_history(s)[len - 2].cells, 16); /* and not one step later */
    fol_sim_destroy(s);

    paper_defaults(&p);
    p.cells.max_steps = 5;
    s = make(&p, 0, 0);
    run_to_end(s);
    cr_assert_eq(fol_sim_history_len(s), 6);
    fol_sim_destroy(s);

    paper_defaults(&p);
    fol_sim *bad = NULL;
    fol_error e;
    cr_assert_eq(fol_sim_create(&bad, &p, 1, 0, &e), FOL_EINPUT);
    cr_assert_null(bad);
    p.cells.r_min = -1.0;
    cr_assert_eq(fol_sim_create(&bad, &p, 0, 0, &e), FOL_EINPUT);
}

Test(sim, synchronous_growth_dcn_moving_max_is_one)
{
    fol_params p;
    paper_defaults(&p);
    p.cells.r_std = 0.0;
    p.cells.equal_initial = 1;
    p.cells.stop_factor = 8.0;
    fol_sim *s = make(&p, 0, 0);
    run_to_end(s);
    size_t n = fol_sim_history_len(s);
    const fol_step_record *h = fol_sim_history(s);
    double *d = malloc(n * sizeof *d), *m = malloc(n * sizeof *m);
    for (size_t k = 0; k < n; k++)
        d[k] = h[k].dcn;
    int w = fol_dcn_window(&p.cells);
    cr_assert_eq(fol_dcn_moving_max(d, n, w, m, NULL), FOL_OK);
    cr_assert_eq(h[n - 1].cells, 8);
    for (size_t k = 26; k < n; k++)
        cr_assert_eq(m[k], 1.0, "step %zu: moving max %g", k, m[k]);
    free(d);
    free(m);
    fol_sim_destroy(s);
}

Test(sim, fit_stage_records_F)
{
    fol_params p;
    paper_defaults(&p);
    p.stages = FOL_STAGE_CELLS | FOL_STAGE_FIT;
    p.cells.initial = FOL_INIT_BLOCK;
    p.cells.block_n = 3;
    p.cells.max_steps = 6;
    p.fit.every = 2;
    fol_sim *s = make(&p, 0, 0);
    run_to_end(s);
    const fol_step_record *h = fol_sim_history(s);
    cr_assert_eq(fol_sim_history_len(s), 7);
    for (int i = 0; i < 9; i++)
        cr_assert(fabs(h[0].F[i] - (i % 4 == 0 ? 1.0 : 0.0)) < 1e-12, "F0[%d] = %g", i, h[0].F[i]);
    for (int k = 0; k <= 6; k++) {
        if (k % 2 == 0) {
            cr_assert(isfinite(h[k].detF) && h[k].detF > 0.9 && isfinite(h[k].fit_cond));
        } else {
            cr_assert(isnan(h[k].detF) && isnan(h[k].F[4]));
        }
    }
    /* Growth makes the clone bigger: det F increases. */
    cr_assert_gt(h[6].detF, h[0].detF);
    fol_sim_destroy(s);

    /* One cell is one marker: the fit cannot work and the error propagates. */
    paper_defaults(&p);
    p.stages = FOL_STAGE_CELLS | FOL_STAGE_FIT;
    fol_sim *bad = NULL;
    fol_error e = {0};
    cr_assert_eq(fol_sim_create(&bad, &p, 0, 0, &e), FOL_ENUMERIC);
    cr_assert(strstr(e.msg, "fit") != NULL, "%s", e.msg);
}

static void run_blob(const fol_params *p, int threads, void **b, size_t *n)
{
    omp_set_num_threads(threads);
    fol_sim *s = make(p, 0, 1);
    run_to_end(s);
    blob(s, b, n);
    fol_sim_destroy(s);
}

Test(sim, bitwise_identical_for_1_and_2_threads)
{
    fol_params p;
    paper_defaults(&p);
    p.cells.stop_factor = 0.0;
    p.cells.stop_cells = 40;
    void *b1, *b2;
    size_t n1, n2;
    run_blob(&p, 1, &b1, &n1);
    run_blob(&p, 2, &b2, &n2);
    cr_assert_eq(n1, n2);
    cr_assert(memcmp(b1, b2, n1) == 0);
    free(b1);
    free(b2);

    /* Large enough for the relaxer's parallel loops (>= 2048 cells); a short iteration
     * cap keeps it cheap (capped relaxations are recorded, not errors). */
    p.cells.initial = FOL_INIT_BLOCK;
    p.cells.block_n = 13;
    p.cells.stop_cells = 0;
    p.cells.max_steps = 1;
    p.relax.max_iter = 25;
    run_blob(&p, 1, &b1, &n1);
    run_blob(&p, 2, &b2, &n2);
    cr_assert_eq(n1, n2);
    cr_assert(memcmp(b1, b2, n1) == 0);
    free(b1);
    free(b2);
}

Test(sim, resume_continues_bit_for_bit)
{
    fol_params p;
    paper_defaults(&p);
    p.cells.stop_factor = 0.0;
    p.cells.stop_cells = 30;
    p.cells.kappa[1] = 16.0;
    p.cells.n_kappa = 2;
    void *ref;
    size_t nref;
    fol_sim *a = make(&p, 1, 3);
    run_to_end(a);
    blob(a, &ref, &nref);
    int steps = (int)fol_sim_history_len(a) - 1;
    fol_sim_destroy(a);
    cr_assert_gt(steps, 30);

    int cut[] = {0, 1, 27, steps / 2, steps - 1};
    for (size_t k = 0; k < sizeof cut / sizeof cut[0]; k++) {
        fol_sim *b = make(&p, 1, 3);
        fol_error e = {0};
        for (int i = 0; i < cut[k]; i++)
            cr_assert_eq(fol_sim_step(b, NULL, &e), FOL_OK, "%s", e.msg);
        void *mid;
        size_t nmid;
        blob(b, &mid, &nmid);
        fol_sim_destroy(b);
        fol_sim *r = NULL;
        cr_assert_eq(fol_sim_deserialize(&r, &p, mid, nmid, &e), FOL_OK, "%s", e.msg);
        /* The restored sim serialises to the same bytes. */
        void *again;
        size_t nagain;
        blob(r, &again, &nagain);
        cr_assert(nagain == nmid && memcmp(again, mid, nmid) == 0);
        run_to_end(r);
        void *fin;
        size_t nfin;
        blob(r, &fin, &nfin);
        cr_assert_eq(nfin, nref, "cut at %d", cut[k]);
        cr_assert(memcmp(fin, ref, nref) == 0, "resumed at step %d differs", cut[k]);
        fol_sim_destroy(r);
        free(mid);
        free(again);
        free(fin);
    }
    free(ref);
}

Test(sim, deserialize_refuses_bad_blobs)
{
    fol_params p;
    paper_defaults(&p);
    p.cells.stop_factor = 0.0;
    p.cells.stop_cells = 6;
    fol_sim *s = make(&p, 0, 0);
    run_to_end(s);
    unsigned char *b;
    size_t n;
    blob(s, (void **)&b, &n);
    fol_sim_destroy(s);
    fol_sim *r = NULL;
    fol_error e = {0};

    fol_params q = p;
    q.seed = 2;
    cr_assert_eq(fol_sim_deserialize(&r, &q, b, n, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "parameters") != NULL, "%s", e.msg);
    q = p;
    q.cells.kappa[0] = 2.5;
    cr_assert_eq(fol_sim_deserialize(&r, &q, b, n, &e), FOL_EINPUT);
    /* The stopping rules may change: a run can be extended. */
    q = p;
    q.cells.stop_cells = 12;
    cr_assert_eq(fol_sim_deserialize(&r, &q, b, n, &e), FOL_OK, "%s", e.msg);
    run_to_end(r);
    cr_assert_geq(fol_sim_clone(r)->n, 12);
    fol_sim_destroy(r);
    r = NULL;

    size_t cuts[] = {0, 10, 40, n / 2, n - 1};
    for (size_t k = 0; k < 5; k++) {
        cr_assert_eq(fol_sim_deserialize(&r, &p, b, cuts[k], &e), FOL_EINPUT);
        cr_assert(strstr(e.msg, "truncated") || strstr(e.msg, "short"), "%s", e.msg);
        cr_assert_null(r);
    }
    unsigned char *c = malloc(n);
    for (size_t pos = 32; pos < n; pos += n / 37 + 1) {
        memcpy(c, b, n);
        c[pos] ^= 0x10;
        cr_assert_eq(fol_sim_deserialize(&r, &p, c, n, &e), FOL_EINPUT);
        cr_assert(strstr(e.msg, "checksum") != NULL, "%s", e.msg);
    }
    memcpy(c, b, n);
    c[8] = 99; /* version */
    cr_assert_eq(fol_sim_deserialize(&r, &p, c, n, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "version") != NULL, "%s", e.msg);
    memcpy(c, b, n);
    c[0] = 'X';
    cr_assert_eq(fol_sim_deserialize(&r, &p, c, n, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "magic") != NULL, "%s", e.msg);
    free(c);
    free(b);
}

/* relax.growth_tol loosens the growth relaxation of the steps where a division follows,
 * and only those: every step still ends relaxed to relax.tol. */
Test(sim, growth_tol_loosens_only_the_growth_relaxation_before_a_division)
{
    fol_params p;
    paper_defaults(&p);
    p.cells.stop_cells = 300;
    p.cells.stop_factor = 0;
    long iters[2] = {0, 0};
    int loosened = 0;
    for (int k = 0; k < 2; k++) {
        p.relax.growth_tol = k ? 1e-2 : 0.0;
        fol_sim *s = make(&p, 0, 0);
        fol_error e = {0};
        while (!fol_sim_finished(s)) {
            fol_step_record r;
            cr_assert_eq(fol_sim_step(s, &r, &e), FOL_OK, "%s", e.msg);
            iters[k] += r.relax_growth.iterations + r.relax_division.iterations;
            double growth_limit = k && r.divisions > 0 ? 1e-2 : p.relax.tol;
            cr_assert_lt(r.relax_growth.residual, growth_limit, "step %d", r.step);
            cr_assert_lt(r.relax_division.residual, p.relax.tol, "step %d", r.step);
            loosened += k && r.relax_growth.residual >= p.relax.tol;
        }
        fol_sim_destroy(s);
    }
    cr_assert_gt(loosened, 0);
    cr_assert_lt(iters[1], iters[0]);
}
