/* results: the result schema (doc/results.md), written from a run's state, and the
 * clone-quality summary `folia info` reads back from it. */
#include "run/results.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "folia_config.h"
#include "cells/growth.h"

/* ---- provenance and scene -------------------------------------------------------------- */

static int write_scene(fol_h5 *h, const fol_scene *sc, fol_error *err)
{
    char *resolved = fol_scene_resolved_text(sc);
    if (!resolved)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    int rc = fol_h5_write_text(h, "/scene/text", sc->text, err);
    if (!rc)
        rc = fol_h5_write_text(h, "/scene/resolved", resolved, err);
    free(resolved);
    char name[160], val[4096];
    for (size_t i = 0; !rc && i < fol_scene_param_count(); i++) {
        fol_param_doc d;
        fol_scene_param_doc(i, &d);
        snprintf(name, sizeof name, "%s.%s", d.section, d.key);
        fol_scene_format_value(&sc->p, i, val, sizeof val);
        rc = fol_h5_attr_text(h, "/scene", name, val, err);
    }
    return rc;
}

int fol_results_write_provenance(const run_ctx *x, fol_h5 *h, const char *kind, fol_error *err)
{
    char date[64], stages[64];
    time_t now = time(NULL);
    struct tm tm;
    gmtime_r(&now, &tm);
    strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", &tm);
    fol_stages_format(x->p->stages, stages, sizeof stages);
    int rc = fol_h5_attr_text(h, "/", "folia_version", FOL_VERSION, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "git_revision", FOL_GIT_REV, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "kind", kind, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "scene_name", x->p->name, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "scene_path", x->sc->path, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "stages", stages, err);
    if (!rc) {
        char seed[32];
        snprintf(seed, sizeof seed, "%llu", (unsigned long long)x->p->seed);
        rc = fol_h5_attr_text(h, "/", "seed", seed, err);
    }
    if (!rc) rc = fol_h5_attr_i64(h, "/", "threads", x->threads, err);
    if (!rc && x->ranks > 1) /* how it ran, like threads; absent from one process's files */
        rc = fol_h5_attr_i64(h, "/", "mpi_ranks", x->ranks, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "date", date, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "command_line", x->o->command_line ? x->o->command_line : "", err);
    if (!rc) rc = write_scene(h, x->sc, err);
    return rc;
}

/* ---- cells ------------------------------------------------------------------------------ */

/* Per-clone series, concatenated over the clones of one kappa (column `clone`). */
/* The columns of /cells/kappa_i/series: one row per step record of every clone, in clone
 * order; the relaxation columns hold (growth, division) pairs. */
typedef struct series_cols {
    size_t total;
    int32_t *clone, *step, *div, *iters, *capped, *unb, *rem;
    int64_t *cells, *offs;
    double *move, *dcn, *mm, *res, *F, *det, *cond;
} series_cols;

static void series_free(series_cols *sc)
{
    free(sc->clone); free(sc->step); free(sc->div); free(sc->iters); free(sc->capped); free(sc->unb);
    free(sc->rem); free(sc->move); free(sc->cells); free(sc->offs);
    free(sc->dcn); free(sc->mm); free(sc->res); free(sc->F); free(sc->det); free(sc->cond);
}

static int series_alloc(series_cols *sc, size_t total, int n_clones, fol_error *err)
{
    memset(sc, 0, sizeof *sc);
    sc->total = total;
    sc->clone = malloc(total * sizeof *sc->clone + 1), sc->step = malloc(total * sizeof *sc->step + 1);
    sc->div = malloc(total * sizeof *sc->div + 1), sc->iters = malloc(2 * total * sizeof *sc->iters + 1);
    sc->capped = malloc(2 * total * sizeof *sc->capped + 1);
    sc->unb = malloc(2 * total * sizeof *sc->unb + 1), sc->rem = malloc(2 * total * sizeof *sc->rem + 1);
    sc->move = malloc(2 * total * sizeof *sc->move + 1);
    sc->cells = malloc(total * sizeof *sc->cells + 1), sc->offs = malloc(((size_t)n_clones + 1) * sizeof *sc->offs);
    sc->dcn = malloc(total * sizeof *sc->dcn + 1), sc->mm = malloc(total * sizeof *sc->mm + 1);
    sc->res = malloc(2 * total * sizeof *sc->res + 1), sc->F = malloc(9 * total * sizeof *sc->F + 1);
    sc->det = malloc(total * sizeof *sc->det + 1), sc->cond = malloc(total * sizeof *sc->cond + 1);
    if (!sc->clone || !sc->step || !sc->div || !sc->iters || !sc->capped || !sc->unb || !sc->rem || !sc->move ||
        !sc->cells || !sc->offs || !sc->dcn || !sc->mm || !sc->res || !sc->F || !sc->det || !sc->cond) {
        series_free(sc);
        return fol_error_set(err, FOL_ENOMEM, "out of memory writing series");
    }
    return FOL_OK;
}

/* Row k from clone c's record s (max_move in units of r0). */
static void series_row(series_cols *sc, size_t k, int c, const fol_step_record *s, double r0)
{
    const fol_relax_stats *rx[2] = {&s->relax_growth, &s->relax_division};
    sc->clone[k] = c;
    sc->step[k] = s->step;
    sc->cells[k] = (int64_t)s->cells;
    sc->div[k] = s->divisions;
    sc->dcn[k] = s->dcn;
    for (int a = 0; a < 2; a++) {
        sc->iters[2 * k + a] = rx[a]->iterations;
        sc->res[2 * k + a] = rx[a]->residual;
        sc->capped[2 * k + a] = rx[a]->capped;
        sc->rem[2 * k + a] = rx[a]->remasses;
        sc->unb[2 * k + a] = rx[a]->unbonded;
        sc->move[2 * k + a] = rx[a]->max_move / r0;
    }
    memcpy(sc->F + 9 * k, s->F, sizeof s->F);
    sc->det[k] = s->detF;
    sc->cond[k] = s->fit_cond;
}

static int series_write(fol_h5 *h, const series_cols *sc, const char *g, int n_clones, int fit, fol_error *err)
{
    char path[192];
    size_t total = sc->total, d2[2] = {total, 2}, d9[2] = {total, 9}, no = (size_t)n_clones + 1;
    int rc = FOL_OK;
#define W(kind, name, data, rank, dims) \
    if (!rc) { snprintf(path, sizeof path, "%s/%s", g, name); rc = fol_h5_write_##kind(h, path, data, rank, dims, err); }
    W(i32, "clone", sc->clone, 1, &total)
    W(i64, "offsets", sc->offs, 1, &no)
    W(i32, "step", sc->step, 1, &total)
    W(i64, "cells", sc->cells, 1, &total)
    W(i32, "divisions", sc->div, 1, &total)
    W(f64, "dcn", sc->dcn, 1, &total)
    W(f64, "dcn_moving_max", sc->mm, 1, &total)
    W(i32, "relax_iterations", sc->iters, 2, d2)
    W(f64, "relax_residual", sc->res, 2, d2)
    W(i32, "relax_capped", sc->capped, 2, d2)
    W(i32, "relax_unbonded", sc->unb, 2, d2)
    W(i32, "relax_mass_updates", sc->rem, 2, d2)
    W(f64, "relax_max_move", sc->move, 2, d2)
    if (fit) {
        W(f64, "F", sc->F, 2, d9)
        W(f64, "detF", sc->det, 1, &total)
        W(f64, "fit_condition", sc->cond, 1, &total)
    }
#undef W
    return rc;
}

static int write_series(fol_h5 *h, const run_ctx *x, int ki, fol_error *err)
{
    const kappa_result *r = &x->kr[ki];
    size_t total = 0;
    for (int c = 0; c < r->n_clones; c++)
        total += r->len[c];
    series_cols sc;
    int rc = series_alloc(&sc, total, r->n_clones, err);
    if (rc)
        return rc;
    size_t k = 0;
    int window = fol_dcn_window(&x->p->cells);
    for (int c = 0; !rc && c < r->n_clones; c++) {
        sc.offs[c] = (int64_t)k;
        size_t k0 = k;
        for (size_t i = 0; i < r->len[c]; i++, k++)
            series_row(&sc, k, c, &r->hist[c][i], x->p->mech.r0);
        rc = fol_dcn_moving_max(sc.dcn + k0, r->len[c], window, sc.mm + k0, err);
    }
    sc.offs[r->n_clones] = (int64_t)k;
    char g[128];
    snprintf(g, sizeof g, "/cells/kappa_%d/series", ki);
    if (!rc)
        rc = series_write(h, &sc, g, r->n_clones, x->p->stages & FOL_STAGE_FIT, err);
    if (!rc)
        rc = fol_h5_attr_i64(h, g, "dcn_window", window, err);
    series_free(&sc);
    return rc;
}

static int write_quality(fol_h5 *h, const run_ctx *x, int ki, fol_error *err)
{
    const kappa_result *r = &x->kr[ki];
    size_t nc = (size_t)r->n_clones;
    int32_t *iv = malloc(6 * nc * sizeof *iv + 1);
    double *mv = malloc(nc * sizeof *mv + 1);
    int rc = !iv || !mv ? fol_error_set(err, FOL_ENOMEM, "out of memory writing clone quality") : FOL_OK;
    for (size_t c = 0; !rc && c < nc; c++) {
        const fol_clone_quality *q = &r->quality[c];
        iv[c] = (int32_t)q->flags;
        iv[nc + c] = q->detached;
        iv[2 * nc + c] = q->lost_markers;
        iv[3 * nc + c] = q->capped;
        iv[4 * nc + c] = q->max_move_step;
        iv[5 * nc + c] = q->capped_step;
        mv[c] = q->max_move / x->p->mech.r0;
    }
    char g[128], path[192];
    snprintf(g, sizeof g, "/cells/kappa_%d/quality", ki);
    if (!rc) rc = fol_h5_group(h, g, err);
#define W(kind, name, data)     if (!rc) { snprintf(path, sizeof path, "%s/%s", g, name); rc = fol_h5_write_##kind(h, path, data, 1, &nc, err); }
    W(i32, "flags", iv)
    W(i32, "detached", iv + nc)
    W(i32, "lost_markers", iv + 2 * nc)
    W(i32, "capped", iv + 3 * nc)
    W(f64, "max_move", mv)
    W(i32, "max_move_step", iv + 4 * nc)
    W(i32, "capped_step", iv + 5 * nc)
#undef W
    if (!rc) rc = fol_h5_attr_i64(h, g, "clones_flagged", r->n_flagged, err);
    for (int i = 0; !rc && i < FOL_QUALITY_NFLAGS; i++) {
        char name[64];
        snprintf(name, sizeof name, "clones_%s", fol_quality_flag_name(i));
        rc = fol_h5_attr_i64(h, g, name, r->flagged[i], err);
    }
    if (!rc)
        rc = fol_h5_attr_text(h, g, "definitions",
                              "flags: bit 0 detached (a cell without a bond at the end), bit 1 capped (a "
                              "relaxation reached relax.max_iter), bit 2 moved (a cell moved more than "
                              "relax.max_move r0 in one relaxation), bit 3 lost_marker (a fiducial marker "
                              "without a bond at the end); max_move in r0; capped_step the step of the first "
                              "capped relaxation (-1: none). See doc/validity.md.", err);
    free(iv);
    free(mv);
    return rc;
}

int fol_results_write_cells(fol_h5 *h, const run_ctx *x, fol_error *err)
{
    int rc = FOL_OK;
    for (int ki = 0; !rc && ki < x->p->cells.n_kappa; ki++) {
        const kappa_result *r = &x->kr[ki];
        char g[128];
        snprintf(g, sizeof g, "/cells/kappa_%d", ki);
        rc = fol_h5_group(h, g, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "kappa", x->p->cells.kappa[ki], err);
        if (!rc) rc = fol_h5_attr_i64(h, g, "clones", r->n_clones, err);
        if (!rc && x->p->out.series)
            rc = write_series(h, x, ki, err);
        if (!rc)
            rc = write_quality(h, x, ki, err);
        /* per-clone summary: always written (small) */
        int64_t *fc = malloc(r->n_clones * sizeof *fc + 1), *st = malloc(r->n_clones * sizeof *st + 1);
        int64_t *it = malloc(r->n_clones * sizeof *it + 1);
        if (!fc || !st || !it)
            rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
        for (int c = 0; !rc && c < r->n_clones; c++) {
            const fol_step_record *last = &r->hist[c][r->len[c] - 1];
            fc[c] = (int64_t)last->cells;
            st[c] = last->step;
            it[c] = 0;
            for (size_t i = 0; i < r->len[c]; i++)
                it[c] += r->hist[c][i].relax_growth.iterations + r->hist[c][i].relax_division.iterations;
        }
        size_t nc = (size_t)r->n_clones;
        char path[192];
        if (!rc) { snprintf(path, sizeof path, "%s/final_cells", g); rc = fol_h5_write_i64(h, path, fc, 1, &nc, err); }
        if (!rc) { snprintf(path, sizeof path, "%s/final_step", g); rc = fol_h5_write_i64(h, path, st, 1, &nc, err); }
        if (!rc) { snprintf(path, sizeof path, "%s/relax_iterations_total", g); rc = fol_h5_write_i64(h, path, it, 1, &nc, err); }
        free(fc); free(st); free(it);
    }
    if (!rc)
        rc = fol_frames_write(h, &x->frames, err);
    if (!rc && x->frames.n)
        rc = fol_h5_attr_text(h, "/cells", "position_unit", "um", err);
    return rc;
}

/* ---- fit ---------------------------------------------------------------------------------- */

int fol_results_write_fit(fol_h5 *h, const run_ctx *x, fol_error *err)
{
    int rc = FOL_OK;
    char g[128], path[192];
    for (int ki = 0; !rc && ki < x->p->cells.n_kappa; ki++) {
        const fol_ensemble_stats *st = &x->kr[ki].stats;
        snprintf(g, sizeof g, "/fit/kappa_%d", ki);
        size_t n = st->n_steps, d9[2] = {n, 9}, nine = 9, six = 6, three = 3;
        int32_t *cnt = malloc(2 * n * sizeof *cnt + 1);
        if (!cnt)
            return fol_error_set(err, FOL_ENOMEM, "out of memory");
        for (size_t k = 0; k < n; k++) {
            cnt[k] = st->n_running[k];
            cnt[n + k] = st->n_valid[k];
        }
        rc = fol_h5_group(h, g, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "kappa", x->p->cells.kappa[ki], err);
        if (!rc) rc = fol_h5_attr_i64(h, g, "clones", st->n_clones, err);
        if (!rc) rc = fol_h5_attr_i64(h, g, "clones_with_final_F", st->n_final, err);
        if (!rc) rc = fol_h5_attr_i64(h, g, "clones_excluded", st->n_excluded, err);
        if (!rc) rc = fol_h5_attr_i64(h, g, "keep_flagged", x->p->fit.keep_flagged, err);
#define W(kind, name, data, rank, dims) \
    if (!rc) { snprintf(path, sizeof path, "%s/%s", g, name); rc = fol_h5_write_##kind(h, path, data, rank, dims, err); }
        W(f64, "F_mean", st->F_mean, 2, d9)
        W(f64, "F_std", st->F_std, 2, d9)
        W(f64, "detF_mean", st->detF_mean, 1, &n)
        W(f64, "detF_std", st->detF_std, 1, &n)
        W(i32, "n_running", cnt, 1, &n)
        W(i32, "n_valid", cnt + n, 1, &n)
        W(f64, "final_F_mean", st->final_F_mean, 1, &nine)
        W(f64, "final_F_std", st->final_F_std, 1, &nine)
        W(f64, "final_F_sem", st->final_F_sem, 1, &nine)
        W(f64, "offdiag_mean", st->offdiag_mean, 1, &six)
        W(f64, "offdiag_sem", st->offdiag_sem, 1, &six)
        W(f64, "eps", st->eps, 1, &three)
#undef W
        if (!rc) rc = fol_h5_attr_f64(h, g, "final_detF_mean", st->final_detF_mean, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "final_detF_std", st->final_detF_std, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "aniso_ratio", st->aniso_ratio, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "aniso_ratio_xz", st->aniso_ratio_xz, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "eps_ratio", st->eps_ratio, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "eps_ratio_z", st->eps_ratio_z, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "final_cells_mean", st->final_cells_mean, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "final_step_mean", st->final_step_mean, err);
        free(cnt);
    }
    if (!rc)
        rc = fol_h5_attr_text(h, "/fit", "definitions",
                              "aniso_ratio = (F_xx - 1)/(F_yy - 1) of the mean final F; eps_i = 1 - 1/F_ii; "
                              "eps_ratio = eps_yy/eps_xx (what the stability stage takes), eps_ratio_z = eps_zz/eps_xx. Per-step rows: a clone "
                              "that has stopped holds its final value.", err);
    return rc;
}

/* ---- stability and planes ------------------------------------------------------------------ */

int fol_results_write_onsets(fol_h5 *h, const char *g, const fol_onset *on, size_t n, fol_error *err)
{
    double *v = malloc(6 * n * sizeof *v + 1);
    int32_t *mode = malloc(2 * n * sizeof *mode + 1);
    if (!v || !mode) {
        free(v); free(mode);
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    }
    for (size_t i = 0; i < n; i++) {
        v[i] = on[i].eps_xx; v[n + i] = on[i].eps_yy; v[2 * n + i] = on[i].lambda;
        v[3 * n + i] = on[i].eta; v[4 * n + i] = on[i].kh; v[5 * n + i] = on[i].rho_h;
        mode[i] = on[i].mode; mode[n + i] = on[i].tie;
    }
    static const char *names[] = {"eps_xx", "eps_yy", "lambda", "eta", "kh", "rho_h"};
    char path[192];
    int rc = fol_h5_group(h, g, err);
    for (int k = 0; !rc && k < 6; k++) {
        snprintf(path, sizeof path, "%s/%s", g, names[k]);
        rc = fol_h5_write_f64(h, path, v + k * n, 1, &n, err);
    }
    if (!rc) { snprintf(path, sizeof path, "%s/mode", g); rc = fol_h5_write_i32(h, path, mode, 1, &n, err); }
    if (!rc) { snprintf(path, sizeof path, "%s/tie", g); rc = fol_h5_write_i32(h, path, mode + n, 1, &n, err); }
    if (!rc) rc = fol_h5_attr_text(h, g, "mode_names", "0 = uniaxial-x1, 1 = uniaxial-x2, 2 = checkerboard, 3 = oblique", err);
    free(v);
    free(mode);
    return rc;
}

int fol_results_write_planes_group(fol_h5 *h, fol_error *err)
{
    int rc = fol_h5_group(h, "/planes", err);
    if (!rc) rc = fol_h5_attr_text(h, "/planes", "cuts", "sagittal (X1-X3), transverse (X1-X2), coronal (X2-X3)", err);
    if (!rc) rc = fol_h5_attr_text(h, "/planes", "classes", "horizontal [0, 30), oblique [30, 60), vertical [60, 90] degrees", err);
    return rc;
}

int fol_results_write_planes_kappa(fol_h5 *h, int ki, double kappa, const fol_plane_stats *st,
                                   fol_error *err)
{
    char g[64], path[128];
    snprintf(g, sizeof g, "/planes/kappa_%d", ki);
    size_t nb = (size_t)st->bins, d3[2] = {3, 3}, dh[2] = {3, nb}, three = 3;
    int64_t *hist = malloc(3 * nb * sizeof *hist), deg[3];
    if (!hist)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    for (int c = 0; c < 3; c++) {
        deg[c] = (int64_t)st->degenerate[c];
        for (size_t b = 0; b < nb; b++)
            hist[c * nb + b] = (int64_t)st->hist[c][b];
    }
    int rc = fol_h5_group(h, g, err);
    if (!rc) rc = fol_h5_attr_f64(h, g, "kappa", kappa, err);
    if (!rc) rc = fol_h5_attr_i64(h, g, "samples", (int64_t)st->samples, err);
    if (!rc) { snprintf(path, sizeof path, "%s/fractions", g); rc = fol_h5_write_f64(h, path, &st->fractions[0][0], 2, d3, err); }
    if (!rc) { snprintf(path, sizeof path, "%s/stderr", g); rc = fol_h5_write_f64(h, path, &st->stderr_[0][0], 2, d3, err); }
    if (!rc) { snprintf(path, sizeof path, "%s/histogram", g); rc = fol_h5_write_i64(h, path, hist, 2, dh, err); }
    if (!rc) { snprintf(path, sizeof path, "%s/degenerate", g); rc = fol_h5_write_i64(h, path, deg, 1, &three, err); }
    free(hist);
    return rc;
}

/* ---- what `folia info` reads back ----------------------------------------------------------- */

/* One kappa's quality group: the flagged clones, one line (or JSON object) each. */
static void describe_quality_kappa(fol_h5 *h, int ki, FILE *f, int json)
{
    char g[96], path[160];
    snprintf(g, sizeof g, "/cells/kappa_%d", ki);
    static const char *const names[] = {"flags", "detached", "lost_markers", "capped", "max_move_step",
                                        "capped_step"};
    int32_t *v[6] = {0};
    double *move = NULL, kappa = NAN, excluded = -1.0;
    size_t n = 0, m;
    int ok = 1;
    for (int i = 0; i < 6; i++) {
        snprintf(path, sizeof path, "%s/quality/%s", g, names[i]);
        ok &= !fol_h5_read_array(h, path, 'i', (void **)&v[i], &m, NULL) && (i == 0 || m == n);
        if (i == 0)
            n = m;
    }
    snprintf(path, sizeof path, "%s/quality/max_move", g);
    ok &= !fol_h5_read_array(h, path, 'd', (void **)&move, &m, NULL) && m == n;
    fol_h5_read_attr_f64(h, g, "kappa", &kappa, NULL);
    snprintf(path, sizeof path, "/fit/kappa_%d", ki);
    if (fol_h5_exists(h, path))
        fol_h5_read_attr_f64(h, path, "clones_excluded", &excluded, NULL);
    if (ok) {
        int flagged = 0, by[FOL_QUALITY_NFLAGS] = {0};
        for (size_t c = 0; c < n; c++) {
            flagged += v[0][c] != 0;
            for (int i = 0; i < FOL_QUALITY_NFLAGS; i++)
                by[i] += (v[0][c] >> i) & 1;
        }
        if (json) {
            fprintf(f, "%s{\"kappa_index\": %d, \"kappa\": %.10g, \"clones\": %zu, \"flagged\": %d", ki ? ", " : "",
                    ki, kappa, n, flagged);
            for (int i = 0; i < FOL_QUALITY_NFLAGS; i++)
                fprintf(f, ", \"%s\": %d", fol_quality_flag_name(i), by[i]);
            if (excluded >= 0)
                fprintf(f, ", \"excluded_from_fit\": %.0f", excluded);
            fputs(", \"flagged_clones\": [", f);
        } else {
            fprintf(f, "  kappa %g: %zu clones, %d flagged", kappa, n, flagged);
            for (int i = 0, k = 0; i < FOL_QUALITY_NFLAGS; i++)
                if (by[i])
                    fprintf(f, "%s%s %d", k++ ? ", " : " (", fol_quality_flag_name(i), by[i]);
            fputs(flagged ? ")" : "", f);
            if (excluded >= 0)
                fprintf(f, "; left out of F: %.0f", excluded);
            fputc('\n', f);
        }
        for (size_t c = 0, k = 0; c < n; c++) {
            if (!v[0][c])
                continue;
            if (json) {
                fprintf(f, "%s{\"clone\": %zu, \"flags\": [", k++ ? ", " : "", c);
                for (int i = 0, q = 0; i < FOL_QUALITY_NFLAGS; i++)
                    if ((v[0][c] >> i) & 1)
                        fprintf(f, "%s\"%s\"", q++ ? ", " : "", fol_quality_flag_name(i));
                fprintf(f, "], \"detached\": %d, \"lost_markers\": %d, \"capped\": %d, \"capped_step\": %d, "
                        "\"max_move_r0\": %.4g, \"max_move_step\": %d}", v[1][c], v[2][c], v[3][c], v[5][c], move[c],
                        v[4][c]);
            } else {
                fprintf(f, "    clone %zu: detached cells %d, lost markers %d, capped relaxations %d", c, v[1][c], v[2][c],
                        v[3][c]);
                if (v[3][c])
                    fprintf(f, " (the first at step %d)", v[5][c]);
                fprintf(f, ", largest move %.3g r0 (step %d)\n", move[c], v[4][c]);
            }
        }
        if (json)
            fputs("]}", f);
    }
    for (int i = 0; i < 6; i++)
        free(v[i]);
    free(move);
}

void fol_run_describe_quality(const char *path, FILE *f, int json)
{
    fol_h5 h;
    if (fol_h5_open_read(&h, path, NULL))
        return;
    char g[64];
    snprintf(g, sizeof g, "/cells/kappa_0/quality");
    if (fol_h5_exists(&h, g)) {
        fputs(json ? ", \"quality\": [" : "quality (doc/validity.md):\n", f);
        for (int ki = 0;; ki++) {
            snprintf(g, sizeof g, "/cells/kappa_%d/quality", ki);
            if (!fol_h5_exists(&h, g))
                break;
            describe_quality_kappa(&h, ki, f, json);
        }
        if (json)
            fputs("]", f);
    }
    fol_h5_close(&h);
}
