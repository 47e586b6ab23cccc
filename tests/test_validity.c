/* validity: a relaxed clone is a physically admissible equilibrium (doc/validity.md).
 * Regression cases of cells thrown out of their clones by the relaxation (issue 17), the
 * detection of a detached cell, and the quality flags that keep flagged clones out of
 * the F statistics. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "folia/ensemble.h"
#include "cells/peri.h"
#include "folia/quality.h"
#include "cells/relax.h"
#include "folia/scene.h"
#include "folia/sim.h"

/* Largest over cells of (distance to the nearest cell) / (sum of the two radii (1+g) r),
 * by brute force: 1 at contact; the ejected cells of issue 17 reached 13 to 64. */
static double worst_gap(const fol_clone *c)
{
    double worst = 0.0;
    for (size_t j = 0; j < c->n; j++) {
        double best = INFINITY, ratio = 0.0;
        for (size_t k = 0; k < c->n; k++) {
            if (k == j)
                continue;
            double s = 0.0;
            for (int a = 0; a < 3; a++)
                s += pow(c->pos[3 * j + a] - c->pos[3 * k + a], 2);
            double d = sqrt(s);
            if (d < best) {
                best = d;
                ratio = d / ((1 + c->g[j]) * c->radius[j] + (1 + c->g[k]) * c->radius[k]);
            }
        }
        if (c->n > 1 && ratio > worst)
            worst = ratio;
    }
    return worst;
}

static fol_params cells_params(void)
{
    fol_params p;
    fol_params_defaults(&p);
    p.stages = FOL_STAGE_CELLS;
    return p;
}

/* `folia run fig5-clones.ini --set cells.kappa=0 --set cells.stop_cells=40`: before the
 * fix, cell 43 moved 309 um (31 r0) in the growth relaxation of step 161, reported as
 * converged, and ended 32 r0 from every other cell. */
Test(validity, fig5_kappa0_clone_keeps_every_cell)
{
    fol_params p = cells_params();
    p.cells.kappa[0] = 0.0;
    p.cells.n_kappa = 1;
    p.cells.stop_cells = 40;
    p.cells.stop_factor = 0.0;
    fol_sim *s = NULL;
    fol_error e = {0};
    cr_assert_eq(fol_sim_create(&s, &p, 0, 0, &e), FOL_OK, "%s", e.msg);
    int remasses = 0;
    fol_step_record rec;
    while (!fol_sim_finished(s)) {
        cr_assert_eq(fol_sim_step(s, &rec, &e), FOL_OK, "%s", e.msg);
        const fol_relax_stats *st[2] = {&rec.relax_growth, &rec.relax_division};
        for (int i = 0; i < 2; i++) {
            cr_assert_eq(st[i]->capped, 0, "step %d capped", rec.step);
            cr_assert_lt(st[i]->max_move, 2.5 * p.mech.r0, "step %d moved a cell %.3g r0", rec.step,
                         st[i]->max_move / p.mech.r0);
            remasses += st[i]->remasses;
        }
    }
    cr_assert_gt(rec.step, 161, "the clone must pass the step of the old ejection");
    cr_assert_gt(remasses, 0, "bonds joined a horizon mid-relaxation on the way");
    const fol_clone *c = fol_sim_clone(s);
    cr_assert_eq(rec.relax_division.unbonded, 0, "a cell without a bond at the end");
    double gap = worst_gap(c);
    cr_assert_lt(gap, 1.1, "a cell %.3g contact distances from its nearest neighbour", gap);
    fol_clone_quality q;
    fol_clone_quality_of(fol_sim_history(s), fol_sim_history_len(s), p.relax.max_move * p.mech.r0, &q);
    cr_assert_eq(q.flags, 0u);
    fol_sim_destroy(s);
}

typedef struct gap_ctx {
    double worst;
    int over;   /* clones with a cell beyond 1.5 contact distances */
} gap_ctx;

static void on_done(void *ctx, int ci, const fol_sim *s)
{
    (void)ci;
    gap_ctx *g = ctx;
    double w = worst_gap(fol_sim_clone(s));
    g->worst = fmax(g->worst, w);
    g->over += w > 1.5;
}

/* `folia run fig6-growth-tensor.ini --set cells.kappa=0,2,16 --set cells.clones=100`:
 * before the fix 13 of the 300 clones ended with a cell beyond 1.5 contact distances
 * (up to 64), 8 of them with a cell more than 100 um from every other. */
Test(validity, fig6_ensemble_of_300_clones_has_no_ejected_cell, .timeout = 300)
{
    fol_params p = cells_params();
    p.stages |= FOL_STAGE_FIT;
    p.cells.initial = FOL_INIT_BLOCK;
    p.cells.block_n = 3;
    p.cells.clones = 100;
    p.cells.stop_factor = 2.0;
    double kappa[3] = {0.0, 2.0, 16.0};
    memcpy(p.cells.kappa, kappa, sizeof kappa);
    p.cells.n_kappa = 3;
    gap_ctx g = {0.0, 0};
    fol_ensemble_hooks hooks = {.ctx = &g, .on_clone_done = on_done};
    int flagged[FOL_QUALITY_NFLAGS] = {0};
    for (int ki = 0; ki < 3; ki++) {
        fol_ensemble res;
        fol_error e = {0};
        cr_assert_eq(fol_ensemble_run(&p, ki, &hooks, &res, &e), FOL_OK, "%s", e.msg);
        for (int c = 0; c < res.n_clones; c++) {
            fol_clone_quality q;
            fol_clone_quality_of(res.hist[c], res.len[c], p.relax.max_move * p.mech.r0, &q);
            for (int i = 0; i < FOL_QUALITY_NFLAGS; i++)
                flagged[i] += (q.flags >> i) & 1u;
        }
        fol_ensemble_free(&res);
    }
    cr_log_info("worst gap %.3f contact distances; flagged: detached %d capped %d moved %d lost %d",
                g.worst, flagged[0], flagged[1], flagged[2], flagged[3]);
    cr_assert_eq(g.over, 0, "%d clones with an ejected cell (worst %.3g)", g.over, g.worst);
    cr_assert_eq(flagged[1], 0, "capped relaxations");
    cr_assert_eq(flagged[2], 0, "moves beyond relax.max_move");
    /* A cell can still end just outside every horizon, force-free (measured: 1 of 300, at
     * 1.1 contact distances); that is flagged, and rare. */
    cr_assert_leq(flagged[0], 3, "%d clones with a detached cell", flagged[0]);
}

#define R0 1e-5
static const fol_mech_params MECH = {.E = 1e3, .nu = 0.45, .r0 = R0, .delta0 = 1.05, .s_max = 1.15};

static void push(fol_clone *c, double x, double y, double z, int32_t marker)
{
    double p[3] = {x, y, z};
    cr_assert_eq(fol_clone_push(c, p, 0.0, 0.0, R0, 0, marker, -1, 0, NULL, NULL), FOL_OK);
}

/* A 2x2x2 block at contact and one marker cell 5 r0 beyond it, outside every horizon:
 * the relaxation leaves it where it is (no force on it, eqn 23), counts it as unbonded and
 * as a lost marker, and its clone is flagged detached and lost_marker. */
Test(validity, a_cell_pushed_off_is_flagged)
{
    fol_clone c;
    cr_assert_eq(fol_clone_init(&c, 16, NULL), FOL_OK);
    for (int i = 0; i < 8; i++)
        push(&c, 2 * R0 * (i & 1), 2 * R0 * ((i >> 1) & 1), 2 * R0 * ((i >> 2) & 1), -1);
    push(&c, 7 * R0, 0, 0, 0);
    c.n_markers = 1;
    cr_assert_eq(fol_clone_set_marker_reference(&c, NULL), FOL_OK);
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, NULL), FOL_OK);
    fol_relax_params rp = {.tol = 1e-6, .max_iter = 20000, .on_cap = FOL_CAP_WARN, .skin = 0.5, .path_tol = 1e-2,
                           .damping = 0.5, .max_move = 4};
    fol_relax_stats st;
    fol_error e = {0};
    cr_assert_eq(fol_relax(r, &c, &MECH, &rp, &st, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(st.unbonded, 1);
    cr_assert_eq(st.unbonded_markers, 1);
    size_t lone = 0;
    while (c.marker[lone] != 0)
        lone++;
    cr_assert_eq(c.pos[3 * lone], 7 * R0, "a force-free cell must not move");
    cr_assert_lt(st.max_move, 1e-3 * R0, "the block was at rest");

    fol_step_record h[2];
    memset(h, 0, sizeof h);
    h[1].step = 1;
    h[1].relax_growth = st;
    h[1].relax_division = st;
    fol_clone_quality q;
    fol_clone_quality_of(h, 2, 4 * R0, &q);
    cr_assert_eq(q.flags, (unsigned)(FOL_QUALITY_DETACHED | FOL_QUALITY_LOST_MARKER));
    cr_assert_eq(q.detached, 1);
    /* the pushed-off cell rejoins: a bond again, no flag */
    c.pos[3 * lone] = 2.05 * R0;
    cr_assert_eq(fol_relax(r, &c, &MECH, &rp, &st, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(st.unbonded, 0);
    fol_relaxer_destroy(r);
    fol_clone_free(&c);
}

/* Flags from the history: a capped relaxation and a move beyond the limit anywhere in it;
 * detached cells from the state after the last step only. */
Test(validity, quality_flags_from_a_history)
{
    fol_step_record h[3];
    memset(h, 0, sizeof h);
    for (int i = 0; i < 3; i++)
        h[i].step = i;
    fol_clone_quality q;
    fol_clone_quality_of(h, 3, 1.0, &q);
    cr_assert_eq(q.flags, 0u);
    cr_assert_eq(q.capped_step, -1);
    h[1].relax_division.capped = 1;
    h[2].relax_growth.max_move = 1.5;
    h[1].relax_division.unbonded = 2; /* detached at step 1, bonded again at the end */
    fol_clone_quality_of(h, 3, 1.0, &q);
    cr_assert_eq(q.flags, (unsigned)(FOL_QUALITY_CAPPED | FOL_QUALITY_MOVED));
    cr_assert_eq(q.capped_step, 1);
    cr_assert_eq(q.max_move_step, 2);
    cr_assert_eq(q.detached, 0);
    fol_clone_quality_of(h, 3, 2.0, &q);
    cr_assert_eq(q.flags, (unsigned)FOL_QUALITY_CAPPED, "1.5 is within a limit of 2");
    cr_assert_str_eq(fol_quality_flag_name(0), "detached");
    cr_assert_str_eq(fol_quality_flag_name(3), "lost_marker");
}

/* The keep mask leaves a clone out of every statistic and counts it. */
Test(validity, excluded_clones_leave_the_statistics)
{
    fol_step_record a[2], b[2], c[2];
    fol_step_record *hist[3] = {a, b, c};
    size_t len[3] = {2, 2, 2};
    double Fs[3] = {1.2, 1.4, 9.0}; /* clone 2 is the outlier to leave out */
    for (int k = 0; k < 3; k++)
        for (int s = 0; s < 2; s++) {
            memset(&hist[k][s], 0, sizeof hist[k][s]);
            hist[k][s].step = s;
            for (int i = 0; i < 9; i++)
                hist[k][s].F[i] = i % 4 == 0 ? (s ? Fs[k] : 1.0) : 0.0;
            hist[k][s].detF = NAN;
        }
    uint8_t keep[3] = {1, 1, 0};
    fol_ensemble_stats st;
    fol_error e = {0};
    cr_assert_eq(fol_ensemble_compute_stats(3, (const fol_step_record *const *)hist, len, keep, &st, &e),
                 FOL_OK, "%s", e.msg);
    cr_assert_eq(st.n_clones, 2);
    cr_assert_eq(st.n_excluded, 1);
    cr_assert_float_eq(st.final_F_mean[0], 1.3, 1e-15);
    cr_assert_float_eq(st.F_mean[9 + 4], 1.3, 1e-15);
    fol_ensemble_stats_free(&st);
    uint8_t none[3] = {0, 0, 0};
    cr_assert_neq(fol_ensemble_compute_stats(3, (const fol_step_record *const *)hist, len, none, &st, &e),
                  FOL_OK, "no clone kept is an error");
}
