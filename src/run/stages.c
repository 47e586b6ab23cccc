/* stages: the stage drivers of a run.  The cells stage steps a single clone here (so it
 * can write frames, checkpoint and stop on a signal) or hands an ensemble to
 * fol_ensemble_run with hooks that keep each finished clone. */
#include "run/stages.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/linalg.h"
#include "core/progress.h"
#include "folia/quality.h"
#include "folia/vmf.h"
#include "folia/stability.h"

#include "run/cells_common.h"
#include "run/checkpoint.h"
#include "run/distribute.h"
#include "run/results.h"
#include "cells/step_record.h"

/* ---- cells stage -------------------------------------------------------------------------- */

/* Clones of r finished (kept when they finished, or read from a checkpoint). */
static int clones_done(const kappa_result *r)
{
    int done = 0;
    for (int ci = 0; ci < r->n_clones; ci++)
        done += r->hist[ci] != NULL;
    return done;
}

/* "12 of 4000 clones finished, every kappa counted" for an interruption message: what the
 * checkpoint holds, not only the kappa that was running. */
static void finished_in_all(const run_ctx *x, char *buf, size_t len)
{
    int done = 0, total = 0;
    for (int ki = 0; ki < x->p->cells.n_kappa; ki++) {
        done += clones_done(&x->kr[ki]);
        total += x->kr[ki].n_clones;
    }
    snprintf(buf, len, "%d of %d clone%s finished, every kappa counted", done, total, total == 1 ? "" : "s");
}

static int keep_history(kappa_result *r, int ci, const fol_sim *s, fol_error *err)
{
    r->len[ci] = fol_sim_history_len(s);
    return fol_step_records_dup(fol_sim_history(s), r->len[ci], &r->hist[ci], err);
}

/* The cells stage's progress: one bar over every clone of every kappa value, counted in
 * the work the cost model expects (core/progress.h), so a clone of 300 cells weighs what
 * its growth costs, not its cell count. */
typedef struct cells_progress {
    fol_progress bar;
    double n0, n_end;   /* a clone's cell counts at the start and at its stop rule */
    int by_steps;       /* no cell target (max_steps only): work is counted in steps */
    double clone_work;  /* one clone's work */
    double done;        /* finished clones' work (this run's and a checkpoint's) */
} cells_progress;

static void cells_progress_start(cells_progress *cp, const run_ctx *x)
{
    const fol_params *p = x->p;
    memset(cp, 0, sizeof *cp);
    cp->n0 = fol_cells_start(p);
    cp->n_end = fol_cells_target(p, cp->n0);
    cp->by_steps = !(cp->n_end > cp->n0);
    cp->clone_work = fol_cells_clone_cost(p);
    double total = 0;
    for (int ki = 0; ki < p->cells.n_kappa; ki++) {
        total += x->kr[ki].n_clones * cp->clone_work;
        for (int ci = 0; ci < x->kr[ki].n_clones; ci++)
            cp->done += x->kr[ki].hist[ci] ? cp->clone_work : 0; /* finished before a checkpoint */
    }
    fol_progress_start(&cp->bar, x->o->progress, "cells", total, "work");
    cp->bar.base = cp->done;
}

/* A clone in progress with `cells` cells after `step` steps: the bar there. */
static void cells_progress_clone(cells_progress *cp, const run_ctx *x, int ki, size_t cells, int step)
{
    double w = cp->by_steps ? step : fol_progress_clone_work(cp->n0, (double)cells);
    fol_progress_detail(&cp->bar, "kappa %g (%d of %d), %zu of %.0f cells", x->p->cells.kappa[ki], ki + 1,
                        x->p->cells.n_kappa, cells, cp->n_end);
    fol_progress_update(&cp->bar, cp->done + fmin(w, cp->clone_work));
}

/* One clone, stepped here so it can write frames, checkpoint and stop on a signal. */
static int run_single(run_ctx *x, int ki, fol_sim *s, cells_progress *cp, fol_error *err)
{
    const fol_params *p = x->p;
    int rc = FOL_OK;
    int resumed = s != NULL; /* its frames so far came with the checkpoint */
    if (!s) {
        rc = fol_sim_create(&s, p, ki, 0, err);
        if (rc)
            return rc;
    }
    x->sum->clones_run++;
    const fol_clone *c = fol_sim_clone(s);
    if (resumed) /* the work it did before the checkpoint is not this run's rate */
        cp->bar.base += cp->by_steps ? (double)(fol_sim_history_len(s) - 1) : fol_progress_clone_work(cp->n0, (double)c->n);
    if (!resumed) /* the initial relaxation (step 0) may have reached the cap too */
        x->sum->warnings += fol_stage_count_capped_step(x, &cp->bar, ki, 0, &fol_sim_history(s)[0]);
    if (!resumed && p->out.frame_every > 0)
        rc = fol_frames_add(&x->frames, ki, 0, 0, c, err);
    while (!rc && !fol_sim_finished(s)) {
        if (x->o->stop && *x->o->stop) {
            rc = fol_ckpt_write(x, s, ki, err);
            char all[96];
            finished_in_all(x, all, sizeof all);
            if (!rc)
                rc = fol_error_set(err, FOL_EINTERRUPT,
                                   "interrupted at step %zu of kappa %g's clone (%s); checkpoint written to %s (continue with --resume)",
                                   fol_sim_history_len(s) - 1, p->cells.kappa[ki], all, x->ckpt_path);
            break;
        }
        fol_step_record rec;
        rc = fol_sim_step(s, &rec, err);
        if (rc)
            break;
        x->sum->warnings += fol_stage_count_capped_step(x, &cp->bar, ki, 0, &rec);
        if (p->out.frame_every > 0 && rec.step % p->out.frame_every == 0)
            rc = fol_frames_add(&x->frames, ki, 0, rec.step, fol_sim_clone(s), err);
        cells_progress_clone(cp, x, ki, rec.cells, rec.step);
        if (!rc && fol_ckpt_due(x))
            rc = fol_ckpt_write(x, s, ki, err);
    }
    if (!rc) {
        cp->done += cp->clone_work;
        int last = (int)fol_sim_history_len(s) - 1;
        if (p->out.final_frame && !(p->out.frame_every > 0 && last % p->out.frame_every == 0))
            rc = fol_frames_add(&x->frames, ki, 0, last, fol_sim_clone(s), err);
    }
    if (!rc)
        rc = keep_history(&x->kr[ki], 0, s, err);
    fol_sim_destroy(s);
    return rc;
}

typedef struct hook_ctx {
    run_ctx *x;
    int ki;
    cells_progress *cp;
    int done;
    int rc;
    fol_error err;
} hook_ctx;

static void on_clone_done(void *ctx, int ci, const fol_sim *s)
{
    hook_ctx *hc = ctx;
    run_ctx *x = hc->x;
    size_t n = fol_sim_history_len(s);
    x->sum->warnings += fol_stage_count_capped(x, &hc->cp->bar, hc->ki, ci, fol_sim_history(s), n);
    if (!hc->rc && x->p->out.final_frame)
        hc->rc = fol_frames_add(&x->frames, hc->ki, ci, (int)n - 1, fol_sim_clone(s), &hc->err);
    /* kept now, so a checkpoint (periodic, or on a signal) holds every finished clone */
    if (!hc->rc)
        hc->rc = keep_history(&x->kr[hc->ki], ci, s, &hc->err);
    if (!hc->rc && fol_ckpt_due(x))
        hc->rc = fol_ckpt_write(x, NULL, hc->ki, &hc->err);
    hc->cp->done += hc->cp->clone_work;
    fol_progress_detail(&hc->cp->bar, "kappa %g (%d of %d), clone %d of %d", x->p->cells.kappa[hc->ki], hc->ki + 1,
                        x->p->cells.n_kappa, ++hc->done, x->kr[hc->ki].n_clones);
    fol_progress_update(&hc->cp->bar, hc->cp->done);
}
static int run_ensemble(run_ctx *x, int ki, cells_progress *cp, fol_error *err)
{
    kappa_result *r = &x->kr[ki];
    int before = clones_done(r); /* finished before a checkpoint */
    hook_ctx hc = {x, ki, cp, before, FOL_OK, {0}};
    fol_ensemble_hooks hooks = {.ctx = &hc, .stop = x->o->stop, .on_clone_done = on_clone_done, .on_progress = NULL,
                                .have = (const fol_step_record *const *)r->hist, .have_len = r->len};
    fol_ensemble ens;
    int rc = fol_ensemble_run(x->p, ki, &hooks, &ens, err);
    x->sum->clones_run += r->n_clones - before;
    if (!rc && hc.rc)
        rc = fol_error_set(err, hc.rc, "%s", hc.err.msg);
    if (rc == FOL_EINTERRUPT) {
        int done = clones_done(r);
        char all[96];
        finished_in_all(x, all, sizeof all);
        fol_error ce;
        int crc = fol_ckpt_write(x, NULL, ki, &ce);
        rc = crc ? fol_error_set(err, crc, "interrupted in kappa %g (%d of its %d clones finished; %s); %s",
                                 x->p->cells.kappa[ki], done, r->n_clones, all, ce.msg)
                 : fol_error_set(err, FOL_EINTERRUPT,
                                 "interrupted in kappa %g (%d of its %d clones finished; %s); checkpoint written to %s (continue with --resume)",
                                 x->p->cells.kappa[ki], done, r->n_clones, all, x->ckpt_path);
    }
    for (int ci = 0; !rc && ci < r->n_clones; ci++) {
        if (r->hist[ci]) /* kept when it finished, or from the checkpoint */
            continue;
        r->len[ci] = ens.len[ci]; /* taken over, not copied */
        r->hist[ci] = ens.hist[ci];
        ens.hist[ci] = NULL;
    }
    fol_ensemble_free(&ens);
    fol_frames_sort(&x->frames);
    return rc;
}

/* ---- clone quality (folia/quality.h) -------------------------------------------------------- */

static int compute_quality(run_ctx *x, fol_error *err)
{
    double max_move = x->p->relax.max_move * x->p->mech.r0;
    for (int ki = 0; ki < x->p->cells.n_kappa; ki++) {
        kappa_result *r = &x->kr[ki];
        r->quality = malloc((size_t)r->n_clones * sizeof *r->quality);
        if (!r->quality)
            return fol_error_set(err, FOL_ENOMEM, "out of memory for %d clones' quality", r->n_clones);
        for (int c = 0; c < r->n_clones; c++) {
            fol_clone_quality *q = &r->quality[c];
            fol_clone_quality_of(r->hist[c], r->len[c], max_move, q);
            r->n_flagged += q->flags != 0;
            for (int i = 0; i < FOL_QUALITY_NFLAGS; i++)
                r->flagged[i] += (q->flags >> i) & 1u;
        }
    }
    return FOL_OK;
}

/* "detached 3, capped 1" for the flags with clones */
static void flag_counts(const kappa_result *r, char *buf, size_t len)
{
    size_t k = 0;
    buf[0] = 0;
    for (int i = 0; i < FOL_QUALITY_NFLAGS && k < len; i++)
        if (r->flagged[i])
            k += (size_t)snprintf(buf + k, len - k, "%s%s %d", k ? ", " : "", fol_quality_flag_name(i),
                                  r->flagged[i]);
}

/* Every kappa's clones in this process (under MPI: on rank 0 alone). */
static int cells_here(run_ctx *x, fol_sim *resumed, int rki, fol_error *err)
{
    const fol_params *p = x->p;
    int rc = FOL_OK;
    cells_progress cp;
    cells_progress_start(&cp, x);
    for (int ki = 0; ki < p->cells.n_kappa && !rc; ki++) {
        if (clones_done(&x->kr[ki]) == x->kr[ki].n_clones)
            continue; /* all finished before a checkpoint */
        if (p->cells.clones == 1) {
            rc = run_single(x, ki, ki == rki ? resumed : NULL, &cp, err);
            if (ki == rki)
                resumed = NULL; /* run_single took it */
        } else {
            rc = run_ensemble(x, ki, &cp, err);
        }
    }
    if (!rc)
        fol_progress_finish(&cp.bar, cp.done);
    fol_progress_break(&cp.bar); /* an interruption's message on its own line */
    fol_sim_destroy(resumed);
    return rc;
}

int fol_stage_cells(run_ctx *x, fol_sim *resumed, int rki, fol_error *err)
{
    int rc;
    if (x->ranks > 1 && x->p->cells.clones > 1) { /* the ensembles' clones over the ranks */
        fol_sim_destroy(resumed);
        rc = fol_dist_cells(x, err);
    } else if (x->ranks > 1) { /* a single clone per kappa steps on rank 0; the others wait */
        rc = x->rank ? FOL_OK : cells_here(x, resumed, rki, err);
        if (x->rank)
            fol_sim_destroy(resumed);
        rc = fol_dist_agree(x, rc, err);
    } else {
        rc = cells_here(x, resumed, rki, err);
    }
    int everywhere = x->ranks > 1 && (x->p->stages & FOL_STAGE_TISSUE);
    if (!rc && everywhere) /* the tissue stage runs on every rank and takes the fit's F */
        rc = fol_dist_share(x, err);
    if (!rc && (!x->rank || everywhere))
        rc = compute_quality(x, err);
    return rc;
}

/* ---- fit stage ------------------------------------------------------------------------------ */

int fol_stage_fit(run_ctx *x, fol_error *err)
{
    for (int ki = 0; ki < x->p->cells.n_kappa; ki++) {
        kappa_result *r = &x->kr[ki];
        double kappa = x->p->cells.kappa[ki];
        uint8_t *keep = malloc((size_t)r->n_clones + 1);
        if (!keep)
            return fol_error_set(err, FOL_ENOMEM, "out of memory");
        for (int c = 0; c < r->n_clones; c++)
            keep[c] = x->p->fit.keep_flagged || r->quality[c].flags == 0;
        char why[256];
        flag_counts(r, why, sizeof why);
        int excluded = x->p->fit.keep_flagged ? 0 : r->n_flagged;
        int rc = FOL_OK;
        if (excluded == r->n_clones)
            rc = fol_error_set(err, FOL_ENUMERIC,
                               "every clone (%d) has a quality flag (%s): no admissible clone for the F "
                               "statistics (doc/validity.md; [fit] keep_flagged = true keeps them)",
                               r->n_clones, why);
        if (!rc)
            rc = fol_ensemble_compute_stats(r->n_clones, (const fol_step_record *const *)r->hist, r->len,
                                            keep, &r->stats, err);
        free(keep);
        if (rc)
            return fol_error_prefix(err, "fit statistics for kappa %g: ", kappa);
        r->have_stats = 1;
        /* More than a small share left out can bias F: say so. */
        if (excluded > 0 && 20 * excluded > r->n_clones) { /* counted with or without --quiet */
            if (x->o->progress)
                fprintf(x->o->progress, "%s%swarning: kappa %g: %d of %d clones left out of the F statistics (%s); "
                        "see `folia info`\n", FOL_RUN_TAG(x->o), kappa, excluded, r->n_clones, why);
            x->sum->warnings++;
        }
    }
    return FOL_OK;
}

/* ---- stability stage ---------------------------------------------------------------------- */

static int stability_onset(run_ctx *x, fol_h5 *h, fol_error *err)
{
    const fol_stab_params *sp = &x->p->stab;
    fol_onset on;
    int rc = fol_stability_onset(sp, sp->path, sp->path == FOL_PATH_ETA ? sp->eta : sp->eps_ratio, x->threads, &on,
                                 err);
    if (!rc) rc = fol_results_write_onsets(h, "/stability/onset", &on, 1, err);
    if (!rc && x->o->progress)
        fprintf(x->o->progress, "onset: eps_xx = %.6g, eps_yy = %.6g, kh = %.4g, rho h = %.4g, mode %s%s: %s\n", on.eps_xx,
                on.eps_yy, on.kh, on.rho_h, fol_mode_name(on.mode), on.tie ? " (tie)" : "", fol_mode_meaning(on.mode));
    return rc;
}

static int stability_curve(run_ctx *x, fol_h5 *h, fol_error *err)
{
    const fol_stab_params *sp = &x->p->stab;
    fol_onset *on = calloc((size_t)sp->points, sizeof *on);
    if (!on)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    double t0 = fol_wall_seconds();
    int rc = fol_stability_curve(sp, sp->points, x->threads, x->o->stop, on, err);
    if (!rc) rc = fol_results_write_onsets(h, "/stability/curve", on, (size_t)sp->points, err);
    if (!rc && x->o->progress)
        fprintf(x->o->progress, "onset curve: %d points in %.3g s\n", sp->points, fol_wall_seconds() - t0);
    free(on);
    return rc;
}

typedef struct {
    const fol_params *p;
    const kappa_result *kr;
    double *ratio;
    fol_onset *on;
} fit_onsets;

/* The onset of kappa index ki along its ensemble's strain ratio (a fol_batch_item). */
static int fit_onset(size_t ki, void *vp, fol_error *err)
{
    fit_onsets *f = vp;
    double kappa = f->p->cells.kappa[ki];
    f->ratio[ki] = f->kr[ki].stats.eps_ratio; /* eps_yy / eps_xx, as the stability stage takes it */
    if (!(f->ratio[ki] > 0) || !isfinite(f->ratio[ki]))
        return fol_error_set(err, FOL_ENUMERIC, "kappa %g: the fit gives no usable strain ratio eps_yy/eps_xx (%g)",
                             kappa, f->ratio[ki]);
    int rc = fol_stability_onset(&f->p->stab, FOL_PATH_RATIO, f->ratio[ki], 1, &f->on[ki], err);
    if (rc)
        fol_error_prefix(err, "kappa %g: ", kappa);
    return rc;
}

/* path = fit: the equivalent compressive strain ratio of each kappa's ensemble */
static int stability_fit(run_ctx *x, fol_h5 *h, fol_error *err)
{
    int nk = x->p->cells.n_kappa;
    fol_onset *on = calloc((size_t)nk, sizeof *on);
    double *ratio = malloc(nk * sizeof *ratio + 1);
    if (!on || !ratio) {
        free(on); free(ratio);
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    }
    fit_onsets f = {x->p, x->kr, ratio, on};
    int rc = fol_batch_run((size_t)nk, x->threads, fit_onset, &f, err);
    for (int ki = 0; !rc && ki < nk && x->o->progress; ki++)
        fprintf(x->o->progress,
                "kappa %g: eps_yy/eps_xx = %.4g -> first mode %s%s at eps_xx = %.4g (kh = %.3g, rho h = %.3g): %s\n",
                x->p->cells.kappa[ki], ratio[ki], fol_mode_name(on[ki].mode), on[ki].tie ? " (tie)" : "",
                on[ki].eps_xx, on[ki].kh, on[ki].rho_h, fol_mode_meaning(on[ki].mode));
    size_t n = (size_t)nk;
    if (!rc) rc = fol_results_write_onsets(h, "/stability/fit", on, n, err);
    if (!rc) rc = fol_h5_write_f64(h, "/stability/fit/eps_ratio", ratio, 1, &n, err);
    if (!rc) rc = fol_h5_write_f64(h, "/stability/fit/kappa", x->p->cells.kappa, 1, &n, err);
    free(on);
    free(ratio);
    return rc;
}

int fol_stage_stability(run_ctx *x, fol_h5 *h, fol_error *err)
{
    const fol_stab_params *sp = &x->p->stab;
    int rc = fol_h5_group(h, "/stability", err);
    if (!rc) rc = fol_h5_attr_f64(h, "/stability", "mu_ratio", sp->mu_ratio, err);
    if (rc)
        return rc;
    if (sp->path == FOL_PATH_ETA || sp->path == FOL_PATH_RATIO)
        return stability_onset(x, h, err);
    if (sp->path == FOL_PATH_CURVE)
        return stability_curve(x, h, err);
    return stability_fit(x, h, err);
}

/* ---- planes stage (Fig 4) ------------------------------------------------------------------- */


int fol_stage_planes(run_ctx *x, fol_h5 *h, fol_error *err)
{
    const fol_params *p = x->p;
    fol_plane_stats *st = malloc(sizeof *st);
    if (!st)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    int rc = fol_results_write_planes_group(h, err);
    for (int ki = 0; !rc && ki < p->cells.n_kappa; ki++) {
        fol_rng r;
        rc = fol_rng_init(&r, p->seed, ki, 0, FOL_STREAM_PLANES, err);
        if (!rc)
            rc = fol_plane_stats_sample(&r, p->cells.mu, p->cells.kappa[ki], p->cells.sampler, (size_t)p->planes.samples,
                                        p->planes.bins, x->o->stop, st, err);
        if (!rc)
            rc = fol_results_write_planes_kappa(h, ki, p->cells.kappa[ki], st, err);
        if (!rc && x->o->progress)
            for (int c = 0; c < 3; c++)
                fprintf(x->o->progress, "kappa %g %-10s horizontal %.3f  oblique %.3f  vertical %.3f  (+- %.3f)\n",
                        p->cells.kappa[ki], fol_cut_name(c), st->fractions[c][0], st->fractions[c][1], st->fractions[c][2],
                        st->stderr_[c][1]);
    }
    free(st);
    return rc;
}
