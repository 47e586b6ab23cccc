/* Extremes (issue 8): every guard at the edges of the parameter space gives a correct
 * number (asserted against a known limit) or a clear error (asserted by its message),
 * never a silent NaN, inf or wrong value.  Public API only.
 *
 *   relaxation that stalls (cap: warn / error) or would diverge (non-finite input; huge
 *   stiffness, extreme Poisson ratio and skin stay stable: the fictitious mass is a bound
 *   on the stiffness, so the pseudo time step cannot become unstable);
 *   a stability search whose bracket fails (eta path beyond onset);
 *   an ill-conditioned fit (coplanar, collinear, too few markers);
 *   kappa = 0 and 1e8 (sampler, plane statistics, a small clone run);
 *   mu_f/mu_s = 1 (Biot) and 1e4 (stiff-film asymptote);
 *   kh = 1e-4 and 1e3 (finite determinant; Biot at huge kh);
 *   a one-cell clone; coincident cells. */
#include <criterion/criterion.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "folia/clone.h"
#include "folia/ensemble.h"
#include "folia/fit.h"
#include "cells/relax.h"
#include "folia/vmf.h"
#include "folia/scene.h"
#include "folia/sim.h"
#include "folia/stability.h"

#define R0 1e-5
#define BIOT_PLANE 0.543689012692076  /* sqrt of the real root of x^3 + x^2 + 3x - 1 */
#define BIOT_EQUI 0.666142            /* cube root of the same root */

static const fol_mech_params MECH = {.E = 1e3, .nu = 0.45, .r0 = R0, .delta0 = 1.05, .s_max = 1.15};
static const fol_relax_params RELAX = {.tol = 1e-6, .max_iter = 200000, .on_cap = FOL_CAP_WARN, .path_tol = 1e-2,
                                       .skin = 0.3, .damping = 0.5};

static void push(fol_clone *c, double x, double y, double z, double g)
{
    double p[3] = {x, y, z};
    cr_assert_eq(fol_clone_push(c, p, g, 0.0, R0, 0, -1, -1, 0, NULL, NULL), FOL_OK);
}

/* A compressed n x n x n block (spacing 1.6 r0, random g): far from equilibrium. */
static void compressed_block(fol_clone *c, int n)
{
    cr_assert_eq(fol_clone_init(c, (size_t)(n * n * n), NULL), FOL_OK);
    uint64_t s = 12345;
    for (int k = 0; k < n; k++)
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) {
                s = s * 6364136223846793005ull + 1442695040888963407ull;
                double g = 0.25 * (double)(s >> 11) / 9007199254740992.0;
                push(c, 1.6 * R0 * i, 1.6 * R0 * j, 1.6 * R0 * k, g);
            }
}

static int all_finite(const fol_clone *c)
{
    for (size_t j = 0; j < 3 * c->n; j++)
        if (!isfinite(c->pos[j]))
            return 0;
    return 1;
}

static double min_dist(const fol_clone *c)
{
    double m = INFINITY;
    for (size_t i = 0; i < c->n; i++)
        for (size_t j = i + 1; j < c->n; j++) {
            double s = 0.0;
            for (int a = 0; a < 3; a++)
                s += pow(c->pos[3 * i + a] - c->pos[3 * j + a], 2);
            m = fmin(m, sqrt(s));
        }
    return m;
}

/* Scene parameters (the documented defaults) plus overrides. */
static fol_params scene(const char *text)
{
    fol_scene sc;
    fol_error e = {0};
    cr_assert_eq(fol_scene_parse(&sc, text, "extremes", NULL, 0, &e), FOL_OK, "%s", e.msg);
    fol_params p = sc.p;
    fol_scene_free(&sc);
    return p;
}

/* ---- relaxation ------------------------------------------------------------------------ */

Test(extremes, relaxation_that_stalls_warns_or_fails)
{
    fol_clone a, b;
    compressed_block(&a, 3);
    cr_assert_eq(fol_clone_copy(&b, &a, NULL), FOL_OK);
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_params rp = RELAX;
    rp.max_iter = 5;
    fol_relax_stats st;
    fol_error e = {0};
    /* warn: FOL_OK, capped, the residual reported (finite, above tol), positions finite */
    cr_assert_eq(fol_relax(r, &a, &MECH, &rp, &st, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(st.capped, 1);
    cr_assert_eq(st.iterations, 5);
    cr_assert(isfinite(st.residual) && st.residual > rp.tol, "residual %g", st.residual);
    cr_assert(all_finite(&a));
    /* error: FOL_ECAP with a message naming the cap, residual and tolerance */
    rp.on_cap = FOL_CAP_ERROR;
    cr_assert_eq(fol_relax(r, &b, &MECH, &rp, &st, &e), FOL_ECAP);
    cr_assert(strstr(e.msg, "cap of 5 iterations") != NULL, "%s", e.msg);
    cr_assert(strstr(e.msg, "residual") != NULL && strstr(e.msg, "tol") != NULL, "%s", e.msg);
    cr_assert_eq(st.capped, 1);
    fol_relaxer_destroy(r);
    fol_clone_free(&a);
    fol_clone_free(&b);
}

Test(extremes, capped_relaxation_in_a_clone_run_is_recorded_or_stops_the_run)
{
    fol_params p = scene("[scene]\nstages = cells\n[cells]\ninitial = block\nblock_n = 2\n"
                         "stop_factor = 2\n[relax]\nmax_iter = 3\n");
    fol_sim *s = NULL;
    fol_error e = {0};
    cr_assert_eq(fol_sim_create(&s, &p, 0, 0, &e), FOL_OK, "%s", e.msg);
    int capped = 0;
    while (!fol_sim_finished(s)) {
        fol_step_record rec;
        cr_assert_eq(fol_sim_step(s, &rec, &e), FOL_OK, "%s", e.msg);
        capped += rec.relax_growth.capped;
        if (rec.relax_growth.capped)
            cr_assert(isfinite(rec.relax_growth.residual) && rec.relax_growth.residual >= p.relax.tol);
    }
    cr_assert_gt(capped, 0, "a 3-iteration cap must be reached");
    cr_assert(all_finite(fol_sim_clone(s)));
    fol_sim_destroy(s);
    p.relax.on_cap = FOL_CAP_ERROR;
    s = NULL;
    int rc = fol_sim_create(&s, &p, 0, 0, &e);
    while (rc == FOL_OK && !fol_sim_finished(s))
        rc = fol_sim_step(s, NULL, &e);
    cr_assert_eq(rc, FOL_ECAP, "%s", e.msg);
    cr_assert(strstr(e.msg, "relaxation") != NULL && strstr(e.msg, "cap of 3") != NULL, "%s", e.msg);
    fol_sim_destroy(s);
}

Test(extremes, relaxation_cannot_diverge_non_finite_input_is_an_error)
{
    /* Divergence guard: a non-finite position is refused naming the cell. */
    fol_clone c;
    compressed_block(&c, 2);
    c.pos[3 * 3 + 2] = NAN;
    long long id = (long long)c.id[3];
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_stats st;
    fol_error e = {0};
    cr_assert_eq(fol_relax(r, &c, &MECH, &RELAX, &st, &e), FOL_ENUMERIC);
    char want[64];
    snprintf(want, sizeof want, "cell %lld has a non-finite position", id);
    cr_assert(strstr(e.msg, want) != NULL, "%s", e.msg);
    c.pos[3 * 3 + 2] = INFINITY;
    cr_assert_eq(fol_relax(r, &c, &MECH, &RELAX, &st, &e), FOL_ENUMERIC);
    fol_clone_free(&c);
    /* Stiffness extremes do not destabilise the pseudo dynamics: the mass is scaled by the
     * stiffness bound, so the largest E, both ends of nu's range and the widest skin all
     * converge below tol with finite positions. */
    const struct { double E, nu, skin; } cases[] = {
        {1e3 * 1048576.0, 0.45, 0.3}, {1e9, 0.45, 0.3}, {1e-3, 0.45, 0.3}, {1e3, 0.499, 0.3}, {1e3, 0.0, 0.3}, {1e3, 0.45, 2.0},
        {1e9, 0.499, 2.0}};
    fol_clone base;
    compressed_block(&base, 3);
    fol_relax_params tight = RELAX;
    tight.tol = 1e-9;
    cr_assert_eq(fol_relax(r, &base, &MECH, &tight, &st, &e), FOL_OK, "%s", e.msg);
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        fol_clone b;
        compressed_block(&b, 3);
        fol_mech_params m = MECH;
        m.E = cases[k].E;
        m.nu = cases[k].nu;
        fol_relax_params rp = tight;
        rp.skin = cases[k].skin;
        int rc = fol_relax(r, &b, &m, &rp, &st, &e);
        cr_assert_eq(rc, FOL_OK, "E %g nu %g skin %g: %s", m.E, m.nu, rp.skin, e.msg);
        cr_assert_eq(st.capped, 0, "E %g nu %g skin %g: capped at residual %g", m.E, m.nu, rp.skin,
                     st.residual);
        cr_assert_lt(st.residual, rp.tol);
        cr_assert(all_finite(&b));
        /* the equilibrium does not depend on E (forces and masses are linear in E): scaling
         * E by 2^20 gives the same positions to rounding; other factors round differently
         * and, bonds being formed and broken along the way, may settle in a neighbouring
         * equilibrium (seen: 1e-4 r0 at E = 1e9; 0.053 r0 at E = 1e-3 once the bound list
         * put each row's bonded entries first, which changed the rounding), never far */
        if (m.nu == MECH.nu && rp.skin == RELAX.skin) {
            double d = 0.0;
            for (size_t j = 0; j < b.n; j++) {
                size_t i = 0;
                while (base.id[i] != b.id[j])
                    i++;
                for (int a = 0; a < 3; a++)
                    d = fmax(d, fabs(b.pos[3 * j + a] - base.pos[3 * i + a]));
            }
            double lim = m.E == 1e3 * 1048576.0 ? 1e-12 * R0 : 0.1 * R0;
            cr_assert_lt(d, lim, "E %g skin %g: equilibrium moved by %g r0", m.E, rp.skin, d / R0);
        }
        /* no pair collapses (nu < 0, refused, would let a compressed block settle with
         * nearly coincident pairs: see doc/tradeoff.md) */
        cr_assert_gt(min_dist(&b), R0, "E %g nu %g: min distance %g r0", m.E, m.nu, min_dist(&b) / R0);
        fol_clone_free(&b);
    }
    fol_clone_free(&base);
    fol_relaxer_destroy(r);
}

/* ---- one cell, coincident cells --------------------------------------------------------- */

Test(extremes, one_cell_clone_relaxes_at_once_and_its_fit_is_an_error)
{
    fol_clone c;
    cr_assert_eq(fol_clone_init(&c, 1, NULL), FOL_OK);
    push(&c, 3e-5, -2e-5, 1e-5, 0.2);
    c.marker[0] = 0;
    c.n_markers = 1;
    cr_assert_eq(fol_clone_set_marker_reference(&c, NULL), FOL_OK);
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_stats st = {.iterations = -1, .residual = -1.0, .capped = -1, .rebuilds = -1};
    fol_error e = {0};
    cr_assert_eq(fol_relax(r, &c, &MECH, &RELAX, &st, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(st.residual, 0.0);
    cr_assert_eq(st.iterations, 0);
    cr_assert_eq(st.capped, 0);
    cr_assert_eq(c.pos[0], 3e-5);
    double F[9] = {7, 7, 7, 7, 7, 7, 7, 7, 7}, cond;
    cr_assert_eq(fol_fit_clone(&c, F, &cond, &e), FOL_ENUMERIC);
    cr_assert(strstr(e.msg, "at least 4") != NULL, "%s", e.msg);
    cr_assert_eq(F[0], 7.0, "F must stay untouched");
    fol_relaxer_destroy(r);
    fol_clone_free(&c);

    /* A one-cell clone run: cells alone run fine; with the fit stage the run is refused
     * with the reason (one marker can never give F), not filled with NaN. */
    fol_params p = scene("[scene]\nstages = cells\n[cells]\ninitial = single\nstop_cells = 4\n");
    fol_sim *s = NULL;
    cr_assert_eq(fol_sim_create(&s, &p, 0, 0, &e), FOL_OK, "%s", e.msg);
    const fol_step_record *h = fol_sim_history(s);
    cr_assert_eq(h[0].relax_growth.residual, 0.0);
    cr_assert_eq(h[0].relax_growth.iterations, 0);
    fol_sim_destroy(s);
    p.stages |= FOL_STAGE_FIT;
    s = NULL;
    cr_assert_eq(fol_sim_create(&s, &p, 0, 0, &e), FOL_ENUMERIC);
    cr_assert_null(s);
    cr_assert(strstr(e.msg, "fit") != NULL && strstr(e.msg, "marker") != NULL, "%s", e.msg);
}

Test(extremes, coincident_cells_separate_with_finite_positions)
{
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_stats st;
    fol_error e = {0};
    /* 2, 3 and 8 cells at one point */
    const int counts[] = {2, 3, 8};
    for (int k = 0; k < 3; k++) {
        fol_clone c;
        cr_assert_eq(fol_clone_init(&c, 8, NULL), FOL_OK);
        for (int i = 0; i < counts[k]; i++)
            push(&c, 1e-4, 1e-4, 1e-4, 0.1);
        int rc = fol_relax(r, &c, &MECH, &RELAX, &st, &e);
        cr_assert(rc == FOL_OK || (rc == FOL_ENUMERIC && strstr(e.msg, "coincident")),
                  "%d coincident cells: rc %d %s", counts[k], rc, e.msg);
        cr_assert(all_finite(&c), "%d coincident cells: non-finite position", counts[k]);
        cr_assert(isfinite(st.residual));
        if (rc == FOL_OK && !st.capped)
            cr_assert_gt(min_dist(&c), 0.0, "%d coincident cells stay coincident", counts[k]);
        fol_clone_free(&c);
    }
    /* a duplicate inside a relaxed block */
    fol_clone b;
    compressed_block(&b, 3);
    push(&b, b.pos[3 * 13], b.pos[3 * 13 + 1], b.pos[3 * 13 + 2], b.g[13]);
    cr_assert_eq(fol_relax(r, &b, &MECH, &RELAX, &st, &e), FOL_OK, "%s", e.msg);
    cr_assert(all_finite(&b));
    cr_assert_gt(min_dist(&b), 0.5 * R0);
    fol_clone_free(&b);
    fol_relaxer_destroy(r);
}

/* ---- fit ---------------------------------------------------------------------------------- */

Test(extremes, ill_conditioned_fit_is_an_error_not_a_number)
{
    enum { M = 27 };
    double ref[3 * M], cur[3 * M], F[9], cond = 0.0;
    fol_error e = {0};
    /* coplanar: a 9 x 3 grid in the plane z = 0 */
    for (int j = 0; j < M; j++) {
        ref[3 * j] = R0 * (j % 9);
        ref[3 * j + 1] = R0 * (j / 9);
        ref[3 * j + 2] = 0.0;
        for (int d = 0; d < 3; d++)
            cur[3 * j + d] = 1.1 * ref[3 * j + d];
    }
    for (int i = 0; i < 9; i++)
        F[i] = -1.0;
    cr_assert_eq(fol_fit_points(ref, cur, M, F, &cond, &e), FOL_ENUMERIC);
    cr_assert(strstr(e.msg, "coplanar") != NULL, "%s", e.msg);
    cr_assert_gt(cond, FOL_FIT_COND_MAX);
    cr_assert_eq(F[0], -1.0, "F must stay untouched");
    /* collinear */
    for (int j = 0; j < M; j++)
        ref[3 * j + 1] = 0.0;
    cr_assert_eq(fol_fit_points(ref, cur, M, F, &cond, &e), FOL_ENUMERIC);
    cr_assert(strstr(e.msg, "coplanar") != NULL || strstr(e.msg, "collinear") != NULL, "%s", e.msg);
    /* all markers at one point */
    for (int j = 0; j < 3 * M; j++)
        ref[j] = 5e-5;
    cr_assert_eq(fol_fit_points(ref, cur, M, F, &cond, &e), FOL_ENUMERIC);
    /* non-finite */
    for (int j = 0; j < M; j++) {
        ref[3 * j] = R0 * (j % 3);
        ref[3 * j + 1] = R0 * ((j / 3) % 3);
        ref[3 * j + 2] = R0 * (j / 9);
    }
    cr_assert_eq(fol_fit_points(ref, cur, M, F, &cond, &e), FOL_OK, "%s", e.msg);
    cr_assert_lt(cond, 10.0);
    cur[5] = NAN;
    cr_assert_eq(fol_fit_points(ref, cur, M, F, &cond, &e), FOL_ENUMERIC);
    /* nearly planar beyond the threshold: the slab thinner than 1e-8 of its width */
    cur[5] = 0.0;
    for (int j = 0; j < M; j++)
        ref[3 * j + 2] = 1e-15 * R0 * (j % 2);
    cr_assert_eq(fol_fit_points(ref, cur, M, F, &cond, &e), FOL_ENUMERIC, "cond %g", cond);
}

/* ---- kappa extremes ---------------------------------------------------------------------- */

Test(extremes, kappa_huge_puts_every_direction_on_mu_and_zero_is_uniform)
{
    const double mu[3] = {1, 0, 0};
    for (int smp = 0; smp < 2; smp++) {
        fol_rng r;
        cr_assert_eq(fol_rng_init(&r, 3, 0, 0, FOL_STREAM_DIRECTIONS, NULL), FOL_OK);
        double tmax = 0.0, xbar = 0.0;
        for (int i = 0; i < 20000; i++) {
            double x[3];
            fol_vmf_sample(&r, mu, 1e8, smp, x);
            cr_assert(isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]));
            double t = 1.0 - x[0];
            tmax = fmax(tmax, t);
            double tt = fol_vmf_sample_t(&r, 1e8, smp);
            cr_assert(tt >= 0.0 && tt <= 2.0);
            xbar += tt;
        }
        /* t = 1 - mu.x is exponential with mean 1/kappa: 20000 draws stay below 25/kappa */
        cr_assert_lt(tmax, 25e-8, "sampler %d: 1 - mu.x = %g", smp, tmax);
        xbar /= 20000;
        cr_assert_lt(fabs(xbar * 1e8 - 1.0), 0.05, "sampler %d: mean t kappa = %g", smp, xbar * 1e8);
        /* kappa = 0: uniform, E[mu.x] = 0 and E[(mu.x)^2] = 1/3 */
        double m1 = 0.0, m2 = 0.0;
        int n = 40000;
        for (int i = 0; i < n; i++) {
            double x[3];
            fol_vmf_sample(&r, mu, 0.0, smp, x);
            m1 += x[0];
            m2 += x[0] * x[0];
        }
        m1 /= n;
        m2 /= n;
        cr_assert_lt(fabs(m1), 5.0 * sqrt(1.0 / 3.0 / n));
        cr_assert_lt(fabs(m2 - 1.0 / 3.0), 5.0 * sqrt(4.0 / 45.0 / n));
    }
    cr_assert_eq(fol_vmf_mean_cos(0.0), 0.0);
    cr_assert_lt(fabs(fol_vmf_mean_t(1e8) - 1e-8), 1e-20);
}

Test(extremes, kappa_zero_and_huge_in_a_small_clone_run)
{
    const double ks[2] = {0.0, 1e8};
    double Fk[2][9];
    for (int k = 0; k < 2; k++) {
        char text[512];
        snprintf(text, sizeof text,
                 "[scene]\nstages = cells, fit\nseed = 2\n[cells]\ninitial = block\nblock_n = 2\n"
                 "kappa = %g\nstop_factor = 2\nclones = 6\n", ks[k]);
        fol_params p = scene(text);
        fol_ensemble res;
        fol_error e = {0};
        cr_assert_eq(fol_ensemble_run(&p, 0, NULL, &res, &e), FOL_OK, "kappa %g: %s", ks[k], e.msg);
        cr_assert_eq(fol_ensemble_summarise(&res, NULL, &e), FOL_OK, "kappa %g: %s", ks[k], e.msg);
        cr_assert_eq(res.stats.n_final, 6);
        for (int i = 0; i < 9; i++) {
            cr_assert(isfinite(res.stats.final_F_mean[i]), "kappa %g F[%d]", ks[k], i);
            Fk[k][i] = res.stats.final_F_mean[i];
        }
        cr_assert(isfinite(res.stats.final_detF_mean) && res.stats.final_detF_mean > 1.0);
        fol_ensemble_free(&res);
    }
    /* kappa = 1e8: every division along mu = e1, so growth is strongest along X1 */
    cr_assert_gt(Fk[1][0] - 1.0, 1.5 * (Fk[1][4] - 1.0), "F_xx %g F_yy %g", Fk[1][0], Fk[1][4]);
    cr_assert_gt(Fk[1][0] - 1.0, 1.5 * (Fk[1][8] - 1.0), "F_xx %g F_zz %g", Fk[1][0], Fk[1][8]);
    /* and more anisotropic than kappa = 0 (uniform directions) */
    cr_assert_gt(Fk[1][0] - Fk[1][4], Fk[0][0] - Fk[0][4], "F_xx - F_yy: %g at kappa 1e8, %g at 0",
                 Fk[1][0] - Fk[1][4], Fk[0][0] - Fk[0][4]);
}

Test(extremes, plane_statistics_at_kappa_zero_and_huge)
{
    const double mu[3] = {1, 0, 0};
    fol_plane_stats *st = malloc(sizeof *st);
    fol_rng r;
    cr_assert_eq(fol_rng_init(&r, 9, 0, 0, FOL_STREAM_DIRECTIONS, NULL), FOL_OK);
    /* kappa = 0: the projected direction is isotropic in every cut: 1/3 per class */
    cr_assert_eq(fol_plane_stats_sample(&r, mu, 0.0, FOL_VMF_INVERSE, 50000, 90, NULL, st, NULL), FOL_OK);
    for (int c = 0; c < FOL_NCUTS; c++)
        for (int k = 0; k < 3; k++)
            cr_assert_lt(fabs(st->fractions[c][k] - 1.0 / 3.0), 5.0 * sqrt(2.0 / 9.0 / 50000));
    /* kappa = 1e8: vertical in the two cuts containing X1, azimuth uniform in the coronal */
    cr_assert_eq(fol_plane_stats_sample(&r, mu, 1e8, FOL_VMF_WOOD, 50000, 90, NULL, st, NULL), FOL_OK);
    cr_assert_eq(st->fractions[FOL_CUT_SAGITTAL][2], 1.0);
    cr_assert_eq(st->fractions[FOL_CUT_TRANSVERSE][2], 1.0);
    cr_assert_eq(st->degenerate[FOL_CUT_CORONAL], 0);
    for (int k = 0; k < 3; k++)
        cr_assert_lt(fabs(st->fractions[FOL_CUT_CORONAL][k] - 1.0 / 3.0), 5.0 * sqrt(2.0 / 9.0 / 50000));
    fol_error e = {0};
    cr_assert_eq(fol_plane_stats_sample(&r, mu, -1.0, 0, 10, 9, NULL, st, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "kappa") != NULL, "%s", e.msg);
    cr_assert_eq(fol_plane_stats_sample(&r, mu, NAN, 0, 10, 9, NULL, st, &e), FOL_EINPUT);
    free(st);
}

/* ---- stability extremes ------------------------------------------------------------------ */

static fol_stab_params stab(double mu_ratio)
{
    fol_stab_params p;
    fol_stab_defaults(&p);
    p.mu_ratio = mu_ratio;
    return p;
}

Test(extremes, mu_ratio_one_is_biot)
{
    fol_stab_params p = stab(1.0);
    fol_onset o;
    fol_error e = {0};
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_ETA, 1.0, 0, &o, &e), FOL_OK, "%s", e.msg);
    cr_assert_lt(fabs(o.lambda - BIOT_PLANE), 1e-7, "lambda_c %.10f", o.lambda);
    cr_assert_eq(o.mode, FOL_MODE_UNIAXIAL_X1);
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, 1.0, 0, &o, &e), FOL_OK, "%s", e.msg);
    cr_assert_lt(fabs(o.lambda - BIOT_EQUI), 1e-6, "lambda_c %.10f", o.lambda);
    cr_assert_eq(o.lambda, o.eta);
    cr_assert(o.tie);
}

Test(extremes, mu_ratio_1e4_approaches_the_stiff_film_asymptote)
{
    fol_stab_params p = stab(1e4);
    fol_onset o;
    fol_error e = {0};
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_ETA, 1.0, 0, &o, &e), FOL_OK, "%s", e.msg);
    double eps_a = 0.25 * pow(3e-4, 2.0 / 3.0), kh_a = cbrt(3e-4);
    cr_assert(isfinite(o.eps_xx) && isfinite(o.kh));
    cr_assert_lt(fabs(o.eps_xx - eps_a) / eps_a, 3e-3, "eps_c %.8g vs %.8g", o.eps_xx, eps_a);
    cr_assert_lt(fabs(o.kh - kh_a) / kh_a, 6e-3, "kh %.8g vs %.8g", o.kh, kh_a);
    cr_assert_eq(o.mode, FOL_MODE_UNIAXIAL_X1);
    /* the asymptote is approached monotonically: 1e3 is further from it than 1e4 */
    fol_stab_params q = stab(1e3);
    fol_onset o3;
    cr_assert_eq(fol_stability_onset(&q, FOL_PATH_ETA, 1.0, 0, &o3, &e), FOL_OK, "%s", e.msg);
    double a3 = 0.25 * pow(3e-3, 2.0 / 3.0);
    cr_assert_gt(fabs(o3.eps_xx - a3) / a3, fabs(o.eps_xx - eps_a) / eps_a);
    /* the largest ratio a scene accepts still gives a finite onset */
    fol_stab_params big = stab(1e6);
    cr_assert_eq(fol_stability_onset(&big, FOL_PATH_RATIO, 0.5, 0, &o, &e), FOL_OK, "%s", e.msg);
    cr_assert(isfinite(o.eps_xx) && o.eps_xx > 0.0 && o.eps_xx < 1e-3, "eps_c %g", o.eps_xx);
}

Test(extremes, kh_tiny_and_huge)
{
    const double mrs[] = {1.0, 10.0, 1e4};
    const double khs[] = {1e-4, 1e-3, 1e2, 1e3};
    const double st[][2] = {{1.0, 1.0}, {0.9, 1.0}, {0.6, 0.8}, {0.3, 0.95}};
    fol_error e = {0};
    for (size_t m = 0; m < 3; m++)
        for (size_t k = 0; k < 4; k++)
            for (size_t s = 0; s < 4; s++) {
                double d = NAN;
                cr_assert_eq(fol_stability_det(st[s][0], st[s][1], khs[k], 0.3 * khs[k], mrs[m], &d, &e),
                             FOL_OK, "%s", e.msg);
                cr_assert(isfinite(d), "det(%g, %g; kh %g, mu %g) = %g", st[s][0], st[s][1], khs[k],
                          mrs[m], d);
                d = NAN;
                cr_assert_eq(fol_stability_det(st[s][0], st[s][1], khs[k], 0.0, mrs[m], &d, &e), FOL_OK);
                cr_assert(isfinite(d));
            }
    /* huge kh: the film is a half-space of its own, so the critical stretch is Biot's */
    fol_stab_params p = stab(10.0);
    fol_onset o;
    cr_assert_eq(fol_stability_critical(&p, FOL_PATH_ETA, 1.0, 1e3, 0.0, &o, &e), FOL_OK, "%s", e.msg);
    cr_assert_lt(fabs(o.lambda - BIOT_PLANE), 1e-4, "kh 1e3: lambda_c %.8f", o.lambda);
    fol_onset o2;
    cr_assert_eq(fol_stability_critical(&p, FOL_PATH_ETA, 1.0, 1e2, 0.0, &o2, &e), FOL_OK, "%s", e.msg);
    cr_assert_lt(fabs(o.lambda - BIOT_PLANE), fabs(o2.lambda - BIOT_PLANE) + 1e-12,
                 "closer to Biot at larger kh");
    /* tiny kh: the wave is much longer than the film is thick, the film no longer matters
     * and the substrate's own (Biot) surface instability is found again */
    cr_assert_eq(fol_stability_critical(&p, FOL_PATH_ETA, 1.0, 1e-4, 0.0, &o, &e), FOL_OK, "%s", e.msg);
    cr_assert_lt(fabs(o.lambda - BIOT_PLANE), 2e-5, "kh 1e-4: lambda_c %.8f", o.lambda);
    cr_assert_eq(fol_stability_critical(&p, FOL_PATH_ETA, 1.0, 1e-6, 0.0, &o, &e), FOL_OK, "%s", e.msg);
    cr_assert_lt(fabs(o.lambda - BIOT_PLANE), 1e-6, "kh 1e-6: lambda_c %.8f", o.lambda);
    /* and between the two limits the film makes it buckle earlier */
    cr_assert_eq(fol_stability_critical(&p, FOL_PATH_ETA, 1.0, 1.0, 0.0, &o, &e), FOL_OK, "%s", e.msg);
    cr_assert_gt(o.lambda, BIOT_PLANE + 0.1, "kh 1: lambda_c %.8f", o.lambda);
    /* beyond the documented 1e-4 .. 1e3 the determinant is still finite */
    const double far[] = {1e-8, 1e-6, 1e4, 1e6};
    for (int k = 0; k < 4; k++) {
        double d = NAN;
        cr_assert_eq(fol_stability_det(0.8, 1.0, far[k], 0.0, 1e4, &d, &e), FOL_OK, "%s", e.msg);
        cr_assert(isfinite(d), "kh %g: det %g", far[k], d);
    }
}

Test(extremes, stability_bracket_failures_are_clear_errors)
{
    fol_stab_params p = stab(10.0);
    fol_onset o;
    fol_error e = {0};
    /* eta beyond the onset of compression along X2 alone: the path starts unstable */
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_ETA, 0.5, 0, &o, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "already past the onset") != NULL, "%s", e.msg);
    /* the same for one wave vector (crests along X1, wave along X2) */
    int rc = fol_stability_critical(&p, FOL_PATH_ETA, 0.5, 0.0, 1.0, &o, &e);
    cr_assert_eq(rc, FOL_ENUMERIC, "rc %d", rc);
    cr_assert(strstr(e.msg, "unstable at its start") != NULL, "%s", e.msg);
    /* just inside the onset is fine: the eta path then buckles almost at once */
    fol_onset o2;
    cr_assert_eq(fol_stability_onset_dir(&p, 0.0, 1.0, 0, &o2, &e), FOL_OK, "%s", e.msg);
    double eta_in = o2.eta + 1e-3;
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_ETA, eta_in, 0, &o, &e), FOL_OK, "%s", e.msg);
    cr_assert(isfinite(o.eps_xx) && o.eps_xx >= 0.0 && o.eps_xx < 0.05, "eps_xx %g", o.eps_xx);
}

/* Equi-biaxial compression is degenerate in the wave-vector direction: at every mu_ratio
 * the program accepts (up to the table's 1e6) the onset is the checkerboard tie, its
 * wave vector on the diagonal; just past the range the input is refused. */
Test(extremes, equibiaxial_ties_across_the_accepted_range)
{
    const double mrs[] = {1.0, 10.0, 1e3, 1e5, 1e6};
    fol_error e = {0};
    for (size_t i = 0; i < sizeof mrs / sizeof *mrs; i++) {
        fol_stab_params p = stab(mrs[i]);
        fol_onset o;
        cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, 1.0, 0, &o, &e), FOL_OK, "%s", e.msg);
        cr_assert(o.tie, "mu_ratio %g: no tie (mode %s)", mrs[i], fol_mode_name(o.mode));
        cr_assert_eq(o.mode, FOL_MODE_CHECKERBOARD, "mu_ratio %g: mode %s", mrs[i], fol_mode_name(o.mode));
        cr_assert_eq(o.kh, o.rho_h, "mu_ratio %g", mrs[i]);
        cr_assert_eq(o.eps_xx, o.eps_yy, "mu_ratio %g", mrs[i]);
    }
    fol_stab_params over = stab(1.0000001e6);
    fol_onset o;
    cr_assert_eq(fol_stability_onset(&over, FOL_PATH_RATIO, 1.0, 0, &o, &e), FOL_EINPUT);
}
