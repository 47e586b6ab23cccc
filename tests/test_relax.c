#include <criterion/criterion.h>
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench/blob.h"
#include "all_pairs.h"
#include "cells/grid.h"
#include "cells/peri.h"
#include "cells/relax.h"

#define R0 1e-5
static const fol_mech_params MECH = {.E = 1e3, .nu = 0.45, .r0 = R0, .delta0 = 1.05, .s_max = 1.15};
static const fol_relax_params RELAX = {.tol = 1e-4, .max_iter = 20000, .on_cap = FOL_CAP_WARN, .skin = 0.5, .path_tol = 1e-2,
                                       .damping = 0.5};

static void push(fol_clone *c, double x, double y, double z, double g)
{
    double p[3] = {x, y, z};
    cr_assert_eq(fol_clone_push(c, p, g, 0.0, R0, 0, -1, -1, 0, NULL, NULL), FOL_OK);
}

/* Independent forces: fresh state and an all-pairs candidate list (3n into f). */
static void forces_all_pairs(const fol_clone *c, double *f)
{
    size_t n = c->n;
    fol_peri p;
    fol_peri_init(&p);
    cr_assert_eq(fol_peri_setup(&p, c, &MECH, NULL), FOL_OK);
    fol_nlist nl;
    all_pairs_list(&nl, n);
    fol_peri_forces(&p, c->pos, &nl, NULL, f);
    all_pairs_free(&nl);
    fol_peri_free(&p);
}

/* Independent residual (max |F_j| / (E r0^2)), and the cells at or above tol. */
static double residual_above(const fol_clone *c, double tol, size_t *above)
{
    size_t n = c->n;
    double *f = malloc(3 * n * sizeof *f), m = 0.0;
    forces_all_pairs(c, f);
    *above = 0;
    for (size_t j = 0; j < n; j++) {
        double r = sqrt(f[3 * j] * f[3 * j] + f[3 * j + 1] * f[3 * j + 1] + f[3 * j + 2] * f[3 * j + 2]) /
                   (MECH.E * R0 * R0);
        m = fmax(m, r);
        *above += !(r < tol);
    }
    free(f);
    return m;
}

static double residual(const fol_clone *c)
{
    size_t above;
    return residual_above(c, INFINITY, &above);
}

static double dist(const fol_clone *c, size_t i, size_t j)
{
    double s = 0;
    for (int a = 0; a < 3; a++)
        s += pow(c->pos[3 * i + a] - c->pos[3 * j + a], 2);
    return sqrt(s);
}

Test(relax, compressed_pair_ends_at_stretch_free_distance)
{
    double gs[2] = {0.0, 0.2};
    for (int t = 0; t < 2; t++) {
        fol_clone c;
        fol_clone_init(&c, 4, NULL);
        double g = gs[t], xi = 2 * (1 + g) * R0;
        push(&c, 0, 0, 0, g);
        push(&c, 0.5 * xi, 0.3 * xi, -0.2 * xi, g);
        fol_relaxer *r;
        cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
        fol_relax_stats st;
        fol_error err;
        cr_assert_eq(fol_relax(r, &c, &MECH, &RELAX, &st, &err), FOL_OK, "%s", err.msg);
        cr_assert_lt(st.residual, RELAX.tol);
        cr_assert_gt(st.iterations, 0);
        cr_assert_eq(st.capped, 0);
        cr_assert_lt(residual(&c), RELAX.tol);
        /* residual = 18 K e dV / (xi^2 E r0^2) < tol bounds |e| */
        cr_assert_lt(fabs(dist(&c, 0, 1) - xi), 1e-5 * xi, "d = %.10g, xi = %.10g", dist(&c, 0, 1), xi);
        fol_relaxer_destroy(r);
        fol_clone_free(&c);
    }
}

Test(relax, stretched_pair_and_coincident_pair)
{
    fol_clone c;
    fol_clone_init(&c, 4, NULL);
    push(&c, 1e-4, 1e-4, 1e-4, 0.1);
    push(&c, 1e-4, 1e-4, 1e-4, 0.1); /* coincident */
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_stats st;
    fol_error err;
    cr_assert_eq(fol_relax(r, &c, &MECH, &RELAX, &st, &err), FOL_OK, "%s", err.msg);
    for (int a = 0; a < 6; a++)
        cr_assert(isfinite(c.pos[a]));
    cr_assert_lt(fabs(dist(&c, 0, 1) - 2.2 * R0), 1e-5 * R0);
    /* separated along x, the documented direction */
    cr_assert_lt(fabs(c.pos[1] - c.pos[4]), 1e-12);
    cr_assert_lt(fabs(c.pos[2] - c.pos[5]), 1e-12);
    /* stretched inside the horizon: pulled together */
    c.pos[3] = c.pos[0] + 2.25 * R0;
    cr_assert_eq(fol_relax(r, &c, &MECH, &RELAX, &st, &err), FOL_OK, "%s", err.msg);
    cr_assert_lt(fabs(dist(&c, 0, 1) - 2.2 * R0), 1e-5 * R0);
    fol_relaxer_destroy(r);
    fol_clone_free(&c);
}

/* Relax until a call starts at equilibrium: then the horizons the relaxer uses at entry
 * (eqn 21 at the current positions) hold an equilibrium below tol.  Returns the calls. */
static int relax_to_fixed_point(fol_relaxer *r, fol_clone *c)
{
    fol_relax_stats st;
    fol_error err;
    for (int call = 1; call <= 20; call++) {
        cr_assert_eq(fol_relax(r, c, &MECH, &RELAX, &st, &err), FOL_OK, "%s", err.msg);
        cr_assert_lt(st.residual, RELAX.tol);
        cr_assert_eq(st.capped, 0);
        if (st.iterations == 0)
            return call;
    }
    cr_assert_fail("no fixed point in 20 relaxations");
    return 0;
}

/* The 3x3x3 block with random growth g in [0, g_max). */
static void random_block(fol_clone *c, uint64_t seed)
{
    fol_clone_init(c, 32, NULL);
    cr_assert_eq(blob_block(c, 3, R0), 0);
    for (size_t j = 0; j < c->n; j++)
        c->g[j] = (cbrt(2.0) - 1) * blob_uniform(&seed);
}

Test(relax, block_with_random_growth_and_a_growth_step)
{
    fol_clone c;
    random_block(&c, 99);
    cr_assert_gt(residual(&c), 1e-2);
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_stats st;
    fol_error err;
    cr_assert_eq(fol_relax(r, &c, &MECH, &RELAX, &st, &err), FOL_OK, "%s", err.msg);
    cr_assert_lt(st.residual, RELAX.tol);
    cr_assert_gt(st.iterations, 10);
    cr_assert_eq(st.capped, 0);
    relax_to_fixed_point(r, &c);
    /* an equilibrium of eqn 23 with the horizons of eqn 21, checked independently */
    cr_assert_lt(residual(&c), RELAX.tol);
    /* ids survive the reordering: the set is still 0..26 */
    int seen[27] = {0};
    for (size_t j = 0; j < c.n; j++)
        seen[c.id[j]]++;
    for (int j = 0; j < 27; j++)
        cr_assert_eq(seen[j], 1);
    /* growth step, warm start */
    for (size_t j = 0; j < c.n; j++)
        c.g[j] += 0.01;
    cr_assert_gt(residual(&c), RELAX.tol);
    relax_to_fixed_point(r, &c);
    cr_assert_lt(residual(&c), RELAX.tol);
    fol_relaxer_destroy(r);
    fol_clone_free(&c);
}

/* relax.damping from far below to Kilic & Madenci's value: tight runs of the block
 * after a growth step land on equilibria of eqn 23 (checked with fresh horizons) within
 * 0.01 r0 of each other, and a loosely relaxed pair, whose one mode oscillates when
 * underdamped, still ends within the distance its force residual allows. */
Test(relax, every_damping_reaches_the_same_equilibrium)
{
    const double damping[] = {0.05, 0.25, 0.5, 1.0};
    double *first = NULL;
    /* the block at an equilibrium, then a growth step: from there every damping should
     * find the same nearby equilibrium (from far away, paths may end in different ones) */
    fol_clone base;
    random_block(&base, 99);
    fol_relax_params rp = RELAX;
    rp.dynamics = FOL_DYNAMICS_ADR; /* damping is ADR's */
    rp.tol = 1e-10;
    rp.max_iter = 200000;
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_stats st;
    fol_error err;
    cr_assert_eq(fol_relax(r, &base, &MECH, &rp, &st, &err), FOL_OK, "%s", err.msg);
    fol_relaxer_destroy(r);
    for (size_t j = 0; j < base.n; j++)
        base.g[j] += 0.01;
    for (int d = 0; d < 4; d++) {
        fol_clone c;
        cr_assert_eq(fol_clone_copy(&c, &base, NULL), FOL_OK);
        rp = RELAX;
        rp.damping = damping[d];
        rp.tol = 1e-10;
        rp.max_iter = 200000;
        cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
        cr_assert_eq(fol_relax(r, &c, &MECH, &rp, &st, &err), FOL_OK, "%s", err.msg);
        cr_assert_eq(st.capped, 0, "damping %g capped", damping[d]);
        cr_assert_lt(residual(&c), 1e-9, "damping %g", damping[d]);
        double *y = calloc(3 * c.n, sizeof *y);
        for (size_t j = 0; j < c.n; j++)
            memcpy(y + 3 * c.id[j], c.pos + 3 * j, 3 * sizeof *y);
        if (!first) {
            first = y;
        } else {
            double dmax = 0.0;
            for (size_t i = 0; i < 3 * c.n; i++)
                dmax = fmax(dmax, fabs(y[i] - first[i]));
            /* not bitwise one equilibrium: a bond that a faster (less damped) path brings
             * inside a horizon stays (sticky flags), so nearby equilibria differ slightly */
            cr_log_info("damping %g lands %.3g r0 from damping %g", damping[d], dmax / R0, damping[0]);
            cr_assert_lt(dmax, 1e-2 * R0, "damping %g lands %.3g r0 from damping %g", damping[d],
                         dmax / R0, damping[0]);
            free(y);
        }
        fol_relaxer_destroy(r);
        fol_clone_free(&c);

        /* the pair: one mode, released from 30 % compression */
        fol_clone pc;
        fol_clone_init(&pc, 4, NULL);
        double xi = 2 * R0;
        push(&pc, 0, 0, 0, 0.0);
        push(&pc, 0.7 * xi, 0, 0, 0.0);
        rp = RELAX;
        rp.damping = damping[d];
        rp.tol = 1e-3;
        cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
        cr_assert_eq(fol_relax(r, &pc, &MECH, &rp, &st, &err), FOL_OK, "%s", err.msg);
        cr_assert_eq(st.capped, 0);
        /* force residual 18 K e dV / (xi^2 E r0^2) < tol: |e| < 2.1e-5 xi at tol 1e-3 */
        cr_assert_lt(fabs(dist(&pc, 0, 1) - xi), 2.1e-5 * xi, "damping %g: d = %.10g, xi = %.10g",
                     damping[d], dist(&pc, 0, 1), xi);
        fol_relaxer_destroy(r);
        fol_clone_free(&pc);
    }
    free(first);
    fol_clone_free(&base);
}

Test(relax, small_skin_rebuilds_lists_mid_relaxation)
{
    uint64_t seed = 31;
    fol_clone c;
    fol_clone_init(&c, 128, NULL);
    cr_assert_eq(blob_fcc(&c, 300, R0), 0);
    for (size_t j = 0; j < c.n; j++)
        c.g[j] = (cbrt(2.0) - 1) * blob_uniform(&seed);
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_params rp = RELAX;
    rp.skin = 0.02;
    fol_relax_stats st;
    fol_error err;
    cr_assert_eq(fol_relax(r, &c, &MECH, &rp, &st, &err), FOL_OK, "%s", err.msg);
    cr_assert_gt(st.rebuilds, 3);
    cr_assert_lt(st.residual, rp.tol);
    cr_assert_eq(st.capped, 0);
    cr_assert_gt(fol_relaxer_bytes(r), 300 * 100);
    fol_relaxer_destroy(r);
    fol_clone_free(&c);
}

Test(relax, single_and_isolated_cells_return_at_once)
{
    fol_clone c;
    fol_clone_init(&c, 4, NULL);
    push(&c, 0, 0, 0, 0.1);
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_stats st = {.iterations = -1, .residual = -1, .capped = -1, .rebuilds = -1};
    cr_assert_eq(fol_relax(r, &c, &MECH, &RELAX, &st, NULL), FOL_OK);
    cr_assert_eq(st.iterations, 0);
    cr_assert_eq(st.residual, 0.0);
    push(&c, 1e-3, 0, 0, 0.1);
    push(&c, 0, -1e-3, 0, 0.1);
    cr_assert_eq(fol_relax(r, &c, &MECH, &RELAX, &st, NULL), FOL_OK);
    cr_assert_eq(st.iterations, 0);
    cr_assert_eq(st.residual, 0.0);
    fol_clone empty;
    fol_clone_init(&empty, 1, NULL);
    cr_assert_eq(fol_relax(r, &empty, &MECH, &RELAX, &st, NULL), FOL_OK);
    fol_clone_free(&empty);
    fol_relaxer_destroy(r);
    fol_clone_free(&c);
}

Test(relax, cap_warns_or_fails_and_bad_input_fails)
{
    uint64_t seed = 4;
    fol_clone c;
    fol_clone_init(&c, 32, NULL);
    cr_assert_eq(blob_block(&c, 3, R0), 0);
    for (size_t j = 0; j < c.n; j++)
        c.g[j] = 0.25 * blob_uniform(&seed);
    fol_clone c2;
    cr_assert_eq(fol_clone_copy(&c2, &c, NULL), FOL_OK);
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_params rp = RELAX;
    rp.max_iter = 3;
    fol_relax_stats st;
    fol_error err;
    cr_assert_eq(fol_relax(r, &c, &MECH, &rp, &st, &err), FOL_OK);
    cr_assert_eq(st.capped, 1);
    cr_assert_eq(st.iterations, 3);
    cr_assert_gt(st.residual, rp.tol);
    rp.on_cap = FOL_CAP_ERROR;
    cr_assert_eq(fol_relax(r, &c2, &MECH, &rp, &st, &err), FOL_ECAP);
    cr_assert(strstr(err.msg, "cap") != NULL, "%s", err.msg);
    rp = RELAX;
    rp.tol = 0;
    cr_assert_eq(fol_relax(r, &c, &MECH, &rp, &st, &err), FOL_EINPUT);
    rp = RELAX;
    rp.skin = -1;
    cr_assert_eq(fol_relax(r, &c, &MECH, &rp, &st, &err), FOL_EINPUT);
    const double bad_damping[] = {0.0, -0.5, 1.5, NAN};
    for (int k = 0; k < 4; k++) {
        rp = RELAX;
        rp.damping = bad_damping[k];
        cr_assert_eq(fol_relax(r, &c, &MECH, &rp, &st, &err), FOL_EINPUT);
        cr_assert(strstr(err.msg, "relax.damping") != NULL, "%s", err.msg);
    }
    fol_mech_params mp = MECH;
    mp.nu = 0.6;
    cr_assert_eq(fol_relax(r, &c, &mp, &RELAX, &st, &err), FOL_EINPUT);
    c.pos[3 * 5 + 1] = NAN;
    long long id = (long long)c.id[5];
    cr_assert_eq(fol_relax(r, &c, &MECH, &RELAX, &st, &err), FOL_ENUMERIC);
    char want[64];
    snprintf(want, sizeof want, "cell %lld", id);
    cr_assert(strstr(err.msg, want) != NULL, "%s", err.msg);
    fol_relaxer_destroy(r);
    fol_clone_free(&c);
    fol_clone_free(&c2);
}

static void random_blob(fol_clone *c, size_t n, uint64_t seed)
{
    fol_clone_init(c, 16, NULL);
    cr_assert_eq(blob_fcc(c, n, R0), 0);
    for (size_t j = 0; j < c->n; j++)
        c->g[j] = (cbrt(2.0) - 1) * blob_uniform(&seed);
}

/* Also on 3 threads (oversubscribed here): the list is bound in one part per thread, and
 * a middle part has ghosts on both sides. */
Test(relax, one_and_two_threads_bitwise_identical_at_1e4_cells)
{
    fol_clone a, b, c;
    random_blob(&a, 10000, 2024);
    cr_assert_eq(fol_clone_copy(&b, &a, NULL), FOL_OK);
    cr_assert_eq(fol_clone_copy(&c, &a, NULL), FOL_OK);
    fol_relax_params rp = RELAX;
    rp.max_iter = 120; /* bounded time; identity must hold whether or not it converges */
    fol_relaxer *r1, *r2, *r3;
    cr_assert_eq(fol_relaxer_create(&r1, NULL), FOL_OK);
    cr_assert_eq(fol_relaxer_create(&r2, NULL), FOL_OK);
    cr_assert_eq(fol_relaxer_create(&r3, NULL), FOL_OK);
    fol_relax_stats s1, s2, s3;
    fol_error err;
    omp_set_num_threads(1);
    cr_assert_eq(fol_relax(r1, &a, &MECH, &rp, &s1, &err), FOL_OK, "%s", err.msg);
    omp_set_num_threads(2);
    cr_assert_eq(fol_relax(r2, &b, &MECH, &rp, &s2, &err), FOL_OK, "%s", err.msg);
    omp_set_num_threads(3);
    cr_assert_eq(fol_relax(r3, &c, &MECH, &rp, &s3, &err), FOL_OK, "%s", err.msg);
    omp_set_num_threads(2);
    cr_assert_eq(s1.iterations, s2.iterations);
    cr_assert_eq(s1.rebuilds, s2.rebuilds);
    cr_assert_eq(s1.residual, s2.residual);
    cr_assert_eq(s1.iterations, s3.iterations);
    cr_assert_eq(s1.rebuilds, s3.rebuilds);
    cr_assert_eq(s1.residual, s3.residual);
    cr_assert_gt(s1.iterations, 10);
    cr_assert_geq(s1.rebuilds, 2, "parts rebuilt during the relaxation");
    cr_assert_eq(memcmp(a.id, b.id, a.n * sizeof *a.id), 0);
    cr_assert_eq(memcmp(a.pos, b.pos, 3 * a.n * sizeof *a.pos), 0);
    cr_assert_eq(memcmp(a.id, c.id, a.n * sizeof *a.id), 0);
    cr_assert_eq(memcmp(a.pos, c.pos, 3 * a.n * sizeof *a.pos), 0);
    fol_relaxer_destroy(r1);
    fol_relaxer_destroy(r2);
    fol_relaxer_destroy(r3);
    fol_clone_free(&a);
    fol_clone_free(&b);
    fol_clone_free(&c);
}

Test(relax, inside_an_outer_parallel_region)
{
    /* Ensembles relax clones on OpenMP threads: each call must still be exact. */
    fol_clone ref, c[2];
    random_blob(&ref, 2500, 77);
    for (int i = 0; i < 2; i++)
        cr_assert_eq(fol_clone_copy(&c[i], &ref, NULL), FOL_OK);
    fol_relax_params rp = RELAX;
    rp.max_iter = 100;
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_stats st;
    omp_set_num_threads(2);
    cr_assert_eq(fol_relax(r, &ref, &MECH, &rp, &st, NULL), FOL_OK);
    int rcs[2] = {-1, -1};
#pragma omp parallel for num_threads(2) schedule(static)
    for (int i = 0; i < 2; i++) {
        fol_relaxer *ri;
        fol_relax_stats si;
        if (fol_relaxer_create(&ri, NULL) == FOL_OK) {
            rcs[i] = fol_relax(ri, &c[i], &MECH, &rp, &si, NULL);
            fol_relaxer_destroy(ri);
        }
    }
    for (int i = 0; i < 2; i++) {
        cr_assert_eq(rcs[i], FOL_OK);
        cr_assert_eq(memcmp(c[i].pos, ref.pos, 3 * ref.n * sizeof *ref.pos), 0);
        fol_clone_free(&c[i]);
    }
    fol_relaxer_destroy(r);
    fol_clone_free(&ref);
}

Test(relax, portable_and_vector_kernels_relax_bitwise_alike)
{
    /* The kernel is chosen at run time (peri_bound.c); all must walk the same path,
     * through list rebuilds (small skin) and bonds joining. */
    fol_clone start, a, b;
    random_blob(&start, 3000, 99);
    cr_assert_eq(fol_clone_copy(&a, &start, NULL), FOL_OK);
    fol_relax_params rp = RELAX;
    rp.max_iter = 300;
    rp.skin = 0.05;
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_stats s1, s2;
    fol_error err;
    rp.kernel = FOL_KERNEL_PORTABLE;
    cr_assert_eq(fol_relax(r, &a, &MECH, &rp, &s1, &err), FOL_OK, "%s", err.msg);
    cr_assert_gt(s1.rebuilds, 2);
    cr_assert_gt(s1.remasses, 0, "the kernels must be compared through bonds joining");
    const char *other[] = {"avx2", "avx512"};
    for (int k = 0; k < 2; k++) {
        rp.kernel = fol_peri_kernel_from_name(other[k]); /* the CPU's best if it cannot run this one */
        cr_assert_eq(fol_clone_copy(&b, &start, NULL), FOL_OK);
        cr_assert_eq(fol_relax(r, &b, &MECH, &rp, &s2, &err), FOL_OK, "%s", err.msg);
        cr_assert_eq(s1.iterations, s2.iterations, "%s", other[k]);
        cr_assert_eq(s1.rebuilds, s2.rebuilds, "%s", other[k]);
        cr_assert_eq(s1.remasses, s2.remasses, "%s: bonds joined differently", other[k]);
        cr_assert_eq(s1.residual, s2.residual, "%s", other[k]);
        cr_assert_eq(memcmp(a.id, b.id, a.n * sizeof *a.id), 0, "%s", other[k]);
        cr_assert_eq(memcmp(a.pos, b.pos, 3 * a.n * sizeof *a.pos), 0, "%s", other[k]);
        fol_clone_free(&b);
    }
    fol_relaxer_destroy(r);
    fol_clone_free(&a);
    fol_clone_free(&start);
}

/* ---- the relaxation's levers: tangent masses and the share stopping rule ----------------- */

/* Tangent masses reach the same tolerance in fewer iterations than bond masses, bitwise
 * alike on 1 and 2 threads.  (An independent evaluation cannot check the residual here: it
 * would take the horizons of eqn 21 at the final positions, not the sticky ones.) */
Test(relax, tangent_masses_converge_faster_and_bitwise_for_any_thread_count)
{
    fol_clone start, c[3];
    random_blob(&start, 4000, 7);
    fol_relax_stats st[3];
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    for (int k = 0; k < 3; k++) {
        fol_relax_params rp = RELAX;
        rp.masses = k ? FOL_MASSES_TANGENT : FOL_MASSES_BONDS;
        omp_set_num_threads(k == 2 ? 1 : 2);
        cr_assert_eq(fol_clone_copy(&c[k], &start, NULL), FOL_OK);
        fol_error err;
        cr_assert_eq(fol_relax(r, &c[k], &MECH, &rp, &st[k], &err), FOL_OK, "%s", err.msg);
        cr_assert_lt(st[k].residual, RELAX.tol);
        cr_assert_eq(st[k].capped, 0);
    }
    omp_set_num_threads(2);
    cr_assert_lt(st[1].iterations, 0.9 * st[0].iterations, "tangent %d, bonds %d", st[1].iterations, st[0].iterations);
    cr_assert_eq(st[1].iterations, st[2].iterations);
    cr_assert_eq(memcmp(c[1].pos, c[2].pos, 3 * start.n * sizeof *start.pos), 0, "1 and 2 threads differ");
    for (int k = 0; k < 3; k++)
        fol_clone_free(&c[k]);
    fol_clone_free(&start);
    fol_relaxer_destroy(r);
}

/* With stop_share the relaxation ends sooner, with its residual between tol and stop_ceiling
 * tol; a share below one cell is the strict rule, bit for bit; a share past the range is
 * refused. */
Test(relax, stop_share_ends_sooner_below_the_ceiling)
{
    fol_clone start, c[3];
    random_blob(&start, 4000, 11);
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_stats st[3];
    const double share[3] = {0.0, 0.9 / 4000, 0.01};
    for (int k = 0; k < 3; k++) {
        fol_relax_params rp = RELAX;
        rp.stop_share = share[k];
        rp.stop_ceiling = 10;
        cr_assert_eq(fol_clone_copy(&c[k], &start, NULL), FOL_OK);
        cr_assert_eq(fol_relax(r, &c[k], &MECH, &rp, &st[k], NULL), FOL_OK);
    }
    cr_assert_lt(st[0].residual, RELAX.tol);
    cr_assert_eq(st[1].iterations, st[0].iterations);
    cr_assert_eq(memcmp(c[0].pos, c[1].pos, 3 * start.n * sizeof *start.pos), 0);
    cr_assert_lt(st[2].iterations, st[0].iterations);
    cr_assert_geq(st[2].residual, RELAX.tol, "the rule must have stopped it early");
    cr_assert_lt(st[2].residual, 10 * RELAX.tol);
    fol_relax_params rp = RELAX;
    rp.stop_share = 0.02;
    fol_error err;
    cr_assert_eq(fol_relax(r, &c[2], &MECH, &rp, &st[2], &err), FOL_EINPUT);
    cr_assert(strstr(err.msg, "stop_share"), "%s", err.msg);
    for (int k = 0; k < 3; k++)
        fol_clone_free(&c[k]);
    fol_clone_free(&start);
    fol_relaxer_destroy(r);
}

/* ---- the join rules (relax.joins) and the refresh (relax.refresh) ------------------------ */

/* Every kernel applies the join rules alike: the same path, bit for bit, through list
 * rebuilds and (contact) bonds joining; none lets no bond join. */
Test(relax, join_rules_relax_bitwise_alike_in_every_kernel)
{
    fol_clone start, a, b;
    random_blob(&start, 2000, 99);
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    int joined[3] = {0};
    for (int rule = FOL_JOINS_HORIZON; rule <= FOL_JOINS_NONE; rule++) {
        fol_relax_params rp = RELAX;
        rp.dynamics = FOL_DYNAMICS_ADR; /* joins at every iteration (the overdamped motion only
                                         * at step ends; its kernels: the test above) */
        rp.max_iter = 200;
        rp.skin = 0.05;
        rp.joins = rule;
        rp.kernel = FOL_KERNEL_PORTABLE;
        fol_relax_stats s1, s2;
        fol_error err;
        cr_assert_eq(fol_clone_copy(&a, &start, NULL), FOL_OK);
        cr_assert_eq(fol_relax(r, &a, &MECH, &rp, &s1, &err), FOL_OK, "%s", err.msg);
        cr_assert_gt(s1.rebuilds, 2);
        joined[rule] = s1.remasses;
        const char *other[] = {"avx2", "avx512"};
        for (int k = 0; k < 2; k++) {
            rp.kernel = fol_peri_kernel_from_name(other[k]);
            cr_assert_eq(fol_clone_copy(&b, &start, NULL), FOL_OK);
            cr_assert_eq(fol_relax(r, &b, &MECH, &rp, &s2, &err), FOL_OK, "%s", err.msg);
            cr_assert_eq(s1.iterations, s2.iterations, "rule %d, %s", rule, other[k]);
            cr_assert_eq(s1.remasses, s2.remasses, "rule %d, %s: bonds joined differently", rule, other[k]);
            cr_assert_eq(s1.changed, s2.changed, "rule %d, %s", rule, other[k]);
            cr_assert_eq(memcmp(a.pos, b.pos, 3 * a.n * sizeof *a.pos), 0, "rule %d, %s", rule, other[k]);
            fol_clone_free(&b);
        }
        fol_clone_free(&a);
    }
    cr_assert_gt(joined[FOL_JOINS_CONTACT], 0, "contact must be compared through bonds joining");
    cr_assert_eq(joined[FOL_JOINS_NONE], 0);
    fol_relaxer_destroy(r);
    fol_clone_free(&start);
}

/* relax.refresh relaxes again from eqn 21's horizons at the relaxed positions: fewer
 * bonds then differ from those horizons than after one relaxation (whose state is not an
 * equilibrium of eqn 21: an independent evaluation without flags is far above tol), and a
 * refresh that stops short of none says so (refreshes at the cap, changed > 0: on packed
 * blobs it does, doc/validity.md).  Bitwise alike on 1 and 2 threads. */
Test(relax, refresh_reduces_the_bonds_off_eqn21_for_any_thread_count)
{
    fol_clone start, c[3];
    random_blob(&start, 2000, 5);
    fol_relax_stats st[3];
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    const int cap = 6;
    for (int k = 0; k < 3; k++) {
        fol_relax_params rp = RELAX;
        rp.refresh = k ? cap : 0;
        rp.max_iter = 100000;
        omp_set_num_threads(k == 2 ? 1 : 2);
        cr_assert_eq(fol_clone_copy(&c[k], &start, NULL), FOL_OK);
        fol_error err;
        cr_assert_eq(fol_relax(r, &c[k], &MECH, &rp, &st[k], &err), FOL_OK, "%s", err.msg);
        cr_assert_eq(st[k].capped, 0);
        cr_assert_lt(st[k].residual, RELAX.tol);
    }
    omp_set_num_threads(2);
    size_t above;
    double res0 = residual_above(&c[0], RELAX.tol, &above);
    cr_log_info("no refresh: %d bonds differ from eqn 21's, its residual %.3g (%zu cells above tol); "
                "%d refreshes: %d differ", st[0].changed, res0, above, st[1].refreshes, st[1].changed);
    cr_assert_eq(st[0].refreshes, 0);
    cr_assert_gt(st[0].changed, 0, "the test needs a state whose sticky bonds differ");
    cr_assert_geq(res0, RELAX.tol);
    cr_assert_gt(st[1].refreshes, 0);
    cr_assert(st[1].changed == 0 || st[1].refreshes == cap, "stopped early at %d refreshes with %d bonds off",
              st[1].refreshes, st[1].changed);
    cr_assert_lt(st[1].changed, st[0].changed);
    if (st[1].changed == 0)
        cr_assert_lt(residual_above(&c[1], RELAX.tol, &above), RELAX.tol);
    cr_assert_eq(st[1].iterations, st[2].iterations);
    cr_assert_eq(st[1].changed, st[2].changed);
    cr_assert_eq(memcmp(c[1].pos, c[2].pos, 3 * start.n * sizeof *start.pos), 0, "1 and 2 threads differ");
    for (int k = 0; k < 3; k++)
        fol_clone_free(&c[k]);
    fol_clone_free(&start);
    fol_relaxer_destroy(r);
}
