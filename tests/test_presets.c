/* Accuracy presets (issue 8): each preset's measured error stays under the bound that
 * doc/tradeoff.md states for it.  The bounds are read from the machine-readable block of
 * doc/tradeoff.md (`<!-- preset-bounds ... -->`), so the document and the test cannot
 * drift apart; the references are the tightest settings (relax.tol 1e-11; root_tol 1e-14,
 * min_tol 1e-9, grid 32), as in bench/bench_tradeoff.
 *
 *   relax:     one relaxation of a fixed out-of-equilibrium 54-cell clone at the preset's
 *              relax.tol: max |y - y_ref| / r0 (cells by id) and max |F - F_ref| (markers);
 *   ensemble:  mean final F of the same small ensemble against the reference preset, in units of
 *              the noise sqrt(2) sem (single clones decorrelate: see doc/tradeoff.md);
 *   stability: relative error in eps_c at four onset points (mu_f/mu_s = 10 at
 *              eps_yy/eps_xx = 0, 0.5, 1 and mu_f/mu_s = 1000 at 0.5). */
#include <criterion/criterion.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "folia/ensemble.h"
#include "folia/fit.h"
#include "cells/growth.h"
#include "cells/relax.h"
#include "folia/scene.h"
#include "folia/sim.h"
#include "folia/stability.h"

static const char *NAMES[3] = {"draft", "paper", "reference"};

typedef struct {
    double pos, F, ens_z, eps;
} bounds;

/* Parse "<!-- preset-bounds" ... "-->" of doc/tradeoff.md: lines
 * "NAME relax_pos=X relax_F=X ensemble_z=X eps_c=X". */
static void read_bounds(bounds b[3])
{
    const char *root = getenv("FOLIA_SOURCE_ROOT");
    char path[2048];
    snprintf(path, sizeof path, "%s/doc/tradeoff.md", root ? root : ".");
    FILE *f = fopen(path, "r");
    cr_assert_not_null(f, "cannot open %s", path);
    char line[512];
    int in = 0, found = 0;
    while (fgets(line, sizeof line, f)) {
        if (strstr(line, "<!-- preset-bounds")) {
            in = 1;
            continue;
        }
        if (in && strstr(line, "-->"))
            break;
        if (!in)
            continue;
        char name[32];
        double p, F, z, e;
        if (sscanf(line, "%31s relax_pos=%lf relax_F=%lf ensemble_z=%lf eps_c=%lf", name, &p, &F, &z, &e) == 5)
            for (int a = 0; a < 3; a++)
                if (!strcmp(name, NAMES[a])) {
                    b[a] = (bounds){p, F, z, e};
                    found |= 1 << a;
                }
    }
    fclose(f);
    cr_assert_eq(found, 7, "doc/tradeoff.md: preset-bounds block incomplete (mask %d)", found);
}

static fol_params scene(const char *accuracy, const char *extra)
{
    char text[1024];
    snprintf(text, sizeof text,
             "[scene]\nstages = cells, fit\nseed = 1\naccuracy = %s\n"
             "[cells]\ninitial = block\nblock_n = 3\nkappa = 4\nstop_factor = 2\n%s",
             accuracy, extra ? extra : "");
    fol_scene sc;
    fol_error e = {0};
    cr_assert_eq(fol_scene_parse(&sc, text, "presets", NULL, 0, &e), FOL_OK, "%s", e.msg);
    fol_params p = sc.p;
    fol_scene_free(&sc);
    return p;
}

Test(presets, table_values_are_applied_and_explicit_knobs_win)
{
    size_t n = fol_scene_preset_count();
    cr_assert_geq(n, 4);
    for (int a = 0; a < 3; a++) {
        fol_params p = scene(NAMES[a], NULL);
        cr_assert_eq(p.accuracy, a);
        for (size_t i = 0; i < n; i++) {
            const char *sec, *key, *val[3];
            cr_assert_eq(fol_scene_preset(i, &sec, &key, val), 0);
            double v = strtod(val[a], NULL), got = NAN;
            if (!strcmp(sec, "relax") && !strcmp(key, "tol")) got = p.relax.tol;
            else if (!strcmp(sec, "stability") && !strcmp(key, "root_tol")) got = p.stab.root_tol;
            else if (!strcmp(sec, "stability") && !strcmp(key, "min_tol")) got = p.stab.min_tol;
            else if (!strcmp(sec, "stability") && !strcmp(key, "grid")) got = p.stab.grid;
            else continue;
            cr_assert_eq(got, v, "%s: %s.%s = %g, preset says %s", NAMES[a], sec, key, got, val[a]);
        }
    }
    fol_params p = scene("draft", "[relax]\ntol = 3e-5\n");
    cr_assert_eq(p.relax.tol, 3e-5, "an explicit knob must override the preset");
    cr_assert_eq(p.stab.grid, 5);
}

/* ---- relaxation: one relaxation of a fixed state ----------------------------------------- */

static double pos_err(const fol_clone *a, const fol_clone *b, double r0)
{
    cr_assert_eq(a->n, b->n);
    double d = 0.0;
    for (size_t j = 0; j < a->n; j++) {
        size_t k = 0;
        while (k < b->n && b->id[k] != a->id[j])
            k++;
        cr_assert_lt(k, b->n, "cell %lld missing", (long long)a->id[j]);
        double s = 0.0;
        for (int q = 0; q < 3; q++)
            s += pow(a->pos[3 * j + q] - b->pos[3 * k + q], 2);
        d = fmax(d, sqrt(s) / r0);
    }
    return d;
}

static void relax_at(const fol_clone *start, const fol_params *p, double tol, fol_clone *out,
                     double F[9])
{
    fol_error e = {0};
    memset(out, 0, sizeof *out);
    cr_assert_eq(fol_clone_copy(out, start, &e), FOL_OK, "%s", e.msg);
    fol_relaxer *r;
    cr_assert_eq(fol_relaxer_create(&r, &e), FOL_OK);
    fol_relax_params rp = p->relax;
    rp.tol = tol;
    rp.max_iter = 200000;
    fol_relax_stats st;
    cr_assert_eq(fol_relax(r, out, &p->mech, &rp, &st, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(st.capped, 0, "tol %g capped at residual %g", tol, st.residual);
    cr_assert_eq(fol_fit_clone(out, F, NULL, &e), FOL_OK, "%s", e.msg);
    fol_relaxer_destroy(r);
}

Test(presets, one_relaxation_error_under_the_stated_bound)
{
    bounds b[3];
    read_bounds(b);
    /* the state: clone 5 of a 3x3x3 block grown to doubling (paper preset, relaxed with
     * relax.damping 1, the state the table was measured on), then three growth substeps
     * without relaxation.  Most other clones land near a rearrangement (a soft mode),
     * where draft's tol 1e-3 leaves 0.04 to 1 r0 (doc/tradeoff.md): the bounds are
     * typical, not guaranteed near a rearrangement. */
    fol_params p = scene("paper", "[relax]\ndamping = 1\n");
    fol_sim *s = NULL;
    fol_error e = {0};
    cr_assert_eq(fol_sim_create(&s, &p, 0, 5, &e), FOL_OK, "%s", e.msg);
    while (!fol_sim_finished(s))
        cr_assert_eq(fol_sim_step(s, NULL, &e), FOL_OK, "%s", e.msg);
    fol_clone start = {0};
    cr_assert_eq(fol_clone_copy(&start, fol_sim_clone(s), &e), FOL_OK);
    fol_sim_destroy(s);
    for (int k = 0; k < 3; k++)
        fol_growth_grow(&start);
    /* the reference: the motion followed a quarter tighter than the reference preset, to
     * 1e-11 (the presets' damping: relax.damping only matters for relax.dynamics = adr) */
    p = scene("reference", "[relax]\npath_tol = 6.25e-4\n");
    fol_clone ref;
    double Fref[9];
    relax_at(&start, &p, 1e-11, &ref, Fref);
    for (int a = 0; a < 3; a++) {
        fol_params q = scene(NAMES[a], NULL);
        fol_clone c;
        double F[9];
        relax_at(&start, &q, q.relax.tol, &c, F);
        double dp = pos_err(&c, &ref, p.mech.r0), dF = 0.0;
        for (int i = 0; i < 9; i++)
            dF = fmax(dF, fabs(F[i] - Fref[i]));
        cr_log_info("%s: one relaxation: position error %.3g r0, F error %.3g", NAMES[a], dp, dF);
        cr_assert_lt(dp, b[a].pos, "%s (tol %g): position error %.3g r0 over the bound %.3g", NAMES[a],
                     q.relax.tol, dp, b[a].pos);
        cr_assert_lt(dF, b[a].F, "%s (tol %g): F error %.3g over the bound %.3g", NAMES[a], q.relax.tol,
                     dF, b[a].F);
        /* and the error is not trivially zero: the bound is about this tolerance */
        if (a < 2)
            cr_assert_gt(dp, 0.0);
        fol_clone_free(&c);
    }
    fol_clone_free(&ref);
    fol_clone_free(&start);
}

/* ---- ensemble mean F ---------------------------------------------------------------------- */

Test(presets, ensemble_mean_F_bias_under_the_stated_bound, .timeout = 120)
{
    bounds b[3];
    read_bounds(b);
    fol_params p = scene("reference", "clones = 10\n");
    fol_ensemble ref;
    fol_error e = {0};
    cr_assert_eq(fol_ensemble_run(&p, 0, NULL, &ref, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(fol_ensemble_summarise(&ref, NULL, &e), FOL_OK, "%s", e.msg);
    for (int a = 0; a < 2; a++) { /* draft and paper against the reference preset */
        fol_params q = scene(NAMES[a], "clones = 10\n");
        fol_ensemble res;
        cr_assert_eq(fol_ensemble_run(&q, 0, NULL, &res, &e), FOL_OK, "%s", e.msg);
        cr_assert_eq(fol_ensemble_summarise(&res, NULL, &e), FOL_OK, "%s", e.msg);
        for (int i = 0; i < 9; i += 4) {
            double d = fabs(res.stats.final_F_mean[i] - ref.stats.final_F_mean[i]);
            double sem = sqrt(0.5 * (pow(res.stats.final_F_sem[i], 2) + pow(ref.stats.final_F_sem[i], 2)));
            double z = d / (sqrt(2.0) * sem);
            cr_assert(isfinite(z));
            cr_log_info("%s: mean F[%d] - reference %.3g (%.2f noise units)", NAMES[a], i, d, z);
            cr_assert_lt(z, b[a].ens_z, "%s: mean F[%d] differs by %.3g = %.2f noise units (bound %.2f)",
                         NAMES[a], i, d, z, b[a].ens_z);
        }
        fol_ensemble_free(&res);
    }
    fol_ensemble_free(&ref);
}

/* ---- stability ------------------------------------------------------------------------------ */

Test(presets, onset_error_under_the_stated_bound)
{
    bounds b[3];
    read_bounds(b);
    const struct { double mr, c; } pts[] = {{10, 0.0}, {10, 0.5}, {10, 1.0}, {1000, 0.5}};
    double ref[4];
    fol_error e = {0};
    for (int i = 0; i < 4; i++) {
        fol_stab_params q;
        fol_stab_defaults(&q);
        q.mu_ratio = pts[i].mr;
        q.root_tol = 1e-14;
        q.min_tol = 1e-9;
        q.grid = 32;
        fol_onset o;
        cr_assert_eq(fol_stability_onset(&q, FOL_PATH_RATIO, pts[i].c, 0, &o, &e), FOL_OK, "%s", e.msg);
        ref[i] = fmax(o.eps_xx, o.eps_yy);
    }
    for (int a = 0; a < 3; a++) {
        char text[256];
        snprintf(text, sizeof text, "[scene]\nstages = stability\naccuracy = %s\n[stability]\npath = ratio\neps_ratio = 0.5\n",
                 NAMES[a]);
        fol_scene sc;
        cr_assert_eq(fol_scene_parse(&sc, text, "presets", NULL, 0, &e), FOL_OK, "%s", e.msg);
        double worst = 0.0;
        for (int i = 0; i < 4; i++) {
            fol_stab_params q = sc.p.stab;
            q.mu_ratio = pts[i].mr;
            fol_onset o;
            cr_assert_eq(fol_stability_onset(&q, FOL_PATH_RATIO, pts[i].c, 0, &o, &e), FOL_OK, "%s", e.msg);
            worst = fmax(worst, fabs(fmax(o.eps_xx, o.eps_yy) - ref[i]) / ref[i]);
        }
        cr_log_info("%s: relative eps_c error %.3g (bound %.3g)", NAMES[a], worst, b[a].eps);
        cr_assert_lt(worst, b[a].eps, "%s: relative eps_c error %.3g over the bound %.3g", NAMES[a], worst,
                     b[a].eps);
        fol_scene_free(&sc);
    }
}
