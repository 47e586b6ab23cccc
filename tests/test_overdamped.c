/* The overdamped motion of the cells (relax.dynamics = overdamped): where a relaxation
 * ends is the end of zeta_j dy_j/dt = F_j, zeta_j = zeta0 (1 + g_j) r_j, whatever
 * integrates it.  Checked against an independent integration of that motion (explicit
 * Euler at a small step on all pairs, written here), against its invariant (the
 * drag-weighted centroid: the forces sum to zero), between the two integrators and along
 * the refinement of relax.path_tol; ADR, whose momentum and masses pick another end, fails
 * the same checks (so they can fail). */
#include <criterion/criterion.h>
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "bench/blob.h"
#include "all_pairs.h"
#include "cells/grid.h"
#include "cells/peri.h"
#include "cells/relax.h"
#include "folia/ensemble.h"
#include "folia/scene.h"

#define R0 1e-5
static const fol_mech_params MECH = {.E = 1e3, .nu = 0.45, .r0 = R0, .delta0 = 1.05, .s_max = 1.15};
static const fol_relax_params OD = {.dynamics = FOL_DYNAMICS_OVERDAMPED, .integrator = FOL_INTEGRATOR_RKC,
                                    .path_tol = 1e-2, .tol = 1e-9, .max_iter = 2000000,
                                    .on_cap = FOL_CAP_ERROR, .skin = 0.5, .damping = 0.5};

static void push(fol_clone *c, double x, double y, double z, double g)
{
    double p[3] = {x, y, z};
    cr_assert_eq(fol_clone_push(c, p, g, 0.0, R0, 0, -1, -1, 0, NULL, NULL), FOL_OK);
}

static fol_clone relaxed(const fol_clone *start, fol_relax_params rp)
{
    fol_clone c;
    cr_assert_eq(fol_clone_copy(&c, start, NULL), FOL_OK);
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_stats st;
    fol_error e = {0};
    cr_assert_eq(fol_relax(r, &c, &MECH, &rp, &st, &e), FOL_OK, "%s", e.msg);
    cr_assert_lt(st.residual, rp.tol);
    fol_relaxer_destroy(r);
    return c;
}

/* Position of the cell with id `id` (the relaxer reorders cells). */
static const double *by_id(const fol_clone *c, int64_t id)
{
    for (size_t j = 0; j < c->n; j++)
        if (c->id[j] == id)
            return c->pos + 3 * j;
    cr_assert_fail("no cell %lld", (long long)id);
    return NULL;
}

static double gap(const fol_clone *a, const fol_clone *b)
{
    double m = 0.0;
    for (size_t j = 0; j < a->n; j++) {
        const double *q = by_id(b, a->id[j]);
        m = fmax(m, sqrt(pow(a->pos[3 * j] - q[0], 2) + pow(a->pos[3 * j + 1] - q[1], 2) +
                         pow(a->pos[3 * j + 2] - q[2], 2)));
    }
    return m / R0;
}

/* The motion integrated independently: explicit Euler on all pairs, horizons of eqn 21
 * at every evaluation (no pair enters or leaves one in these tests), step 0.05 of the
 * stability bound, to a residual of 1e-11. */
static void integrate_motion(fol_clone *c)
{
    size_t n = c->n;
    fol_peri p;
    fol_peri_init(&p);
    cr_assert_eq(fol_peri_setup(&p, c, &MECH, NULL), FOL_OK);
    fol_nlist nl;
    all_pairs_list(&nl, n);
    double *f = malloc(3 * n * sizeof *f), *bound = malloc(n * sizeof *bound);
    fol_peri_stiffness(&p, c->pos, &nl, NULL, bound);
    double rho = 0.0;
    for (size_t j = 0; j < n; j++)
        rho = fmax(rho, bound[j] / (MECH.E * (1 + c->g[j]) * c->radius[j]));
    double dt = 0.05 / rho;
    for (long it = 0;; it++) {
        fol_peri_forces(&p, c->pos, &nl, NULL, f);
        double fbig = 0.0;
        for (size_t j = 0; j < n; j++) {
            double mob = 1.0 / (MECH.E * (1 + c->g[j]) * c->radius[j]);
            fbig = fmax(fbig, sqrt(f[3 * j] * f[3 * j] + f[3 * j + 1] * f[3 * j + 1] + f[3 * j + 2] * f[3 * j + 2]));
            for (int a = 0; a < 3; a++)
                c->pos[3 * j + a] += dt * mob * f[3 * j + a];
        }
        if (fbig / (MECH.E * R0 * R0) < 1e-11)
            break;
        cr_assert_lt(it, 50000000, "the reference did not converge");
    }
    free(f);
    free(bound);
    all_pairs_free(&nl);
    fol_peri_free(&p);
}

/* A compressed pair A-B pushes apart along x; C, held only by its bond to B (at its
 * stretch-free distance, along y), is free to swing about B: the motion moves it only
 * along that bond, as B drags it.  The relaxation must end where the motion does; ADR's
 * momentum swings C along the zero-force direction and ends elsewhere. */
Test(overdamped, a_cell_held_by_one_bond_does_not_swing_along_its_zero_force_direction)
{
    fol_clone start;
    fol_clone_init(&start, 4, NULL);
    double xi = 2 * R0;
    push(&start, 0, 0, 0, 0);            /* A */
    push(&start, 0.8 * xi, 0, 0, 0);     /* B */
    push(&start, 0.8 * xi, xi, 0, 0);    /* C: 1.28 xi from A, beyond A's horizon (1.05 xi) */
    fol_clone exact;
    cr_assert_eq(fol_clone_copy(&exact, &start, NULL), FOL_OK);
    integrate_motion(&exact);
    const double *ce = by_id(&exact, 2), *be = by_id(&exact, 1);
    double swing_exact = atan2(ce[0] - be[0], ce[1] - be[1]); /* C's angle about B */
    cr_assert_gt(fabs(swing_exact), 1e-3, "B drags C: the bond turns (%g rad)", swing_exact);
    fol_relax_params euler = OD;
    euler.integrator = FOL_INTEGRATOR_EULER;
    fol_relax_params adr = OD;
    adr.dynamics = FOL_DYNAMICS_ADR;
    struct { const char *name; fol_relax_params rp; double bound; } way[] = {
        {"rkc", OD, 5e-3}, {"euler", euler, 5e-3}, {"adr", adr, -1}};
    for (int w = 0; w < 3; w++) {
        fol_clone c = relaxed(&start, way[w].rp);
        const double *cc = by_id(&c, 2), *bc = by_id(&c, 1);
        double swing = atan2(cc[0] - bc[0], cc[1] - bc[1]);
        double miss = fabs(swing - swing_exact) / fabs(swing_exact), g = gap(&c, &exact);
        cr_log_info("%s: C turned %.6g rad about B (motion: %.6g), off by %.3g of it; cells %.3g r0 off",
                    way[w].name, swing, swing_exact, miss, g);
        if (way[w].bound > 0) {
            cr_assert_lt(miss, way[w].bound, "%s: C swung %.3g of the motion's turn off it", way[w].name, miss);
            cr_assert_lt(g, 1e-3, "%s: %.3g r0 from the motion's end", way[w].name, g);
        } else {
            cr_assert_gt(miss, 0.05, "ADR's momentum should swing C (off by %.3g)", miss);
        }
        fol_clone_free(&c);
    }
    fol_clone_free(&exact);
    fol_clone_free(&start);
}

/* The forces sum to zero (action and reaction, eqn 23), so the motion keeps the
 * drag-weighted centroid sum_j zeta_j y_j: every overdamped integrator, its settling phase
 * included, moves cells by mobility times sums of forces and keeps it to rounding.  ADR
 * keeps the mass-weighted one instead, with masses from the stiffness, not the drag. */
Test(overdamped, the_drag_weighted_centroid_is_kept)
{
    fol_clone start;
    fol_clone_init(&start, 32, NULL);
    cr_assert_eq(blob_block(&start, 3, R0), 0);
    uint64_t seed = 7;
    for (size_t j = 0; j < start.n; j++) {
        start.g[j] = (cbrt(2.0) - 1) * blob_uniform(&seed);
        for (int a = 0; a < 3; a++)
            start.pos[3 * j + a] *= 0.9; /* compressed: far from equilibrium */
    }
    fol_relax_params euler = OD, adr = OD;
    euler.integrator = FOL_INTEGRATOR_EULER;
    adr.dynamics = FOL_DYNAMICS_ADR;
    const fol_relax_params *way[] = {&OD, &euler, &adr};
    for (int w = 0; w < 3; w++) {
        fol_relax_params rp = *way[w];
        rp.tol = 1e-6;
        fol_clone c = relaxed(&start, rp);
        double c0[3] = {0}, c1[3] = {0}, z0 = 0, z1 = 0, move = gap(&c, &start), d = 0;
        for (size_t j = 0; j < start.n; j++) {
            double zs = (1 + start.g[j]) * start.radius[j], zc = (1 + c.g[j]) * c.radius[j];
            z0 += zs;
            z1 += zc;
            for (int a = 0; a < 3; a++) {
                c0[a] += zs * start.pos[3 * j + a];
                c1[a] += zc * c.pos[3 * j + a];
            }
        }
        for (int a = 0; a < 3; a++)
            d = fmax(d, fabs(c1[a] / z1 - c0[a] / z0) / R0);
        cr_log_info("way %d: drag-weighted centroid moved %.3g r0 (cells up to %.3g r0)", w, d, move);
        cr_assert_gt(move, 0.1, "the block relaxed");
        if (w < 2)
            cr_assert_lt(d, 1e-12, "way %d moved the drag-weighted centroid by %.3g r0", w, d);
        else
            cr_assert_gt(d, 1e-6, "ADR should move it (its masses are not the drag)");
        fol_clone_free(&c);
    }
    fol_clone_free(&start);
}

/* One state, two integrators of different families, and path_tol refined 16-fold: one
 * end.  The random grown block relaxed from far away (joins and all) against explicit
 * Euler; the bound is measured (doc/validity.md): RKC at the default path_tol lands within
 * 1e-3 r0 of Euler.  ADR with bond and with tangent masses lands farther apart. */
Test(overdamped, integrators_and_path_tol_end_in_the_same_state, .timeout = 120)
{
    fol_clone start;
    fol_clone_init(&start, 32, NULL);
    cr_assert_eq(blob_block(&start, 3, R0), 0);
    uint64_t seed = 99;
    for (size_t j = 0; j < start.n; j++)
        start.g[j] = (cbrt(2.0) - 1) * blob_uniform(&seed);
    fol_relax_params euler = OD;
    euler.integrator = FOL_INTEGRATOR_EULER;
    euler.path_tol = 6.25e-4; /* a sixteenth of the stability bound */
    fol_clone ref = relaxed(&start, euler);
    double prev = INFINITY, at_default = 0.0;
    const double pt[] = {4e-2, 1e-2, 2.5e-3};
    for (int i = 0; i < 3; i++) {
        fol_relax_params rp = OD;
        rp.path_tol = pt[i];
        fol_clone c = relaxed(&start, rp);
        double g = gap(&c, &ref);
        cr_log_info("rkc at path_tol %g: %.3g r0 from euler", pt[i], g);
        if (pt[i] == 1e-2)
            at_default = g;
        cr_assert_lt(g, 2e-3, "path_tol %g: %.3g r0 from euler", pt[i], g);
        cr_assert_lt(g, prev, "refining path_tol to %g did not come closer to euler (%.3g r0)", pt[i], g);
        prev = g;
        fol_clone_free(&c);
    }
    /* relax.calm_steps: settling from a residual of 1 once the bonds stop joining lands
     * about as close (measured below); the bound: 2e-3 r0 */
    for (int k = 1; k <= 3; k += 2) {
        fol_relax_params rp = OD;
        rp.calm_steps = k;
        fol_clone c = relaxed(&start, rp);
        double g = gap(&c, &ref);
        cr_log_info("rkc, calm_steps %d: %.3g r0 from euler", k, g);
        cr_assert_lt(g, 2e-3, "calm_steps %d: %.3g r0 from euler", k, g);
        fol_clone_free(&c);
    }
    fol_relax_params bonds = OD, tangent = OD;
    bonds.dynamics = tangent.dynamics = FOL_DYNAMICS_ADR;
    tangent.masses = FOL_MASSES_TANGENT;
    fol_clone a = relaxed(&start, bonds), b = relaxed(&start, tangent);
    double gb = gap(&a, &ref), gab = gap(&a, &b);
    cr_log_info("adr: bonds %.3g r0 from euler, %.3g r0 from tangent masses", gb, gab);
    cr_assert_gt(gab, 10 * at_default, "ADR's two masses should end apart (%.3g r0)", gab);
    fol_clone_free(&a);
    fol_clone_free(&b);
    fol_clone_free(&ref);
    fol_clone_free(&start);
}

/* The knob converges on an ensemble: 16 clones (3x3x3 blocks to doubling, kappa 4), the
 * mean final F_11, F_22, F_33 at path_tol 0.04 and 0.01 against 0.0025 (the reference
 * preset), same seed.  Measured: 1.8e-3 at 0.04, 6.6e-4 at 0.01 (the bound: 2e-3). */
static void mean_F(double path_tol, double F[3], double *cells)
{
    char text[512];
    snprintf(text, sizeof text,
             "[scene]\nstages = cells, fit\nseed = 3\n[cells]\ninitial = block\nkappa = 4\n"
             "clones = 16\nstop_factor = 2\n[relax]\npath_tol = %g\ncalm_steps = 0\n", path_tol);
    fol_scene sc;
    fol_error e = {0};
    cr_assert_eq(fol_scene_parse(&sc, text, "knob", NULL, 0, &e), FOL_OK, "%s", e.msg);
    fol_ensemble ens;
    cr_assert_eq(fol_ensemble_run(&sc.p, 0, NULL, &ens, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(fol_ensemble_summarise(&ens, NULL, &e), FOL_OK, "%s", e.msg);
    for (int a = 0; a < 3; a++)
        F[a] = ens.stats.final_F_mean[4 * a];
    *cells = ens.stats.final_cells_mean;
    fol_ensemble_free(&ens);
    fol_scene_free(&sc);
}

Test(overdamped, refining_path_tol_converges_on_an_ensemble, .timeout = 120)
{
    double ref[3], cells;
    mean_F(2.5e-3, ref, &cells);
    cr_assert_gt(cells, 50);
    double prev = INFINITY;
    const double pt[] = {4e-2, 1e-2};
    for (int i = 0; i < 2; i++) {
        double F[3], d = 0.0;
        mean_F(pt[i], F, &cells);
        for (int a = 0; a < 3; a++)
            d = fmax(d, fabs(F[a] - ref[a]));
        cr_log_info("path_tol %g: mean F_ii within %.3g of path_tol 0.0025", pt[i], d);
        if (pt[i] == 1e-2)
            cr_assert_lt(d, 2e-3, "path_tol 0.01: mean F off by %.3g", d);
        cr_assert_lt(d, prev, "path_tol %g: %.3g, no closer than at the looser setting", pt[i], d);
        prev = d;
    }
}

/* The path, the settling and Euler run in a team of threads above 2 048 cells: one, two
 * and three threads end bitwise alike (3 000 grown cells of a packed blob, from far away). */
Test(overdamped, path_settling_and_euler_bitwise_for_any_thread_count, .timeout = 120)
{
    fol_clone start;
    fol_clone_init(&start, 16, NULL);
    cr_assert_eq(blob_fcc(&start, 3000, R0), 0);
    uint64_t seed = 5;
    for (size_t j = 0; j < start.n; j++)
        start.g[j] = (cbrt(2.0) - 1) * blob_uniform(&seed);
    for (int way = 0; way < 3; way++) { /* rkc, rkc settling early (calm_steps), euler */
        int integrator = way == 2 ? FOL_INTEGRATOR_EULER : FOL_INTEGRATOR_RKC;
        fol_relax_params rp = OD;
        rp.tol = 1e-4;
        rp.integrator = integrator;
        rp.calm_steps = way == 1 ? 3 : 0;
        rp.max_iter = integrator == FOL_INTEGRATOR_EULER ? 400 : 200000; /* Euler: bounded time */
        rp.on_cap = FOL_CAP_WARN;
        fol_clone c[3];
        fol_relax_stats st[3];
        for (int t = 0; t < 3; t++) {
            cr_assert_eq(fol_clone_copy(&c[t], &start, NULL), FOL_OK);
            fol_relaxer *r;
            cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
            fol_error e = {0};
            omp_set_num_threads(t + 1);
            cr_assert_eq(fol_relax(r, &c[t], &MECH, &rp, &st[t], &e), FOL_OK, "%s", e.msg);
            fol_relaxer_destroy(r);
        }
        omp_set_num_threads(2);
        cr_log_info("way %d: %d force evaluations (%d settling), residual %.3g, %d rebuilds", way,
                    st[0].iterations, st[0].settle_iterations, st[0].residual, st[0].rebuilds);
        if (integrator == FOL_INTEGRATOR_RKC) {
            cr_assert_lt(st[0].residual, rp.tol, "the relaxation ends settled");
            cr_assert_gt(st[0].settle_iterations, 0, "way %d settled", way);
        }
        cr_assert_gt(st[0].rebuilds, 1, "lists rebuilt on the way");
        for (int t = 1; t < 3; t++) {
            cr_assert_eq(st[t].iterations, st[0].iterations, "%d threads", t + 1);
            cr_assert_eq(st[t].residual, st[0].residual, "%d threads", t + 1);
            cr_assert_eq(memcmp(c[t].id, c[0].id, c[0].n * sizeof *c[0].id), 0);
            cr_assert_eq(memcmp(c[t].pos, c[0].pos, 3 * c[0].n * sizeof *c[0].pos), 0, "%d threads", t + 1);
        }
        for (int t = 0; t < 3; t++)
            fol_clone_free(&c[t]);
    }
    fol_clone_free(&start);
}
