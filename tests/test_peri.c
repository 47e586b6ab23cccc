#include <criterion/criterion.h>
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "bench/blob.h"
#include "cells/peri_bound.h"
#include "cells/grid.h"
#include "cells/peri.h"

static const fol_mech_params MECH = {.E = 1e3, .nu = 0.45, .r0 = 1e-5, .delta0 = 1.05, .s_max = 1.15};
#define R0 1e-5
#define FSCALE (1e3 * R0 * R0)

/* Peridynamic state plus an exact candidate list (grid with cutoff delta* + skin). */
typedef struct setup {
    fol_peri p;
    fol_nlist nl;
    fol_grid *g;
} setup;

static void make(setup *s, const fol_clone *c, const fol_mech_params *mp)
{
    fol_peri_init(&s->p);
    fol_nlist_init(&s->nl);
    fol_error err;
    cr_assert_eq(fol_peri_setup(&s->p, c, mp, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(fol_grid_create(&s->g, NULL), FOL_OK);
    double skin = 0.5 * mp->r0;
    cr_assert_eq(fol_grid_build(s->g, c->pos, c->n, s->p.hz_max + skin, NULL), FOL_OK);
    double *rc = malloc((c->n + 1) * sizeof *rc);
    for (size_t j = 0; j < c->n; j++)
        rc[j] = s->p.node[j].hz + skin;
    cr_assert_eq(fol_grid_neighbours(s->g, c->pos, rc, &s->nl, NULL), FOL_OK);
    free(rc);
}

static void unmake(setup *s)
{
    fol_peri_free(&s->p);
    fol_nlist_free(&s->nl);
    fol_grid_destroy(s->g);
}

static void push(fol_clone *c, double x, double y, double z, double g, double r)
{
    double p[3] = {x, y, z};
    cr_assert_eq(fol_clone_push(c, p, g, 0.0, r, 0, -1, -1, 0, NULL, NULL), FOL_OK);
}

static double max_norm(const double *f, size_t n)
{
    double m = 0.0;
    for (size_t j = 0; j < n; j++)
        m = fmax(m, sqrt(f[3 * j] * f[3 * j] + f[3 * j + 1] * f[3 * j + 1] + f[3 * j + 2] * f[3 * j + 2]));
    return m;
}

Test(peri, zero_force_at_stretch_free_length)
{
    fol_clone c;
    fol_clone_init(&c, 16, NULL);
    cr_assert_eq(blob_fcc(&c, 500, R0), 0);
    setup s;
    make(&s, &c, &MECH);
    double *f = malloc(3 * c.n * sizeof *f);
    fol_peri_forces(&s.p, c.pos, &s.nl, NULL, f);
    cr_assert_lt(max_norm(f, c.n) / FSCALE, 1e-11);
    /* every node has its 12 (or fewer on the surface) bonds at e = 0: theta = 0 */
    for (size_t j = 0; j < c.n; j++) {
        cr_assert_gt(s.p.m[j], 0.0);
        cr_assert_lt(fabs(s.p.theta[j]), 1e-12);
    }
    cr_assert_gt(fol_peri_bonds(&s.p, c.pos, &s.nl, NULL), 8 * c.n);
    free(f);
    unmake(&s);
    fol_clone_free(&c);
}

Test(peri, pair_matches_closed_form)
{
    /* One bond each way: m = xi^2 dV, theta = 3e/xi, t = 9 K e / (xi^2 dV), and
     * F = dV^2 (t_j + t_k) = 18 K e dV / xi^2 toward the partner when stretched. */
    fol_clone c;
    fol_clone_init(&c, 4, NULL);
    double g = 0.1, xi = 2 * (1 + g) * R0, d = 0.93 * xi;
    push(&c, 0, 0, 0, g, R0);
    push(&c, d / sqrt(3), d / sqrt(3), d / sqrt(3), g, R0);
    setup s;
    make(&s, &c, &MECH);
    double f[6];
    fol_peri_forces(&s.p, c.pos, &s.nl, NULL, f);
    double K = MECH.E / (3 * (1 - 2 * MECH.nu));
    double dv = pow(1 + g, 3) * 4.0 / 3.0 * M_PI * pow(R0, 3);
    double e = sqrt(3 * pow(c.pos[3], 2)) - xi;
    double expect = 18 * K * e * dv / (xi * xi); /* negative: pushes apart */
    for (int a = 0; a < 3; a++) {
        cr_assert_float_eq(f[a], expect / sqrt(3), 1e-12 * fabs(expect));
        cr_assert_float_eq(f[3 + a], -expect / sqrt(3), 1e-12 * fabs(expect));
    }
    cr_assert_float_eq(s.p.theta[0], 3 * e / xi, 1e-12);
    unmake(&s);
    fol_clone_free(&c);
}

Test(peri, momentum_sums_to_zero_on_random_clouds)
{
    uint64_t seed = 11;
    for (int trial = 0; trial < 3; trial++) {
        fol_clone c;
        fol_clone_init(&c, 16, NULL);
        size_t n = 400;
        double L = 14 * R0; /* dense: many compressed and some broken-looking bonds */
        for (size_t j = 0; j < n; j++)
            push(&c, L * blob_uniform(&seed), L * blob_uniform(&seed), L * blob_uniform(&seed),
                 0.26 * blob_uniform(&seed), R0 * (0.7 + 0.6 * blob_uniform(&seed)));
        fol_mech_params mp = MECH;
        mp.s_max = trial == 2 ? 0.02 : MECH.s_max; /* trial 2: many broken bonds */
        setup s;
        make(&s, &c, &mp);
        double *f = malloc(3 * n * sizeof *f);
        fol_peri_forces(&s.p, c.pos, &s.nl, NULL, f);
        double sum[3] = {0, 0, 0}, mag = 0.0;
        for (size_t j = 0; j < n; j++)
            for (int a = 0; a < 3; a++) {
                sum[a] += f[3 * j + a];
                mag += fabs(f[3 * j + a]);
            }
        cr_assert_gt(mag, 0.0);
        for (int a = 0; a < 3; a++)
            cr_assert_lt(fabs(sum[a]), 1e-13 * mag, "trial %d: sum %g of %g", trial, sum[a], mag);
        free(f);
        unmake(&s);
        fol_clone_free(&c);
    }
}

Test(peri, dilation_is_three_eps_under_uniform_stretch)
{
    fol_clone c;
    fol_clone_init(&c, 16, NULL);
    cr_assert_eq(blob_block(&c, 5, R0), 0);
    double eps = 1e-3;
    for (size_t i = 0; i < 3 * c.n; i++)
        c.pos[i] *= 1 + eps;
    setup s;
    make(&s, &c, &MECH);
    double *f = malloc(3 * c.n * sizeof *f);
    fol_peri_forces(&s.p, c.pos, &s.nl, NULL, f);
    int interior = 0;
    for (size_t j = 0; j < c.n; j++) {
        int in = 1;
        for (int a = 0; a < 3; a++) {
            double u = c.pos[3 * j + a] / (2 * R0 * (1 + eps));
            in &= u > 0.5 && u < 3.5;
        }
        if (!in)
            continue;
        interior++;
        cr_assert_float_eq(s.p.theta[j], 3 * eps, 1e-10, "node %zu theta %g", j, s.p.theta[j]);
        /* a node whose neighbours all have full horizons is in equilibrium (nearer the
         * surface, neighbours' smaller m_k make the reaction states unequal) */
        int centre = 1;
        for (int a = 0; a < 3; a++) {
            double u = c.pos[3 * j + a] / (2 * R0 * (1 + eps));
            centre &= u > 1.5 && u < 2.5;
        }
        if (centre)
            cr_assert_lt(max_norm(f + 3 * j, 1) / FSCALE, 1e-12);
        else
            cr_assert_gt(max_norm(f + 3 * j, 1) / FSCALE, 1e-6);
    }
    cr_assert_eq(interior, 27);
    /* and on an FCC blob */
    fol_clone_free(&c);
    fol_clone_init(&c, 16, NULL);
    cr_assert_eq(blob_fcc(&c, 400, R0), 0);
    for (size_t i = 0; i < 3 * c.n; i++)
        c.pos[i] *= 1 + eps;
    unmake(&s);
    make(&s, &c, &MECH);
    free(f);
    f = malloc(3 * c.n * sizeof *f);
    fol_peri_forces(&s.p, c.pos, &s.nl, NULL, f);
    for (size_t j = 0; j < c.n; j++)
        cr_assert_float_eq(s.p.theta[j], 3 * eps, 1e-10);
    free(f);
    unmake(&s);
    fol_clone_free(&c);
}

Test(peri, force_is_minus_energy_gradient)
{
    /* Perturbed 4x4x4 lattice with random growth and radii: nearest neighbours stay
     * inside every horizon, next-nearest outside, no bond near s_max (checked below). */
    uint64_t seed = 5;
    fol_clone c;
    fol_clone_init(&c, 64, NULL);
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            for (int k = 0; k < 4; k++)
                push(&c, 2 * R0 * i + 0.04 * R0 * (blob_uniform(&seed) - 0.5),
                     2 * R0 * j + 0.04 * R0 * (blob_uniform(&seed) - 0.5),
                     2 * R0 * k + 0.04 * R0 * (blob_uniform(&seed) - 0.5),
                     0.2 * blob_uniform(&seed), R0 * (0.9 + 0.2 * blob_uniform(&seed)));
    size_t n = c.n;
    setup s;
    make(&s, &c, &MECH);
    double h = 1e-6 * R0;
    /* guard: every candidate distance is at least 100 h away from both horizons */
    for (size_t j = 0; j < n; j++)
        for (int64_t q = s.nl.start[j]; q < s.nl.start[j + 1]; q++) {
            size_t k = (size_t)s.nl.idx[q];
            double d = 0;
            for (int a = 0; a < 3; a++)
                d += pow(c.pos[3 * k + a] - c.pos[3 * j + a], 2);
            d = sqrt(d);
            cr_assert_gt(fabs(d - s.p.node[j].hz), 100 * h);
            cr_assert_gt(fabs(d - s.p.node[k].hz), 100 * h);
        }
    double *f = malloc(3 * n * sizeof *f);
    fol_peri_forces(&s.p, c.pos, &s.nl, NULL, f);
    double fbig = max_norm(f, n);
    cr_assert_gt(fbig / FSCALE, 1e-3); /* a real test: forces are not small */
    double worst = 0.0;
    for (size_t i = 0; i < 3 * n; i++) {
        double x = c.pos[i];
        c.pos[i] = x + h;
        double ep = fol_peri_energy(&s.p, c.pos, &s.nl, NULL);
        c.pos[i] = x - h;
        double em = fol_peri_energy(&s.p, c.pos, &s.nl, NULL);
        c.pos[i] = x;
        double fd = -(ep - em) / (2 * h);
        worst = fmax(worst, fabs(fd - f[i]));
    }
    cr_assert_lt(worst, 1e-6 * fbig, "worst |F + dE/dy| = %g of max |F| %g", worst, fbig);
    free(f);
    unmake(&s);
    fol_clone_free(&c);
}

Test(peri, broken_bonds_carry_no_force)
{
    fol_mech_params mp = MECH;
    mp.delta0 = 1.4; /* horizon 2.8 r0: a bond at stretch 0.3 is inside it */
    mp.s_max = 0.25;
    fol_clone c;
    fol_clone_init(&c, 4, NULL);
    push(&c, 0, 0, 0, 0, R0);
    push(&c, 2.6 * R0, 0, 0, 0, R0); /* s = 0.3 >= s_max: broken */
    setup s;
    make(&s, &c, &mp);
    double f[6];
    fol_peri_forces(&s.p, c.pos, &s.nl, NULL, f);
    for (int a = 0; a < 6; a++)
        cr_assert_eq(f[a], 0.0);
    cr_assert_eq(s.p.m[0], 0.0);
    cr_assert_eq(fol_peri_bonds(&s.p, c.pos, &s.nl, NULL), 0);
    c.pos[3] = 2.4 * R0; /* s = 0.2 < s_max: intact, pulls together */
    fol_peri_forces(&s.p, c.pos, &s.nl, NULL, f);
    cr_assert_gt(f[0], 0.0);
    cr_assert_lt(f[3], 0.0);
    unmake(&s);
    fol_clone_free(&c);
}

Test(peri, asymmetric_horizons_use_the_dual_horizon)
{
    /* j small (horizon 2.1 r0), k grown (horizon 2.1 * 1.25 r0): at 2.3 r0 only k's
     * horizon holds the bond; both cells still feel equal and opposite forces. */
    fol_clone c;
    fol_clone_init(&c, 4, NULL);
    push(&c, 0, 0, 0, 0.0, R0);
    push(&c, 0, 2.3 * R0, 0, 0.25, R0);
    setup s;
    make(&s, &c, &MECH);
    double f[6];
    fol_peri_forces(&s.p, c.pos, &s.nl, NULL, f);
    cr_assert_eq(s.p.m[0], 0.0); /* j has no bond of its own */
    cr_assert_gt(s.p.m[1], 0.0);
    /* xi = 2.25 r0 < 2.3 r0: stretched, so k's state pulls j toward k (+y) */
    cr_assert_gt(f[1], 0.0);
    cr_assert_float_eq(f[1], -f[4], 1e-14 * fabs(f[1]));
    unmake(&s);
    fol_clone_free(&c);
}

Test(peri, coincident_cells_are_pushed_apart_along_x)
{
    fol_clone c;
    fol_clone_init(&c, 4, NULL);
    push(&c, 1e-4, 2e-4, 3e-4, 0.1, R0);
    push(&c, 1e-4, 2e-4, 3e-4, 0.1, R0);
    setup s;
    make(&s, &c, &MECH);
    double f[6];
    fol_peri_forces(&s.p, c.pos, &s.nl, NULL, f);
    for (int a = 0; a < 6; a++)
        cr_assert(isfinite(f[a]));
    cr_assert_lt(f[0], 0.0); /* cell 0 pushed to -x, cell 1 to +x */
    cr_assert_gt(f[3], 0.0);
    cr_assert_eq(f[0], -f[3]);
    cr_assert_eq(f[1], 0.0);
    cr_assert_eq(f[2], 0.0);
    unmake(&s);
    fol_clone_free(&c);
}

Test(peri, stiffness_bound_dominates_diagonal_stiffness)
{
    uint64_t seed = 17;
    fol_clone c;
    fol_clone_init(&c, 64, NULL);
    cr_assert_eq(blob_fcc(&c, 200, R0), 0);
    for (size_t j = 0; j < c.n; j++) {
        c.g[j] = 0.26 * blob_uniform(&seed);
        for (int a = 0; a < 3; a++)
            c.pos[3 * j + a] *= 1.05;
    }
    setup s;
    make(&s, &c, &MECH);
    size_t n = c.n;
    double *b = malloc(n * sizeof *b), *fp = malloc(3 * n * sizeof *fp), *fm = malloc(3 * n * sizeof *fm);
    fol_peri_stiffness(&s.p, c.pos, &s.nl, NULL, b);
    double h = 1e-7 * R0;
    for (size_t j = 0; j < n; j += 7)
        for (int a = 0; a < 3; a++) {
            double x = c.pos[3 * j + a];
            c.pos[3 * j + a] = x + h;
            fol_peri_forces(&s.p, c.pos, &s.nl, NULL, fp);
            c.pos[3 * j + a] = x - h;
            fol_peri_forces(&s.p, c.pos, &s.nl, NULL, fm);
            c.pos[3 * j + a] = x;
            double kjj = -(fp[3 * j + a] - fm[3 * j + a]) / (2 * h);
            cr_assert_gt(b[j], 0.0);
            cr_assert_leq(fabs(kjj), b[j], "node %zu: K_jj %g > bound %g", j, kjj, b[j]);
        }
    free(b);
    free(fp);
    free(fm);
    unmake(&s);
    fol_clone_free(&c);
}

Test(peri, forces_bitwise_independent_of_threads)
{
    uint64_t seed = 23;
    fol_clone c;
    fol_clone_init(&c, 16, NULL);
    cr_assert_eq(blob_fcc(&c, 6000, R0), 0);
    for (size_t j = 0; j < c.n; j++)
        c.g[j] = 0.26 * blob_uniform(&seed);
    setup s;
    make(&s, &c, &MECH);
    double *f1 = malloc(3 * c.n * sizeof *f1), *f2 = malloc(3 * c.n * sizeof *f2);
    omp_set_num_threads(1);
    fol_peri_forces(&s.p, c.pos, &s.nl, NULL, f1);
    omp_set_num_threads(2);
    fol_peri_forces(&s.p, c.pos, &s.nl, NULL, f2);
    cr_assert_eq(memcmp(f1, f2, 3 * c.n * sizeof *f1), 0);
    free(f1);
    free(f2);
    unmake(&s);
    fol_clone_free(&c);
}

Test(peri, rejects_bad_parameters)
{
    fol_mech_params mp = MECH;
    fol_error err;
    mp.nu = 0.5;
    cr_assert_eq(fol_peri_check_params(&mp, &err), FOL_EINPUT);
    mp = MECH;
    mp.E = -1;
    cr_assert_eq(fol_peri_check_params(&mp, &err), FOL_EINPUT);
    mp = MECH;
    mp.r0 = 0;
    cr_assert_eq(fol_peri_check_params(&mp, &err), FOL_EINPUT);
    cr_assert_eq(fol_peri_check_params(&MECH, &err), FOL_OK);
    fol_clone c;
    fol_clone_init(&c, 4, NULL);
    push(&c, 0, 0, 0, -1.5, R0);
    fol_peri p;
    fol_peri_init(&p);
    cr_assert_eq(fol_peri_setup(&p, &c, &MECH, &err), FOL_EINPUT);
    fol_peri_free(&p);
    fol_clone_free(&c);
}

Test(peri, sticky_flags_let_bonds_join_but_not_leave)
{
    fol_clone c;
    fol_clone_init(&c, 4, NULL);
    push(&c, 0, 0, 0, 0.0, R0);
    push(&c, 2.2 * R0, 0, 0, 0.0, R0); /* outside both horizons (2.1 r0) */
    setup s;
    make(&s, &c, &MECH);
    uint8_t flag[4] = {0, 0, 0, 0};
    double f[6], g[6];
    fol_peri_forces(&s.p, c.pos, &s.nl, flag, f);
    cr_assert_eq(f[0], 0.0);
    cr_assert_eq(flag[0] & 3, 0);
    c.pos[3] = 2.05 * R0; /* joins: stretched bond pulls together */
    fol_peri_forces(&s.p, c.pos, &s.nl, flag, f);
    cr_assert_eq(flag[0] & 3, 3);
    cr_assert_eq(flag[1] & 3, 3);
    cr_assert_gt(f[0], 0.0);
    c.pos[3] = 2.15 * R0; /* outside again: the sticky bond stays, eqn 21 alone drops it */
    fol_peri_forces(&s.p, c.pos, &s.nl, flag, f);
    fol_peri_forces(&s.p, c.pos, &s.nl, NULL, g);
    cr_assert_gt(f[0], 0.0);
    cr_assert_eq(f[0], -f[3]);
    cr_assert_eq(g[0], 0.0);
    /* sticky energy is consistent with the sticky force (FD) */
    double h = 1e-6 * R0, x = c.pos[3];
    c.pos[3] = x + h;
    double ep = fol_peri_energy(&s.p, c.pos, &s.nl, flag);
    c.pos[3] = x - h;
    double em = fol_peri_energy(&s.p, c.pos, &s.nl, flag);
    c.pos[3] = x;
    cr_assert_float_eq(-(ep - em) / (2 * h), f[3], 1e-6 * fabs(f[3]));
    /* clearing the flags restarts from eqn 21 */
    memset(flag, 0, sizeof flag);
    fol_peri_forces(&s.p, c.pos, &s.nl, flag, f);
    cr_assert_eq(f[0], 0.0);
    unmake(&s);
    fol_clone_free(&c);
}

Test(peri, carry_flags_over_a_rebuild)
{
    fol_nlist a, b;
    int64_t sa[3] = {0, 2, 3}, sb[3] = {0, 1, 3};
    int32_t ia[3] = {1, 2, 0}, ib[3] = {2, 0, 5};
    a.n = b.n = 2;
    a.start = sa; a.idx = ia;
    b.start = sb; b.idx = ib;
    uint8_t fa[3] = {0x81, 0x83, 0x82}, fb[3] = {9, 9, 9};
    fol_peri_carry_flags(&a, fa, &b, fb);
    cr_assert_eq(fb[0], 0x83); /* (0,2) kept */
    cr_assert_eq(fb[1], 0x82); /* (1,0) kept */
    cr_assert_eq(fb[2], 0);    /* (1,5) new */
}

/* One cloud through a sequence of moves: the reference passes on the list with flags,
 * and a bound copy with the given kernel, must give bitwise the same forces and flags
 * (bound once with cleared flags and again with flags set), for binds of 2, 1, 3 and 5
 * parts on 1 and 2 threads.  The cloud is in random order, so most neighbours of a part's
 * rows are ghosts, and a coincident pair straddles two parts. */
static void bound_kernel_matches_reference(int kernel, double s_max, uint64_t seed)
{
    fol_clone c;
    fol_clone_init(&c, 16, NULL);
    size_t n = 2051; /* above the parallel threshold, last slice partial */
    double L = 26 * R0;
    for (size_t j = 0; j < n; j++)
        push(&c, L * blob_uniform(&seed), L * blob_uniform(&seed), L * blob_uniform(&seed),
             0.26 * blob_uniform(&seed), R0 * (0.7 + 0.6 * blob_uniform(&seed)));
    memcpy(c.pos + 3 * 7, c.pos + 3 * 6, 3 * sizeof(double)); /* a coincident pair */
    memcpy(c.pos + 3 * 100, c.pos + 3 * 600, 3 * sizeof(double)); /* one in two parts */
    fol_mech_params mp = MECH;
    mp.s_max = s_max;
    setup s;
    make(&s, &c, &mp);
    size_t entries = (size_t)s.nl.start[n];
    uint8_t *flag = calloc(entries + 1, 1), *back = calloc(entries + 1, 1);
    double *f = malloc(3 * n * sizeof *f), *fb = malloc(3 * n * sizeof *fb);
    s.p.kernel = kernel;
    cr_assert_eq(fol_peri_kernel(&s.p), kernel);
    const int parts[4] = {2, 1, 3, 5};
    cr_assert_eq(fol_peri_bind(&s.p, &s.nl, flag, parts[0], NULL), FOL_OK);
    cr_assert_eq(fol_peri_bound_parts(&s.p), 2);
    size_t joined = 0;
    for (int step = 0; step < 8; step++) {
        omp_set_num_threads(1 + step % 2);
        fol_peri_forces(&s.p, c.pos, &s.nl, flag, f);
        fol_peri_bound_forces(&s.p, c.pos, fb);
        cr_assert_eq(memcmp(f, fb, 3 * n * sizeof *f), 0, "step %d: forces differ", step);
        fol_peri_unbind_flags(&s.p, &s.nl, back);
        cr_assert_eq(memcmp(flag, back, entries), 0, "step %d: flags differ", step);
        for (size_t q = 0; q < entries; q++)
            joined += (flag[q] & 3u) != 0;
        for (size_t i = 0; i < 3 * n; i++) /* move by up to 0.1 r0: bonds join */
            c.pos[i] += 0.2 * R0 * (blob_uniform(&seed) - 0.5);
        if (step % 2) { /* bind again, now ordering the rows by initialised flags */
            fol_peri_load_positions(&s.p, c.pos);
            int np = parts[(step + 1) / 2 % 4];
            cr_assert_eq(fol_peri_bind(&s.p, &s.nl, flag, np, NULL), FOL_OK);
            cr_assert_eq(fol_peri_bound_parts(&s.p), np);
        }
    }
    cr_assert_gt(joined, n); /* the comparison saw bonds */
    omp_set_num_threads(2);
    free(f);
    free(fb);
    free(flag);
    free(back);
    unmake(&s);
    fol_clone_free(&c);
}

/* fol_peri_bind's row order: each row is the stable partition of the list's row into
 * entries in a horizon (as pass 1 at the positions will flag them: an initialised flag
 * with a horizon bit, else eqn 21 there) and the rest, flags moving with their entries;
 * rows longer than the stack buffer included. */
static void check_bonded_first(size_t n, double spread, uint64_t seed)
{
    fol_clone c;
    fol_clone_init(&c, 16, NULL);
    for (size_t j = 0; j < n; j++)
        push(&c, spread * blob_uniform(&seed), spread * blob_uniform(&seed), spread * blob_uniform(&seed),
             0.26 * blob_uniform(&seed), R0);
    setup s;
    make(&s, &c, &MECH);
    size_t entries = (size_t)s.nl.start[n];
    int32_t *idx0 = malloc((entries + 1) * sizeof *idx0);
    uint8_t *flag = calloc(entries + 1, 1), *flag0 = malloc(entries + 1);
    memcpy(idx0, s.nl.idx, entries * sizeof *idx0);
    for (size_t q = 0; q < entries; q++) /* every third flag initialised, some in a horizon */
        flag[q] = q % 3 ? 0 : (uint8_t)(0x80u | (q % 2 ? 1u : 0u));
    memcpy(flag0, flag, entries);
    cr_assert_eq(fol_peri_bind(&s.p, &s.nl, flag, 1, NULL), FOL_OK);
    size_t longest = 0, in = 0;
    for (size_t j = 0; j < n; j++) {
        int64_t q0 = s.nl.start[j], q1 = s.nl.start[j + 1], w = q0;
        longest = (size_t)(q1 - q0) > longest ? (size_t)(q1 - q0) : longest;
        for (int pass = 0; pass < 2; pass++) /* expected: horizon entries, then the rest */
            for (int64_t q = q0; q < q1; q++) {
                const double *a = c.pos + 3 * j, *b = c.pos + 3 * idx0[q];
                double d2 = pow(b[0] - a[0], 2) + pow(b[1] - a[1], 2) + pow(b[2] - a[2], 2);
                double hj = s.p.node[j].hz, hk = s.p.node[idx0[q]].hz;
                int h = (flag0[q] & 0x83u) > 0x80u || d2 < hj * hj || d2 < hk * hk; /* pass 1's flags */
                if (h != (pass == 0))
                    continue;
                in += h;
                cr_assert_eq(s.nl.idx[w], idx0[q], "row %zu entry %lld", j, (long long)(w - q0));
                cr_assert_eq(flag[w], flag0[q], "row %zu entry %lld: flag", j, (long long)(w - q0));
                w++;
            }
    }
    cr_assert_gt(in, 0);
    cr_assert_lt(in, entries);
    cr_log_info("%zu cells, longest row %zu, %zu of %zu entries in a horizon", n, longest, in, entries);
    free(idx0);
    free(flag);
    free(flag0);
    unmake(&s);
    fol_clone_free(&c);
}

Test(peri, bind_puts_horizon_entries_first)
{
    check_bonded_first(3000, 28 * R0, 21); /* rows of 10-60 entries, above the parallel threshold */
    check_bonded_first(800, 6 * R0, 22);   /* a dense cluster: rows of hundreds */
}

/* Flags carried from a bound list to a new list (fol_peri_rebind) equal the flags
 * unbound to the old list and carried entry by entry (fol_peri_carry_flags), for
 * binds of 1-4 parts: random-order clouds, flags set by a few evaluations, then the
 * cells moved and a new list built with a smaller skin (entries dropped and reordered). */
Test(peri, carry_from_the_bound_list_equals_carry_from_the_old_list)
{
    for (int np = 1; np <= 4; np++) {
        uint64_t seed = 40 + (uint64_t)np;
        fol_clone c;
        fol_clone_init(&c, 16, NULL);
        /* 1, 3 parts: rows of 10-60 entries; 2, 4: a dense cluster, rows of hundreds
         * (longer than the bind's stack buffer: its in-place path reorders them) */
        size_t n = np % 2 ? 2600 : 1100;
        double spread = np % 2 ? 27 * R0 : 7 * R0;
        for (size_t j = 0; j < n; j++)
            push(&c, spread * blob_uniform(&seed), spread * blob_uniform(&seed),
                 spread * blob_uniform(&seed), 0.26 * blob_uniform(&seed), R0);
        setup s;
        make(&s, &c, &MECH);
        size_t entries = (size_t)s.nl.start[n];
        uint8_t *flag = calloc(entries + 1, 1), *old = calloc(entries + 1, 1);
        double *f = malloc(3 * n * sizeof *f);
        cr_assert_eq(fol_peri_bind(&s.p, &s.nl, flag, np, NULL), FOL_OK);
        for (int step = 0; step < 3; step++) {
            fol_peri_bound_forces(&s.p, c.pos, f);
            for (size_t i = 0; i < 3 * n; i++)
                c.pos[i] += 0.3 * R0 * (blob_uniform(&seed) - 0.5);
        }
        fol_peri_unbind_flags(&s.p, &s.nl, old);
        size_t most = 0;
        for (size_t j = 0; j < n; j++) {
            size_t set = 0;
            for (int64_t q = s.nl.start[j]; q < s.nl.start[j + 1]; q++)
                set += old[q] != 0;
            most = set > most ? set : most;
        }
        if (np % 2 == 0)
            cr_assert_gt(most, 256, "dense cluster: %zu set flags in a row", most);
        fol_nlist nl2;
        fol_nlist_init(&nl2);
        double *rc = malloc(n * sizeof *rc);
        for (size_t j = 0; j < n; j++)
            rc[j] = s.p.node[j].hz + 0.2 * R0;
        cr_assert_eq(fol_grid_build(s.g, c.pos, n, s.p.hz_max + 0.5 * R0, NULL), FOL_OK);
        cr_assert_eq(fol_grid_neighbours(s.g, c.pos, rc, &nl2, NULL), FOL_OK);
        size_t e2 = (size_t)nl2.start[n], set = 0;
        uint8_t *want = malloc(e2 + 1), *got = malloc(e2 + 1);
        int32_t *built = malloc((e2 + 1) * sizeof *built); /* nl2's rows before the rebind */
        memcpy(built, nl2.idx, e2 * sizeof *built);
        fol_peri_carry_flags(&s.nl, old, &nl2, want);
        fol_peri_load_positions(&s.p, c.pos);
        cr_assert_eq(fol_peri_rebind(&s.p, &nl2, np, NULL), FOL_OK); /* reorders nl2's rows */
        fol_peri_unbind_flags(&s.p, &nl2, got);
        for (size_t q = 0; q < e2; q++)
            set += want[q] != 0;
        cr_assert_gt(set, e2 / 4, "%zu parts: the comparison saw set flags", (size_t)np);
        cr_assert_lt(set, e2);
        for (size_t j = 0; j < n; j++)
            for (int64_t q = nl2.start[j]; q < nl2.start[j + 1]; q++) {
                int64_t b = nl2.start[j];
                while (built[b] != nl2.idx[q]) /* the entry's place before the rebind */
                    b++;
                cr_assert_lt(b, nl2.start[j + 1]);
                cr_assert_eq(got[q], want[b], "%d parts: row %zu, neighbour %d: flag %u, carried %u",
                             np, j, nl2.idx[q], got[q], want[b]);
            }
        free(built);
        free(want);
        free(got);
        free(rc);
        fol_nlist_free(&nl2);
        free(f);
        free(flag);
        free(old);
        unmake(&s);
        fol_clone_free(&c);
    }
}

/* n cells uniform in a 27 r0 cube, g uniform in [0, 0.26): a loose cloud with bonds of
 * every stretch. */
static void random_cloud(fol_clone *c, size_t n, uint64_t *seed)
{
    fol_clone_init(c, 16, NULL);
    for (size_t j = 0; j < n; j++)
        push(c, 27 * R0 * blob_uniform(seed), 27 * R0 * blob_uniform(seed),
             27 * R0 * blob_uniform(seed), 0.26 * blob_uniform(seed), R0);
}

/* The stiffness bound after a bound force evaluation (fol_peri_bound_stiffness,
 * what the relaxer runs at a list build) equals fol_peri_stiffness with its own pass 1,
 * bitwise, and the flags too; 1 and 2 parts, flags from earlier evaluations. */
Test(peri, stiffness_after_the_bound_pass1_equals_the_reference)
{
    for (int np = 1; np <= 2; np++) {
        uint64_t seed = 60 + (uint64_t)np;
        size_t n = 2600;
        fol_clone c;
        random_cloud(&c, n, &seed);
        setup s;
        make(&s, &c, &MECH);
        size_t entries = (size_t)s.nl.start[n];
        uint8_t *fa = calloc(entries + 1, 1), *fb = calloc(entries + 1, 1);
        double *f = malloc(3 * n * sizeof *f), *ba = malloc(n * sizeof *ba), *bb = malloc(n * sizeof *bb);
        cr_assert_eq(fol_peri_bind(&s.p, &s.nl, fb, np, NULL), FOL_OK);
        for (int step = 0; step < 2; step++) { /* set some flags, then move: bonds join */
            fol_peri_bound_forces(&s.p, c.pos, f);
            for (size_t i = 0; i < 3 * n; i++)
                c.pos[i] += 0.2 * R0 * (blob_uniform(&seed) - 0.5);
        }
        fol_peri_unbind_flags(&s.p, &s.nl, fb);
        fol_peri_load_positions(&s.p, c.pos);
        cr_assert_eq(fol_peri_bind(&s.p, &s.nl, fb, np, NULL), FOL_OK); /* as the relaxer */
        memcpy(fa, fb, entries);
        fol_peri_stiffness(&s.p, c.pos, &s.nl, fa, ba);
        fol_peri_bound_forces(&s.p, c.pos, f);
        fol_peri_unbind_flags(&s.p, &s.nl, fb);
        fol_peri_load_positions(&s.p, c.pos);
        fol_peri_bound_stiffness(&s.p, &s.nl, bb);
        cr_assert_eq(memcmp(fa, fb, entries), 0, "%d parts: flags differ", np);
        cr_assert_eq(memcmp(ba, bb, n * sizeof *ba), 0, "%d parts: bounds differ", np);
        size_t pos = 0;
        for (size_t j = 0; j < n; j++)
            pos += ba[j] > 0.0;
        cr_assert_gt(pos, n / 2);
        free(fa);
        free(fb);
        free(f);
        free(ba);
        free(bb);
        unmake(&s);
        fol_clone_free(&c);
    }
}

/* The mass update after joins (fol_peri_joined_bounds): for every kernel and part count,
 * the rows it lists hold the bounds of a full fol_peri_bound_stiffness (no bond
 * breaks here, so the S it keeps for unmarked rows is theirs), and it lists every row
 * whose flags changed and all of their neighbours. */
Test(peri, joined_bounds_equal_the_full_bound_on_the_rows_they_list)
{
    const char *kernels[] = {"portable", "avx2", "avx512"};
    for (int kn = 0; kn < 3; kn++)
        for (int np = 1; np <= 2; np++) {
            size_t n = 2600;
            fol_clone c;
            uint64_t seed = 70 + (uint64_t)np;
            random_cloud(&c, n, &seed);
            setup s;
            make(&s, &c, &MECH);
            s.p.kernel = fol_peri_kernel_from_name(kernels[kn]); /* the CPU's best if it cannot run it */
            size_t entries = (size_t)s.nl.start[n];
            uint8_t *f0 = calloc(entries + 1, 1), *ff = malloc(entries + 1);
            double *f = malloc(3 * n * sizeof *f), *bj = malloc(n * sizeof *bj), *bf = malloc(n * sizeof *bf);
            int32_t *rows = malloc(n * sizeof *rows);
            cr_assert_eq(fol_peri_bind(&s.p, &s.nl, f0, np, NULL), FOL_OK);
            fol_peri_bound_forces(&s.p, c.pos, f); /* flags from the horizons */
            fol_peri_clear_joined(&s.p);
            fol_peri_unbind_flags(&s.p, &s.nl, f0);
            fol_peri_load_positions(&s.p, c.pos);
            fol_peri_bound_stiffness(&s.p, &s.nl, bf); /* S, as at the relaxer's list build */
            for (size_t j = 0; j < n; j++) /* a few cells move: their bonds join */
                if (blob_uniform(&seed) < 0.03)
                    for (int a = 0; a < 3; a++)
                        c.pos[3 * j + a] += 0.6 * R0 * (blob_uniform(&seed) - 0.5);
            fol_peri_bound_forces(&s.p, c.pos, f); /* pass 1 marks the rows of joined bonds */
            size_t na = fol_peri_joined_bounds(&s.p, &s.nl, c.pos, rows, bj);
            fol_peri_unbind_flags(&s.p, &s.nl, ff);
            fol_peri_load_positions(&s.p, c.pos);
            fol_peri_bound_stiffness(&s.p, &s.nl, bf);
            uint8_t *listed = calloc(n, 1);
            for (size_t i = 0; i < na; i++) {
                size_t j = (size_t)rows[i];
                cr_assert_eq(listed[j], 0, "row %zu listed twice", j);
                listed[j] = 1;
                cr_assert_eq(memcmp(&bj[j], &bf[j], sizeof(double)), 0, "%s, %d parts: row %zu: %.17g vs %.17g",
                             kernels[kn], np, j, bj[j], bf[j]);
            }
            size_t changed = 0;
            for (size_t j = 0; j < n; j++) {
                int64_t q0 = s.nl.start[j], q1 = s.nl.start[j + 1];
                if (!memcmp(f0 + q0, ff + q0, (size_t)(q1 - q0)))
                    continue;
                changed++;
                cr_assert(listed[j], "%s, %d parts: row %zu has a joined bond but is not listed", kernels[kn], np, j);
                for (int64_t q = q0; q < q1; q++)
                    cr_assert(listed[s.nl.idx[q]], "row %zu: neighbour %d not listed", j, s.nl.idx[q]);
            }
            cr_assert_gt(changed, 10, "the test must make bonds join");
            cr_assert_lt(na, n / 2, "only the rows near joined bonds");
            cr_assert_eq(fol_peri_joined_bounds(&s.p, &s.nl, c.pos, rows, bj), 0, "marks are cleared");
            free(listed); free(f0); free(ff); free(f); free(bj); free(bf); free(rows);
            unmake(&s);
            fol_clone_free(&c);
        }
}

Test(peri, bound_kernels_equal_the_reference_bitwise)
{
    for (int kernel = FOL_KERNEL_PORTABLE; kernel <= FOL_KERNEL_AVX512; kernel++) {
        fol_peri probe;
        fol_peri_init(&probe);
        probe.kernel = kernel;
        if (fol_peri_kernel(&probe) != kernel) {
            cr_log_warn("this CPU cannot run the %s kernel: not compared", fol_peri_kernel_name(kernel));
            continue;
        }
        bound_kernel_matches_reference(kernel, MECH.s_max, 5);
        bound_kernel_matches_reference(kernel, 0.02, 6); /* many broken bonds */
    }
}

/* ---- the fictitious-mass bounds against the tangent itself --------------------------------- */

#include <lapacke.h>

/* K = -dF/dy by central differences of fol_peri_forces, the horizons held at those of y
 * (each evaluation starts from the same initialised flags), symmetrised: 3n x 3n. */
static double *fd_tangent(setup *s, const fol_clone *c, const uint8_t *flag0, size_t entries)
{
    size_t n = c->n, m = 3 * n;
    double *K = calloc(m * m, sizeof *K), *y = malloc(m * sizeof *y);
    double *fp = malloc(m * sizeof *fp), *fm = malloc(m * sizeof *fm);
    uint8_t *fl = malloc(entries + 1);
    const double h = 1e-7 * R0;
    memcpy(y, c->pos, m * sizeof *y);
    for (size_t col = 0; col < m; col++) {
        y[col] += h;
        memcpy(fl, flag0, entries);
        fol_peri_forces(&s->p, y, &s->nl, fl, fp);
        y[col] -= 2 * h;
        memcpy(fl, flag0, entries);
        fol_peri_forces(&s->p, y, &s->nl, fl, fm);
        y[col] += h;
        for (size_t row = 0; row < m; row++)
            K[row * m + col] = -(fp[row] - fm[row]) / (2 * h);
    }
    for (size_t a = 0; a < m; a++)
        for (size_t b = a + 1; b < m; b++)
            K[a * m + b] = K[b * m + a] = 0.5 * (K[a * m + b] + K[b * m + a]);
    free(y); free(fp); free(fm); free(fl);
    return K;
}

static int cmp_dbl(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Both mass bounds are upper bounds of the tangent's Gershgorin row sums (so the explicit
 * update with masses SAFETY/4 times them is stable: the largest eigenvalue of M^-1 K, from
 * LAPACK, stays below 4), on a compressed and sheared 3x3 lattice patch with a free
 * surface and random growth; the tangent bound is the tighter, by 2x or more at the median. */
Test(peri, mass_bounds_bound_the_tangent_row_sums_and_keep_the_update_stable)
{
    fol_clone c;
    fol_clone_init(&c, 16, NULL);
    cr_assert_eq(blob_fcc(&c, 90, R0), 0);
    uint64_t seed = 99;
    for (size_t j = 0; j < c.n; j++) {
        c.g[j] = 0.2 * blob_uniform(&seed);
        double *y = c.pos + 3 * j;
        y[0] = 0.93 * y[0] + 0.05 * y[1]; /* compressed along x, sheared */
        for (int a = 0; a < 3; a++)
            y[a] += 0.08 * R0 * (blob_uniform(&seed) - 0.5);
    }
    setup s;
    make(&s, &c, &MECH);
    size_t n = c.n, m = 3 * n, entries = (size_t)s.nl.start[n];
    uint8_t *flag = calloc(entries + 1, 1), *fl = malloc(entries + 1);
    double *f = malloc(m * sizeof *f);
    fol_peri_forces(&s.p, c.pos, &s.nl, flag, f); /* initialise the horizons */
    double *K = fd_tangent(&s, &c, flag, entries);
    double *rows = calloc(n, sizeof *rows), *bound[2], ratio[2][200];
    for (size_t i = 0; i < m; i++) {
        double r = 0.0;
        for (size_t col = 0; col < m; col++)
            r += fabs(K[i * m + col]);
        rows[i / 3] = fmax(rows[i / 3], r);
    }
    const double safety = 1.25;
    for (int mode = 0; mode < 2; mode++) {
        s.p.masses = mode ? FOL_MASSES_TANGENT : FOL_MASSES_BONDS;
        bound[mode] = malloc(n * sizeof *bound[mode]);
        memcpy(fl, flag, entries);
        fol_peri_stiffness(&s.p, c.pos, &s.nl, fl, bound[mode]);
        for (size_t j = 0; j < n; j++) {
            cr_assert_geq(bound[mode][j], rows[j] * (1 - 1e-6), "%s: node %zu: bound %.6g below the row sum %.6g",
                          mode ? "tangent" : "bonds", j, bound[mode][j], rows[j]);
            ratio[mode][j] = bound[mode][j] / rows[j];
        }
        /* lambda_max of M^-1/2 K M^-1/2 with M = safety / 4 bound */
        double *A = malloc(m * m * sizeof *A), *w = malloc(m * sizeof *w);
        for (size_t a = 0; a < m; a++)
            for (size_t b = 0; b < m; b++)
                A[a * m + b] = K[a * m + b] / sqrt(0.25 * safety * bound[mode][a / 3] * 0.25 * safety * bound[mode][b / 3]);
        cr_assert_eq(LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'N', 'U', (lapack_int)m, A, (lapack_int)m, w), 0);
        cr_assert_lt(w[m - 1], 4.0 / safety * (1 + 1e-6), "%s: lambda_max %.4g", mode ? "tangent" : "bonds", w[m - 1]);
        cr_assert_gt(w[m - 1], 0.3, "%s: lambda_max %.4g: the bound is far too loose", mode ? "tangent" : "bonds", w[m - 1]);
        qsort(ratio[mode], n, sizeof(double), cmp_dbl);
        cr_log_info("%s masses: bound / row sum median %.3f, max %.3f; lambda_max(M^-1 K) %.3f\n",
                    mode ? "tangent" : "bonds", ratio[mode][n / 2], ratio[mode][n - 1], w[m - 1]);
        free(A);
        free(w);
    }
    cr_assert_lt(ratio[1][n / 2], 0.5 * ratio[0][n / 2], "tangent %.3f, bonds %.3f", ratio[1][n / 2], ratio[0][n / 2]);
    cr_assert_lt(ratio[1][n / 2], 2.0);
    free(bound[0]); free(bound[1]); free(rows); free(K); free(f); free(flag); free(fl);
    unmake(&s);
    fol_clone_free(&c);
}
