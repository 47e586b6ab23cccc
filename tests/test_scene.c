/* Scene parser: every bad-input case names file, line, key, found and allowed. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cells/peri.h"
#include "folia/scene.h"
#include "folia/stability.h"
#include "folia/tissue.h"

static int parse(const char *text, fol_scene *sc, fol_error *err)
{
    return fol_scene_parse(sc, text, "t.ini", NULL, 0, err);
}

static void expect_error(const char *text, const char *const *needles)
{
    fol_scene sc;
    fol_error err = {0};
    int rc = parse(text, &sc, &err);
    cr_assert_eq(rc, FOL_EINPUT, "expected bad input for:\n%s\n(got %d: %s)", text, rc, err.msg);
    for (const char *const *n = needles; *n; n++)
        cr_assert(strstr(err.msg, *n), "message '%s' lacks '%s'", err.msg, *n);
}

#define EXPECT(text, ...) expect_error(text, (const char *const[]){__VA_ARGS__, NULL})

Test(scene, defaults_and_units)
{
    fol_scene sc;
    fol_error err = {0};
    cr_assert_eq(parse("[scene]\nstages = cells\n", &sc, &err), FOL_OK, "%s", err.msg);
    cr_assert_float_eq(sc.p.mech.E, 1e3, 1e-9);        /* 1 kPa */
    cr_assert_float_eq(sc.p.mech.r0, 1e-5, 1e-18);     /* 10 um */
    cr_assert_float_eq(sc.p.mech.delta0, 1.05, 0);
    cr_assert_float_eq(sc.p.mech.s_max, 1.15, 0);
    cr_assert_float_eq(sc.p.mech.nu, 0.45, 0);
    cr_assert_eq(sc.p.cells.n_kappa, 1);
    cr_assert_eq(sc.p.cells.kappa[0], 2.0);
    cr_assert_eq(sc.p.cells.mu[0], 1.0);
    cr_assert_eq(sc.p.stages, FOL_STAGE_CELLS);
    cr_assert_eq(sc.p.seed, 1);
    cr_assert_str_eq(sc.p.name, "t");
    cr_assert(isnan(sc.p.stab.eta));
    fol_scene_free(&sc);
}

Test(scene, values_lists_choices)
{
    fol_scene sc;
    fol_error err = {0};
    const char *text = "# comment\n[scene]\nname = demo\nstages = cells, fit\nseed = 18446744073709551615\n"
                       "[cells]\nkappa = 0, 1, 2.5 ; inline comment\nmu = 0, 3, 4\nsampler = inverse\n"
                       "initial = block\nstop_cells = 1e5\n[relax]\non_cap = error\n[output]\nseries = false\n";
    cr_assert_eq(parse(text, &sc, &err), FOL_OK, "%s", err.msg);
    cr_assert_str_eq(sc.p.name, "demo");
    cr_assert_eq(sc.p.stages, FOL_STAGE_CELLS | FOL_STAGE_FIT);
    cr_assert_eq(sc.p.seed, UINT64_MAX);
    cr_assert_eq(sc.p.cells.n_kappa, 3);
    cr_assert_eq(sc.p.cells.kappa[2], 2.5);
    cr_assert_eq(sc.p.cells.mu[1], 3.0); /* as written; the sampler normalises */
    cr_assert_eq(sc.p.cells.mu[2], 4.0);
    cr_assert_eq(sc.p.cells.sampler, FOL_VMF_INVERSE);
    cr_assert_eq(sc.p.cells.initial, FOL_INIT_BLOCK);
    cr_assert_eq(sc.p.cells.stop_cells, 100000);
    cr_assert_eq(sc.p.relax.on_cap, FOL_CAP_ERROR);
    cr_assert_eq(sc.p.out.series, 0);
    fol_scene_free(&sc);
}

Test(scene, overrides_apply_with_same_checks)
{
    fol_scene sc;
    fol_error err = {0};
    const char *ov[] = {"relax.tol=1e-8", "cells.kappa = 4, 16", "mechanics.r0=5"};
    cr_assert_eq(fol_scene_parse(&sc, "[scene]\nstages=cells\n[relax]\ntol=1e-3\n", "t.ini", ov, 3, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(sc.p.relax.tol, 1e-8);
    cr_assert_eq(sc.p.cells.n_kappa, 2);
    cr_assert_eq(sc.p.cells.kappa[1], 16.0);
    cr_assert_float_eq(sc.p.mech.r0, 5e-6, 1e-20);
    fol_scene_free(&sc);

    const char *bad[] = {"relax.tol=-1"};
    cr_assert_eq(fol_scene_parse(&sc, "[scene]\nstages=cells\n", "t.ini", bad, 1, &err), FOL_EINPUT);
    cr_assert(strstr(err.msg, "--set") && strstr(err.msg, "tol") && strstr(err.msg, "out of range"), "%s", err.msg);
    const char *typo[] = {"relax.toll=1"};
    cr_assert_eq(fol_scene_parse(&sc, "[scene]\nstages=cells\n", "t.ini", typo, 1, &err), FOL_EINPUT);
    cr_assert(strstr(err.msg, "did you mean [relax] tol"), "%s", err.msg);
    const char *form[] = {"relaxtol1"};
    cr_assert_eq(fol_scene_parse(&sc, "[scene]\nstages=cells\n", "t.ini", form, 1, &err), FOL_EINPUT);
    cr_assert(strstr(err.msg, "expected section.key=value"), "%s", err.msg);
}

Test(scene, unknown_section_and_key_suggest)
{
    EXPECT("[scene]\nstages=cells\n[relx]\ntol=1\n", "t.ini:3", "unknown section [relx]", "did you mean [relax]");
    EXPECT("[scene]\nstages=cells\n[nothing_alike_here]\n", "t.ini:3", "unknown section");
    EXPECT("[scene]\nstages=cells\n[relax]\ntoll = 1e-3\n", "t.ini:4", "unknown key 'toll'", "did you mean [relax] tol");
    EXPECT("[scene]\nstages=cells\n[cells]\ntol = 1e-3\n", "t.ini:4", "unknown key 'tol' in [cells]", "[relax] tol");
}

Test(scene, malformed_nonfinite_range)
{
    EXPECT("[scene]\nstages=cells\n[relax]\ntol = 1e-3x\n", "t.ini:4", "[relax] tol", "'1e-3x'", "not a number", "expected a finite number in [1e-14, 1]");
    EXPECT("[scene]\nstages=cells\n[mechanics]\nE = nan\n", "t.ini:4", "[mechanics] E", "not finite", "kPa");
    EXPECT("[scene]\nstages=cells\n[mechanics]\nE = inf\n", "not finite");
    EXPECT("[scene]\nstages=cells\n[mechanics]\nnu = 0.5\n", "t.ini:4", "nu", "'0.5'", "out of range", "[0, 0.499]");
    EXPECT("[scene]\nstages=cells\n[cells]\nclones = 2.5\n", "clones", "not an integer");
    EXPECT("[scene]\nstages=cells\n[cells]\nsampler = gauss\n", "sampler", "unknown choice", "wood, inverse");
    EXPECT("[scene]\nstages=cells\n[output]\nseries = maybe\n", "not a boolean");
    EXPECT("[scene]\nstages=cells\n[cells]\nkappa = 1, nan\n", "element 2", "not finite");
    EXPECT("[scene]\nstages=cells\n[cells]\nkappa = -1\n", "element 1", "out of range");
    EXPECT("[scene]\nstages=cells, dance\n", "t.ini:2", "unknown stage 'dance'");
    EXPECT("[scene]\nstages=cells\nseed = -3\n", "seed");
    EXPECT("[scene]\nstages=cells\nthis line has no equals sign\n", "t.ini:3");
    EXPECT("[scene]\nstages=cells\nname = ../etc/x\n", "t.ini:3", "[scene] name", "character not allowed");
}

Test(scene, list_lengths_and_required)
{
    EXPECT("[scene]\nstages=cells\n[cells]\nmu = 1, 0\n", "t.ini:4", "[cells] mu", "wrong list length (2 values)", "3 comma-separated");
    EXPECT("[scene]\nstages=cells\n[cells]\nmu = 0, 0, 0\n", "zero or overflowing vector");
    EXPECT("[scene]\nstages=cells\n[cells]\nmu = 1,,0\n", "empty list element");
    EXPECT("[cells]\nkappa = 1\n", "missing required key 'stages' in [scene]");
    EXPECT("[scene]\nstages = cells, cells\n", "a stage is named twice");
    EXPECT("[scene]\nstages = stability\n[stability]\npath = eta\n", "missing required key 'eta'", "path = eta");
    EXPECT("[scene]\nstages = stability\n[stability]\npath = ratio\n", "missing required key 'eps_ratio'");
    EXPECT("[scene]\nstages = fit\n", "fit stage needs the cells stage");
    EXPECT("[scene]\nstages = cells, fit\n[cells]\ninitial = single\n", "at least 4 non-coplanar fiducial markers");
    EXPECT("[scene]\nstages = cells\n[relax]\ntol=1\ntol=2\n", "t.ini:5", "set twice (first on line 4)");
    char many[700] = "[scene]\nstages=cells\n[cells]\nkappa=0";
    for (int i = 0; i < FOL_MAX_LIST; i++)
        strcat(many, ",1");
    strcat(many, "\n");
    EXPECT(many, "wrong list length (more than 64 values)");
}

Test(scene, unreadable_file)
{
    fol_scene sc;
    fol_error err = {0};
    cr_assert_eq(fol_scene_load(&sc, "/nonexistent/dir/x.ini", NULL, 0, &err), FOL_EINPUT);
    cr_assert(strstr(err.msg, "/nonexistent/dir/x.ini") && strstr(err.msg, "cannot read"), "%s", err.msg);
}

Test(scene, every_default_parses_and_roundtrips)
{
    /* The resolved text of a scene parses back to identical parameters. */
    fol_scene sc, again;
    fol_error err = {0};
    cr_assert_eq(parse("[scene]\nstages=cells,fit,stability\n[stability]\npath=ratio\neps_ratio=0.3\n[cells]\ninitial=block\nkappa=0,2,16,0.333333333333333314829616256247\nmu = 0, 3, 4\n[mechanics]\nE=0.7\nr0=12.3456789012345678\n", &sc, &err),
                 FOL_OK, "%s", err.msg);
    char *text = fol_scene_resolved_text(&sc);
    cr_assert_not_null(text);
    cr_assert_eq(fol_scene_parse(&again, text, "resolved", NULL, 0, &err), FOL_OK, "%s\n%s", err.msg, text);
    for (size_t i = 0; i < fol_scene_param_count(); i++) {
        char a[4096], b[4096];
        fol_scene_format_value(&sc.p, i, a, sizeof a);
        fol_scene_format_value(&again.p, i, b, sizeof b);
        cr_assert_str_eq(a, b);
    }
    cr_assert_eq(memcmp(&sc.p.mech, &again.p.mech, sizeof sc.p.mech), 0);
    cr_assert_eq(memcmp(&sc.p.cells, &again.p.cells, sizeof sc.p.cells), 0, "resolved text must round-trip exactly");
    free(text);
    fol_scene_free(&sc);
    fol_scene_free(&again);
}

Test(scene, readme_reference_matches_table)
{
    /* The README's scene reference is generated from the table; fail when they disagree. */
    const char *root = getenv("FOLIA_SOURCE_ROOT");
    cr_assert_not_null(root);
    char path[4096];
    snprintf(path, sizeof path, "%s/README.md", root);
    FILE *f = fopen(path, "r");
    cr_assert_not_null(f, "cannot open %s", path);
    static char readme[1 << 20];
    size_t n = fread(readme, 1, sizeof readme - 1, f);
    readme[n] = '\0';
    fclose(f);
    char *table = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&table, &len);
    fol_scene_write_reference(m);
    fclose(m);
    cr_assert(strstr(readme, table), "README.md's scene reference is out of date: regenerate it with `folia help scene`");
    free(table);
}

Test(scene, accuracy_presets_fill_unset_knobs_only)
{
    fol_scene sc;
    fol_error err = {0};
    cr_assert_eq(parse("[scene]\nstages=cells\naccuracy = draft\n[stability]\ngrid = 12\n", &sc, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(sc.p.relax.tol, 1e-3);
    cr_assert_eq(sc.p.stab.grid, 12, "an explicit knob wins over the preset");
    fol_scene_free(&sc);
    const char *ov[] = {"scene.accuracy=reference"};
    cr_assert_eq(fol_scene_parse(&sc, "[scene]\nstages=cells\n", "t.ini", ov, 1, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(sc.p.relax.tol, 1e-7);
    cr_assert_eq(sc.p.stab.grid, 16);
    fol_scene_free(&sc);
    /* the paper preset is the table's defaults */
    fol_params d;
    fol_params_defaults(&d);
    for (size_t k = 0; k < fol_scene_preset_count(); k++) {
        const char *sec, *key, *v[3];
        cr_assert_eq(fol_scene_preset(k, &sec, &key, v), 0);
        char text[256];
        snprintf(text, sizeof text, "[scene]\nstages=cells\n[%s]\n%s = %s\n", sec, key, v[1]);
        cr_assert_eq(parse(text, &sc, &err), FOL_OK, "%s", err.msg);
        cr_assert_eq(memcmp(&sc.p.relax, &d.relax, sizeof d.relax), 0, "%s.%s paper value differs from its default", sec, key);
        cr_assert_eq(memcmp(&sc.p.stab, &d.stab, sizeof d.stab), 0, "%s.%s paper value differs from its default", sec, key);
        fol_scene_free(&sc);
    }
}

Test(scene, long_lists_continue_over_indented_lines_and_round_trip)
{
    fol_scene sc, again;
    fol_error err = {0};
    cr_assert_eq(parse("[scene]\nstages=cells\n[cells]\nkappa = 0, 1,\n  2, 3\n    4\nclones = 2\n", &sc, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(sc.p.cells.n_kappa, 5);
    cr_assert_eq(sc.p.cells.kappa[4], 4.0);
    fol_scene_free(&sc);
    EXPECT("[scene]\nstages=cells\n[cells]\nkappa = 0, 1\n  2, x\n", "t.ini:5", "kappa", "not a number");
    EXPECT("[scene]\nstages=cells\n[cells]\nclones = 1\n  2\n", "set twice"); /* only lists continue */
    /* 64 values that need 17 digits: the resolved text wraps and reads back exactly */
    char text[8192] = "[scene]\nstages=cells\n[cells]\nkappa = 0.33333333333333331";
    for (int i = 1; i < FOL_MAX_LIST; i++)
        strcat(text, ",\n  0.33333333333333331");
    strcat(text, "\n");
    cr_assert_eq(parse(text, &sc, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(sc.p.cells.n_kappa, FOL_MAX_LIST);
    char *resolved = fol_scene_resolved_text(&sc);
    for (const char *l = resolved; *l;) {
        size_t n = strcspn(l, "\n");
        cr_assert(n < 190, "resolved line of %zu characters", n);
        l += n + (l[n] == '\n');
    }
    cr_assert_eq(fol_scene_parse(&again, resolved, "resolved", NULL, 0, &err), FOL_OK, "%s\n%s", err.msg, resolved);
    cr_assert_eq(memcmp(&sc.p.cells, &again.p.cells, sizeof sc.p.cells), 0);
    free(resolved);
    fol_scene_free(&sc);
    fol_scene_free(&again);
}

/* The table's roles drive the clone checkpoint's hash and the resume check: a change of
 * a trajectory parameter changes the hash and is refused on resume; a stopping rule
 * changes neither; a run parameter (clones, stability, output) is refused on resume
 * but leaves the clones' hash alone. */
static void two_scenes(const char *ov, fol_scene *a, fol_scene *b)
{
    const char *text = "[scene]\nstages = cells, fit, stability\n[cells]\nkappa = 2, 4\ninitial = block\n";
    fol_error err = {0};
    cr_assert_eq(fol_scene_parse(a, text, "t.ini", NULL, 0, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(fol_scene_parse(b, text, "t.ini", &ov, 1, &err), FOL_OK, "%s: %s", ov, err.msg);
}

Test(scene, roles_drive_the_checkpoint_hash_and_the_resume_check)
{
    static const char *const traj[] = {"scene.seed=2", "mechanics.delta0=1.06", "relax.damping=0.4",
                                       "relax.tol=1e-5", "cells.kappa=2, 5", "cells.mu=0, 1, 0",
                                       "cells.sampler=inverse", "fit.every=2", "scene.stages=cells, fit"};
    static const char *const resumable[] = {"cells.stop_cells=50", "cells.stop_factor=3", "cells.max_steps=7",
                                            "output.checkpoint_minutes=1"};
    static const char *const run[] = {"cells.clones=4", "stability.mu_ratio=20", "output.series=false",
                                      "relax.max_move=3", "fit.keep_flagged=true"};
    fol_scene a, b;
    fol_error err = {0};
    for (size_t i = 0; i < sizeof traj / sizeof *traj; i++) {
        two_scenes(traj[i], &a, &b);
        cr_assert_neq(fol_params_trajectory_hash(&a.p), fol_params_trajectory_hash(&b.p), "%s", traj[i]);
        cr_assert_eq(fol_scene_check_resume(&a, &b, &err), FOL_EINPUT, "%s", traj[i]);
        fol_scene_free(&a);
        fol_scene_free(&b);
    }
    for (size_t i = 0; i < sizeof resumable / sizeof *resumable; i++) {
        two_scenes(resumable[i], &a, &b);
        cr_assert_eq(fol_params_trajectory_hash(&a.p), fol_params_trajectory_hash(&b.p), "%s", resumable[i]);
        cr_assert_eq(fol_scene_check_resume(&a, &b, &err), FOL_OK, "%s: %s", resumable[i], err.msg);
        fol_scene_free(&a);
        fol_scene_free(&b);
    }
    for (size_t i = 0; i < sizeof run / sizeof *run; i++) {
        two_scenes(run[i], &a, &b);
        cr_assert_eq(fol_params_trajectory_hash(&a.p), fol_params_trajectory_hash(&b.p), "%s", run[i]);
        cr_assert_eq(fol_scene_check_resume(&a, &b, &err), FOL_EINPUT, "%s", run[i]);
        cr_assert(strstr(err.msg, "cells.stop_cells, cells.stop_factor, cells.max_steps, output.checkpoint_minutes"),
                  "%s", err.msg);
        fol_scene_free(&a);
        fol_scene_free(&b);
    }
}

/* The library's own checks accept exactly the table's ranges (the table is the one
 * source; a library caller cannot pass what a scene refuses, or the other way round). */
static int scene_accepts(const char *ov)
{
    fol_scene sc;
    fol_error err = {0};
    int rc = fol_scene_parse(&sc, "[scene]\nstages = cells, stability\n", "t.ini", &ov, 1, &err);
    if (!rc)
        fol_scene_free(&sc);
    return rc == FOL_OK;
}

Test(scene, scene_ranges_are_the_library_ranges)
{
    fol_params d;
    fol_params_defaults(&d);
    fol_error err;
    const double nus[] = {-1e-9, 0.0, 0.3, 0.499, 0.4991};
    for (int i = 0; i < 5; i++) {
        fol_mech_params m = d.mech;
        m.nu = nus[i];
        char ov[64];
        snprintf(ov, sizeof ov, "mechanics.nu=%.17g", nus[i]);
        cr_assert_eq(fol_peri_check_params(&m, &err) == FOL_OK, scene_accepts(ov), "nu = %g", nus[i]);
    }
    const double mus[] = {0.999, 1.0, 1e6, 1.0000001e6};
    for (int i = 0; i < 4; i++) {
        fol_stab_params s;
        fol_stab_defaults(&s);
        s.mu_ratio = mus[i];
        char ov[64];
        snprintf(ov, sizeof ov, "stability.mu_ratio=%.17g", mus[i]);
        cr_assert_eq(fol_stab_check(&s, &err) == FOL_OK, scene_accepts(ov), "mu_ratio = %g", mus[i]);
    }
    /* and the stability defaults are the table's */
    fol_stab_params s;
    fol_stab_defaults(&s);
    cr_assert_eq(s.path, d.stab.path);
    cr_assert_eq(s.points, d.stab.points);
    cr_assert_eq(s.mu_ratio, d.stab.mu_ratio);
    cr_assert_eq(s.root_tol, d.stab.root_tol);
}

/* The [tissue] section: its keys through the same table (file:line messages), the points it
 * names, and the tissue command's --set through the same rows. */
Test(scene, tissue_section_points_and_errors)
{
    fol_scene sc;
    fol_error err = {0};
    const char *ok = "[scene]\nstages = tissue\n[tissue]\ncases = 1, 2, 3, 4\npath = ratio\neps_ratios = 0, 0.5, 1\nnx = 16\n";
    cr_assert_eq(parse(ok, &sc, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(sc.p.stages, FOL_STAGE_TISSUE);
    cr_assert_eq(sc.p.tissue.n_cases, 4);
    cr_assert_eq(sc.p.tissue.cell.nx, 16);
    cr_assert_eq(sc.p.tissue.cell.path, FOL_PATH_RATIO);
    char *resolved = fol_scene_resolved_text(&sc);
    fol_scene again;
    cr_assert_eq(fol_scene_parse(&again, resolved, "resolved", NULL, 0, &err), FOL_OK, "%s\n%s", err.msg, resolved);
    cr_assert_eq(fol_scene_check_resume(&sc, &again, &err), FOL_OK, "%s", err.msg);
    free(resolved);
    fol_scene_free(&again);
    fol_scene_free(&sc);
    EXPECT("[scene]\nstages = tissue\n[tissue]\nnxx = 16\n", "t.ini:4: unknown key 'nxx' in [tissue]", "did you mean [tissue] nx?");
    EXPECT("[scene]\nstages = tissue\n[tissue]\netas = 1\nnx = 2\n", "t.ini:5: [tissue] nx = '2': out of range",
           "an integer in [4, 1024]");
    EXPECT("[scene]\nstages = tissue\n[tissue]\netas = 1\nloading = swelling\n", "t.ini:5: [tissue] loading = 'swelling'",
           "one of compression, film-growth, bilayer-growth");
    EXPECT("[scene]\nstages = tissue\n[tissue]\npath = ratio\n", "missing required key 'eps_ratios' in [tissue]");
    EXPECT("[scene]\nstages = tissue\n[tissue]\n", "missing required key 'etas' in [tissue]");
    EXPECT("[scene]\nstages = tissue\n[tissue]\npath = ratio\neps_ratios = 0.5, 2000\n",
           "t.ini:5: [tissue] eps_ratios = '0.5, 2000': element 2 (2000) out of range");
    EXPECT("[scene]\nstages = tissue\n[tissue]\netas = 1\nmodel = fast\n", "t.ini:5: [tissue] model = 'fast'",
           "one of auto, reduced, cell");
    EXPECT("[scene]\nstages = tissue\n[tissue]\netas = 1\ncases = 1.5\n", "t.ini:5: [tissue] cases: element 1 (1.5)");
    EXPECT("[scene]\nstages = tissue\n[tissue]\netas = 1\ncases = 5\n", "t.ini:5: [tissue] cases = '5'", "element 1 (5) out of range");
    EXPECT("[scene]\nstages = tissue\n[tissue]\npath = eta\netas = 1\neps_ratios = 0.5\n",
           "t.ini:6: [tissue] eps_ratios is set, but path = eta takes etas");
    EXPECT("[scene]\nstages = tissue\n[tissue]\ngrowth = fit\nloading = film-growth\n",
           "t.ini:4: [tissue] growth = fit needs the fit stage");
    EXPECT("[scene]\nstages = cells, fit, tissue\n[cells]\ninitial = block\n[tissue]\ngrowth = fit\n",
           "growth = fit grows the layers of a growth loading");
    /* the tissue command's --set parses through the same rows */
    fol_tissue_params p;
    fol_tissue_defaults(&p);
    cr_assert_eq(p.nx, 24);
    cr_assert_eq(fol_tissue_set(&p, "nx", "32", &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(p.nx, 32);
    cr_assert_eq(fol_tissue_set(&p, "mu_ratio", "3", &err), FOL_EINPUT, "a point key is not a cell setting");
    cr_assert(strstr(err.msg, "unknown key 'mu_ratio'"), "%s", err.msg);
}

/* The tissue stage's post-buckling keys: defaults off, their ranges with file:line, a step
 * count of 1 and a load range that does not go up refused; the 3-D cell accepted. */
Test(scene, tissue_post_buckling_keys_and_errors)
{
    fol_scene sc;
    fol_error err = {0};
    cr_assert_eq(parse("[scene]\nstages = tissue\n[tissue]\netas = 1\n", &sc, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(sc.p.tissue.post_steps, 0, "off by default");
    cr_assert_eq(sc.p.tissue.post_from, 0.9);
    cr_assert_eq(sc.p.tissue.post_to, 1.2);
    cr_assert_eq(sc.p.tissue.post_amplitude, 5e-3);
    cr_assert_eq(sc.p.tissue.cell.post_control, FOL_TISSUE_POST_LOAD, "load control by default");
    fol_scene_free(&sc);
    const char *ok = "[scene]\nstages = tissue\n[tissue]\netas = 1\npost_steps = 5\npost_from = 0.8\npost_to = 1.1\n"
                     "post_amplitude = 1e-3\npost_control = amplitude\n";
    cr_assert_eq(parse(ok, &sc, &err), FOL_OK, "%s", err.msg);
    cr_assert(sc.p.tissue.post_steps == 5 && sc.p.tissue.post_from == 0.8 && sc.p.tissue.post_to == 1.1 &&
              sc.p.tissue.post_amplitude == 1e-3);
    char *resolved = fol_scene_resolved_text(&sc);
    fol_scene again;
    cr_assert_eq(fol_scene_parse(&again, resolved, "resolved", NULL, 0, &err), FOL_OK, "%s\n%s", err.msg, resolved);
    cr_assert_eq(again.p.tissue.post_steps, 5);
    cr_assert_eq(again.p.tissue.cell.post_control, FOL_TISSUE_POST_AMPLITUDE, "%s", resolved);
    cr_assert_eq(fol_scene_check_resume(&sc, &again, &err), FOL_OK, "%s", err.msg);
    free(resolved);
    fol_scene_free(&again);
    fol_scene_free(&sc);
    /* the 3-D cell continues too (the Fig 9d segment) */
    cr_assert_eq(parse("[scene]\nstages = tissue\n[tissue]\netas = 1\ndim = 3\npost_steps = 7\n", &sc, &err), FOL_OK, "%s",
                 err.msg);
    cr_assert(sc.p.tissue.cell.dim == 3 && sc.p.tissue.post_steps == 7);
    fol_scene_free(&sc);
    EXPECT("[scene]\nstages = tissue\n[tissue]\netas = 1\npost_steps = 1\n", "t.ini:5: [tissue] post_steps = 1",
           "at least 2 load steps");
    EXPECT("[scene]\nstages = tissue\n[tissue]\netas = 1\npost_steps = -2\n", "t.ini:5: [tissue] post_steps = '-2': out of range");
    EXPECT("[scene]\nstages = tissue\n[tissue]\netas = 1\npost_steps = 4\npost_to = 0.8\n",
           "t.ini:6: [tissue] post_to = 0.8 is not above post_from = 0.9");
    EXPECT("[scene]\nstages = tissue\n[tissue]\netas = 1\npost_from = 0\n", "t.ini:5: [tissue] post_from = '0': out of range");
    EXPECT("[scene]\nstages = tissue\n[tissue]\netas = 1\npost_amplitude = 0\n", "t.ini:5: [tissue] post_amplitude = '0': out of range");
    EXPECT("[scene]\nstages = tissue\n[tissue]\netas = 1\npost_amplitude = 2\n", "t.ini:5: [tissue] post_amplitude = '2': out of range");
    EXPECT("[scene]\nstages = tissue\n[tissue]\netas = 1\npost_steps = 4\npost_control = arclength\n",
           "t.ini:6: [tissue] post_control = 'arclength'", "load, amplitude");
}
