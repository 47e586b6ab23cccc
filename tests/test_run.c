/* Running scenes end to end through the library: only what a scene needs runs and is
 * written, and failures leave no result file behind. */
#include <criterion/criterion.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "folia/io.h"
#include "core/progress.h"
#include "folia/run.h"
#include "folia/scene.h"

static char dir[256];

static void make_dir(void)
{
    snprintf(dir, sizeof dir, "/tmp/folia_test_run_XXXXXX");
    cr_assert_not_null(mkdtemp(dir));
}

static int run_text(const char *text, const char *out, const char *const *sets, int n, fol_run_summary *sum,
                    fol_error *err)
{
    fol_scene sc;
    int rc = fol_scene_parse(&sc, text, "test.ini", sets, n, err);
    if (rc)
        return rc;
    fol_run_options o = {.output = out};
    rc = fol_run(&sc, &o, sum, err);
    fol_scene_free(&sc);
    return rc;
}

static int has(const char *file, const char *path)
{
    fol_h5 h;
    cr_assert_eq(fol_h5_open_read(&h, file, NULL), FOL_OK);
    int e = fol_h5_exists(&h, path);
    fol_h5_close(&h);
    return e;
}

static int dir_entries(void)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "ls -A %s | wc -l", dir);
    FILE *p = popen(cmd, "r");
    int n = -1;
    cr_assert_eq(fscanf(p, "%d", &n), 1);
    pclose(p);
    return n;
}

Test(run, stability_only_scene_runs_no_clone)
{
    make_dir();
    char out[512];
    snprintf(out, sizeof out, "%s/stab.h5", dir);
    fol_run_summary sum;
    fol_error err = {0};
    int rc = run_text("[scene]\nstages = stability\n[stability]\npath = ratio\neps_ratio = 0.5\nmu_ratio = 10\n", out, NULL, 0,
                      &sum, &err);
    cr_assert_eq(rc, FOL_OK, "%s", err.msg);
    cr_assert_eq(sum.clones_run, 0);
    cr_assert(has(out, "/stability/onset/eps_xx"));
    cr_assert(!has(out, "/cells"));
    cr_assert(!has(out, "/fit"));
    cr_assert(has(out, "/scene/resolved"));
    cr_assert_str_eq(sum.xdmf, "");
}

Test(run, failing_run_leaves_no_file)
{
    make_dir();
    char out[512];
    snprintf(out, sizeof out, "%s/fail.h5", dir);
    fol_run_summary sum;
    fol_error err = {0};
    /* a relaxation capped at one iteration, and the cap made an error */
    const char *sets[] = {"relax.max_iter=1", "relax.on_cap=error", "relax.tol=1e-12"};
    int rc = run_text("[scene]\nstages = cells\n[cells]\ninitial = block\nblock_n = 2\nstop_factor = 2\n", out, sets, 3, &sum,
                      &err);
    cr_assert_neq(rc, FOL_OK);
    cr_assert(strlen(err.msg) > 0);
    cr_assert_eq(access(out, F_OK), -1, "a failed run left %s", out);
    cr_assert_eq(dir_entries(), 0, "a failed run left files in %s", dir);
}

Test(run, unwritable_output_is_an_error)
{
    fol_run_summary sum;
    fol_error err = {0};
    int rc = run_text("[scene]\nstages = stability\n[stability]\npath = ratio\neps_ratio = 0\n", "/nonexistent/dir/x.h5",
                      NULL, 0, &sum, &err);
    cr_assert_eq(rc, FOL_EINPUT, "refused before computing, as bad input: %s", err.msg);
    cr_assert(strstr(err.msg, "/nonexistent/dir/x.h5") && strstr(err.msg, "No such file or directory"), "%s", err.msg);
}

Test(run, huge_clone_is_refused_up_front)
{
    fol_run_summary sum;
    fol_error err = {0};
    int rc = run_text("[scene]\nstages = cells\n[cells]\nstop_cells = 1e9\nstop_factor = 0\n", "/tmp/never.h5", NULL, 0, &sum,
                      &err);
    cr_assert_eq(rc, FOL_EINPUT);
    cr_assert(strstr(err.msg, "GB"), "%s", err.msg);
    cr_assert_eq(sum.clones_run, 0);
}

Test(run, small_clone_writes_series_and_frames)
{
    make_dir();
    char out[512], xmf[512];
    snprintf(out, sizeof out, "%s/clone.h5", dir);
    snprintf(xmf, sizeof xmf, "%s/clone.xmf", dir);
    fol_run_summary sum;
    fol_error err = {0};
    int rc = run_text("[scene]\nstages = cells\n[cells]\nstop_cells = 16\nstop_factor = 0\n[output]\nframe_every = 10\n", out,
                      NULL, 0, &sum, &err);
    cr_assert_eq(rc, FOL_OK, "%s", err.msg);
    cr_assert_eq(sum.clones_run, 1);
    cr_assert(has(out, "/cells/kappa_0/series/dcn_moving_max"));
    cr_assert(has(out, "/cells/kappa_0/frames/clone_0_step_000000/position"));
    cr_assert(!has(out, "/cells/kappa_0/series/F"), "no fit stage, no F");
    cr_assert(!has(out, "/fit"));
    cr_assert_str_eq(sum.xdmf, xmf);
    cr_assert_eq(access(xmf, R_OK), 0);
    fol_h5 h;
    cr_assert_eq(fol_h5_open_read(&h, out, NULL), FOL_OK);
    int64_t *cells;
    size_t n;
    cr_assert_eq(fol_h5_read_array(&h, "/cells/kappa_0/final_cells", 'l', (void **)&cells, &n, NULL), FOL_OK);
    cr_assert_eq(n, 1);
    cr_assert(cells[0] >= 16);
    free(cells);
    fol_h5_close(&h);
}

/* One bar over the whole cells stage: two kappa values of a 27-cell block grown to
 * doubling, in percentages that never go back (the second kappa continues the first's)
 * and that follow the cost model: at c cells of kappa index k the bar stands at
 * (k W + w(27, c)) / 2W, w = fol_progress_clone_work, W = w(27, 54). */
Test(run, one_bar_over_the_run_in_modelled_work)
{
    make_dir();
    char out[512];
    snprintf(out, sizeof out, "%s/prog.h5", dir);
    const char *text = "[scene]\nstages = cells\n[cells]\ninitial = block\nblock_n = 3\nkappa = 2, 4\n"
                       "stop_factor = 2\n[output]\ncheckpoint_minutes = 0\n";
    fol_scene sc;
    fol_error err;
    cr_assert_eq(fol_scene_parse(&sc, text, "test.ini", NULL, 0, &err), FOL_OK, "%s", err.msg);
    FILE *log = tmpfile();
    cr_assert_not_null(log);
    fol_run_options o = {.output = out, .progress = log};
    cr_assert_eq(fol_run(&sc, &o, NULL, &err), FOL_OK, "%s", err.msg);
    fol_scene_free(&sc);
    rewind(log);
    char line[512];
    int lines = 0, seen[2] = {0, 0};
    double last = -1, W = fol_progress_clone_work(27, 54);
    while (fgets(line, sizeof line, log)) {
        double pct, kappa, target;
        int k, nk, cells;
        cr_assert(strncmp(line, "kappa ", 6), "a per-kappa bar: %s", line);
        if (!strncmp(line, "cells: 100.0%", 13)) {
            last = 100;
            continue;
        }
        if (sscanf(line, "cells: %lf%% (kappa %lf (%d of %d), %d of %lf cells)", &pct, &kappa, &k, &nk, &cells, &target) != 6)
            continue;
        cr_assert_geq(pct, last, "percentages went down: %s", line);
        cr_assert(nk == 2 && target == 54 && kappa == (k == 1 ? 2 : 4), "%s", line);
        double model = 100 * ((k - 1) * W + fmin(fol_progress_clone_work(27, cells), W)) / (2 * W);
        cr_assert(fabs(pct - model) <= 0.051, "%s: the cost model puts it at %.2f %%", line, model);
        seen[k - 1]++;
        last = pct;
        lines++;
    }
    fclose(log);
    cr_assert(seen[0] > 1 && seen[1] > 1, "progress lines of each kappa: %d, %d", seen[0], seen[1]);
    cr_assert_eq(last, 100, "the bar does not end at 100 %%");
}

/* Without a terminal a line comes every 5 % and at least every 30 s; a break ends a
 * terminal's bar line only (a plain stream has none open). */
Test(run, plain_progress_every_5_percent_or_30_s)
{
    FILE *log = tmpfile();
    fol_progress p;
    fol_progress_start(&p, log, "cells", 100, "work");
    fol_progress_detail(&p, "step %d", 1);
    fol_progress_update(&p, 1);   /* the first: printed */
    fol_progress_update(&p, 2);   /* same 5 % bucket: not */
    fol_progress_update(&p, 5.5); /* the next bucket */
    fol_progress_update(&p, 6);
    p.last -= 31;                 /* 31 s without a line */
    fol_progress_update(&p, 6.5);
    fol_progress_break(&p);
    fol_progress_finish(&p, 100);
    rewind(log);
    char text[2048] = "";
    size_t n = fread(text, 1, sizeof text - 1, log);
    text[n] = '\0';
    fclose(log);
    cr_assert(strstr(text, "cells: 1.0% (step 1)") && strstr(text, "cells: 5.5% (step 1)") && strstr(text, "cells: 6.5% (step 1)"),
              "%s", text);
    cr_assert(!strstr(text, "cells: 2.0%") && !strstr(text, "cells: 6.0%"), "%s", text);
    cr_assert(strstr(text, "cells: 100.0%"), "%s", text);
    cr_assert(!strstr(text, "\n\n"), "a break on a plain stream printed an empty line: %s", text);
}

/* The cost model: growing costs more per cell the larger the clone (a step's relaxation
 * takes more iterations), steeply below the knee, mildly above it; work adds up. */
Test(run, clone_work_model)
{
    double k = FOL_PROGRESS_KNEE_CELLS;
    cr_assert_float_eq(fol_progress_clone_work(1, 300), fol_progress_clone_work(1, 40) + fol_progress_clone_work(40, 300), 1e-9);
    cr_assert_eq(fol_progress_clone_work(50, 20), 0.0);
    /* doubling costs 2^(p + 1) times more each time: 2^2.7 below the knee, 2^1.35 above */
    double lo = fol_progress_clone_work(k / 8, k / 4) / fol_progress_clone_work(k / 16, k / 8);
    double hi = fol_progress_clone_work(8 * k, 16 * k) / fol_progress_clone_work(4 * k, 8 * k);
    cr_assert_float_eq(lo, pow(2, FOL_PROGRESS_ITER_EXP_SMALL + 1), 1e-9);
    cr_assert_float_eq(hi, pow(2, FOL_PROGRESS_ITER_EXP_LARGE + 1), 1e-9);
}

/* An ensemble too large to keep (64 kappa values x 10^6 clones to doubling: about 400 GB
 * of step records) is refused before any clone runs. */
Test(run, huge_ensemble_is_refused_up_front)
{
    char text[4096] = "[scene]\nstages = cells, fit\n[cells]\ninitial = block\nclones = 1000000\nkappa = 0";
    for (int k = 1; k < 64; k++) /* continuation lines (indented): scene lines are short */
        snprintf(text + strlen(text), sizeof text - strlen(text), k % 16 ? ", %d" : ",\n    %d", k);
    strcat(text, "\n");
    fol_run_summary sum;
    fol_error err = {0};
    int rc = run_text(text, "/tmp/never.h5", NULL, 0, &sum, &err);
    cr_assert_eq(rc, FOL_EINPUT, "%s", err.msg);
    cr_assert(strstr(err.msg, "GB") && strstr(err.msg, "clones"), "%s", err.msg);
    cr_assert_eq(sum.clones_run, 0);
}

/* ---- the tissue checkpoint's record codec (src/tissue/tissue_record.c) ------------------------------- */

#include <math.h>

#include "tissue/tissue_record.h"

/* A result with every field distinct, its history n_history long (the rest stays 0). */
static void tissue_result_fill(fol_tissue_result *r, int seed, int n_history)
{
    memset(r, 0, sizeof *r);
    double *d[] = {&r->eps_xx, &r->eps_yy, &r->g[0], &r->g[1], &r->g[2], &r->t_lo, &r->t_hi,
                   &r->eig_lo, &r->eig_hi, &r->kh, &r->rho_h, &r->mode_fraction, &r->kh_cell,
                   &r->kh_analytic, &r->rho_analytic, &r->eps_analytic, &r->seconds};
    int *i[] = {&r->mode, &r->wave_m, &r->wave_m2, &r->n_neg, &r->tie, &r->mode_analytic,
                &r->el_x, &r->el_y, &r->el_z, &r->steps, &r->newton_its, &r->ranks};
    for (size_t k = 0; k < sizeof d / sizeof *d; k++)
        *d[k] = seed + 0.1 * (double)k + 1e-9;
    for (size_t k = 0; k < sizeof i / sizeof *i; k++)
        *i[k] = 100 * seed + (int)k - 3;
    r->dofs = 123456789012L + seed;
    r->n_history = n_history;
    for (int k = 0; k < n_history; k++)
        r->history[k] = (fol_tissue_load_step){k / 7.0, k % 3, k + seed, k % 2 ? NAN : -k * 1e-3};
}

/* Every field survives the round trip (NaN eigenvalues of the steps between the bracket
 * ends included, histories of 0, 1 and the maximum length), for chosen rows; a flipped
 * byte, a cut, or a count that does not match the index are refused. */
Test(run, tissue_records_round_trip_every_field_and_refuse_damage)
{
    enum { N = 4 };
    static fol_tissue_result res[N], back[3];
    const int hist[N] = {0, 1, FOL_TISSUE_MAX_HISTORY, 17};
    for (int k = 0; k < N; k++)
        tissue_result_fill(&res[k], k + 1, hist[k]);
    const int rows[3] = {3, 0, 2};
    fol_wbuf b = {0};
    fol_tissue_records_put(&b, res, rows, 3);
    cr_assert(!b.oom);
    cr_assert_eq(fol_tissue_records_get(b.p, b.len, 3, back, "t", NULL), FOL_OK);
    for (int k = 0; k < 3; k++)
        cr_assert_eq(memcmp(&back[k], &res[rows[k]], sizeof back[k]), 0, "record %d differs", k);
    fol_error err = {0};
    cr_assert_eq(fol_tissue_records_get(b.p, b.len, 2, back, "t", &err), FOL_EINPUT);
    cr_assert(strstr(err.msg, "index"), "%s", err.msg);
    b.p[b.len / 2] ^= 0x10;
    cr_assert_eq(fol_tissue_records_get(b.p, b.len, 3, back, "t", &err), FOL_EINPUT);
    cr_assert(strstr(err.msg, "checksum"), "%s", err.msg);
    b.p[b.len / 2] ^= 0x10;
    cr_assert_eq(fol_tissue_records_get(b.p, b.len - 9, 3, back, "t", &err), FOL_EINPUT);
    free(b.p);
}

/* The point in progress (FOLTIP01): every field of both phases survives the round trip
 * (the continuation's steps table, the amplitude control's state, the four vectors); a flipped byte, a cut, another
 * magic are refused. */
Test(run, tissue_point_in_progress_round_trips_and_refuses_damage)
{
    static tissue_snapshot s, back;
    enum { N = 37 };
    double v[TISSUE_SNAP_VECS][N];
    for (int i = 0; i < TISSUE_SNAP_VECS; i++)
        for (int j = 0; j < N; j++)
            v[i][j] = i * 1000 + j / 3.0 - 7;
    fol_tissue_post_step steps[3] = {{0.1, 0.9, {1.1, 1.2, 1.3}, 5e-3, 7, 0, 0.5},
                                     {0.2, 1.0, {1.2, 1.3, 1.4}, 0.1, 9, 1, 0.25},
                                     {0.3, 1.1, {1.3, 1.4, 1.5}, 0.3, 11, 0, -0.125}};
    for (int phase = 0; phase < 2; phase++) {
        s = (tissue_snapshot){.phase = phase, .next = phase ? 3 : 12, .factor_hi = 1, .nneg_hi = 2, .steps = 11,
                              .newton_its = 9876543210L, .t_lo = 0.1, .t_hi = phase ? -1.0 : 0.1001, .seconds = 2.5,
                              .amp = {0.5, -1.25, 0.1, 0.2, 0.3, 0.4}, .amp_n = phase ? 4 : 0,
                              .n = N, .vec = {v[0], v[1], v[2], v[3]}};
        tissue_result_fill(&s.res, 3, 12);
        fol_wbuf b = {0};
        fol_tissue_snapshot_put(&b, 5, &s, steps);
        cr_assert(!b.oom);
        int point = -1;
        fol_tissue_post_step *got = NULL;
        fol_error err = {0};
        cr_assert_eq(fol_tissue_snapshot_get(b.p, b.len, &point, &back, &got, "t", &err), FOL_OK, "%s", err.msg);
        cr_assert_eq(point, 5);
        cr_assert(back.phase == s.phase && back.next == s.next && back.factor_hi == 1 && back.nneg_hi == 2 &&
                  back.steps == 11 && back.newton_its == s.newton_its && back.t_lo == s.t_lo && back.t_hi == s.t_hi &&
                  back.seconds == s.seconds && back.n == N && back.amp_n == s.amp_n &&
                  !memcmp(back.amp, s.amp, sizeof s.amp));
        cr_assert_eq(memcmp(&back.res, &s.res, sizeof s.res), 0);
        for (int i = 0; i < TISSUE_SNAP_VECS; i++)
            cr_assert_eq(memcmp(back.vec[i], v[i], sizeof v[i]), 0, "vector %d", i);
        cr_assert(phase ? got && !memcmp(got, steps, sizeof steps) : !got);
        tissue_snapshot_free(&back);
        free(got);
        b.p[b.len / 2] ^= 0x20;
        cr_assert_eq(fol_tissue_snapshot_get(b.p, b.len, &point, &back, &got, "t", &err), FOL_EINPUT);
        cr_assert(strstr(err.msg, "checksum") && !back.vec[0] && !got, "%s", err.msg);
        b.p[b.len / 2] ^= 0x20;
        cr_assert_eq(fol_tissue_snapshot_get(b.p, b.len - 20, &point, &back, &got, "t", &err), FOL_EINPUT);
        b.p[7] = '9';
        cr_assert_eq(fol_tissue_snapshot_get(b.p, b.len, &point, &back, &got, "t", &err), FOL_EINPUT);
        cr_assert(strstr(err.msg, "another version"), "%s", err.msg);
        free(b.p);
    }
}
