/* tissue_stage: the tissue stage of a run: its onset points (from the [tissue] section,
 * or one per kappa of the fit), computed in turn with a checkpoint after each; their
 * results are run/tissue_results.c, what `folia info` shows of them run/results_info.c. */
#include "run/tissue_stage.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/progress.h"
#include "folia/run.h"
#include "folia/stability.h"

#include "run/checkpoint.h"
#include "run/distribute.h"
#include "run/run_state.h"
#include "tissue/tissue_column.h"
#include "tissue/tissue_record.h"

/* growth = fit: one point per kappa, the given growth (tissue.g1, g2, g3 of
 * include/folia/tissue.h) the diagonal of the fit's mean final F (X1, X2 in the film's
 * plane, X3 its normal), reached at t = 1 - 1/g1; the analytical guess follows the
 * proportional path of F's equivalent strains 1 - 1/F_ii */
static int fit_points(run_ctx *x, fol_error *err)
{
    const fol_params *p = x->p;
    for (int ki = 0; ki < p->cells.n_kappa; ki++) {
        const double *F = x->kr[ki].stats.final_F_mean;
        fol_tissue_stage_point *q = &x->tissue.pt[ki];
        q->par = p->tissue.cell;
        q->case_id = -1;
        q->kappa_index = ki;
        q->swapped = q->par.dim == 2 && F[4] > F[0];
        double fx = q->swapped ? F[4] : F[0], fy = q->swapped ? F[0] : F[4];
        q->par.g1 = fx;
        q->par.g2 = fy;
        q->par.g3 = F[8];
        q->par.e3_growth = 0; /* g3 is given */
        double ex = 1.0 - 1.0 / fx, ey = 1.0 - 1.0 / fy;
        q->par.path = FOL_PATH_RATIO;
        q->par.path_value = ex > 0 ? fmax(ey / ex, 0.0) : NAN;
        int rc = fol_tissue_check(&q->par, err);
        if (rc)
            return fol_error_prefix(err, "tissue stage, kappa %g (growth = fit, F = diag(%.6g, %.6g, %.6g)): ",
                                    p->cells.kappa[ki], F[0], F[4], F[8]);
    }
    return FOL_OK;
}

static int alloc_points(run_ctx *x, fol_error *err)
{
    tissue_results *t = &x->tissue;
    const fol_params *p = x->p;
    int cap = p->tissue.growth == FOL_TISSUE_GROWTH_FIT ? p->cells.n_kappa : FOL_TISSUE_MAX_POINTS;
    t->pt = calloc((size_t)cap, sizeof *t->pt);
    if (!t->pt)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    t->n = p->tissue.growth == FOL_TISSUE_GROWTH_FIT ? cap : fol_tissue_points(&p->tissue, t->pt, cap);
    t->res = calloc((size_t)t->n + 1, sizeof *t->res);
    t->field = calloc((size_t)t->n + 1, sizeof *t->field);
    t->post = calloc((size_t)t->n + 1, sizeof *t->post);
    t->done = calloc((size_t)t->n + 1, 1);
    t->resume_point = t->cur = -1;
    if (!t->res || !t->field || !t->post || !t->done)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    return p->tissue.growth == FOL_TISSUE_GROWTH_FIT ? fit_points(x, err) : FOL_OK;
}
static void point_label(const fol_tissue_stage_point *q, const fol_params *p, char *buf, size_t len)
{
    const char *what = q->par.path == FOL_PATH_ETA ? "eta" : "eps_ratio";
    char head[96];
    if (q->kappa_index >= 0)
        snprintf(head, sizeof head, "kappa %g, growth = fit", p->cells.kappa[q->kappa_index]);
    else if (q->case_id >= 0)
        snprintf(head, sizeof head, "case %d (%s%s)", q->case_id, fol_tissue_loading_name(q->par.loading),
                 q->par.e3_growth ? ", e3 growth" : "");
    else
        snprintf(head, sizeof head, "%s%s", fol_tissue_loading_name(q->par.loading), q->par.e3_growth ? ", e3 growth" : "");
    snprintf(buf, len, "%s, %s %g", head, what, q->par.path_value);
}

/* ---- the stage ------------------------------------------------------------------------------ */

static void swap2(double *a, double *b)
{
    double t = *a;
    *a = *b;
    *b = t;
}

/* ---- post-buckling: the continuation's frames into the point's record --------------------- */

typedef struct frame_sink {
    tissue_post *pp;
    int cap, k; /* steps expected, frames kept */
} frame_sink;

/* plane strain's (X1, X3) pairs as (X1, 0, X3) rows, the control net's layout (3-D
 * frames have it already) */
static void to_xyz(int d, const double *a, size_t n, double *b)
{
    if (d == 3) {
        memcpy(b, a, 3 * n * sizeof *b);
        return;
    }
    for (size_t j = 0; j < n; j++) {
        b[3 * j] = a[2 * j];
        b[3 * j + 1] = 0.0;
        b[3 * j + 2] = a[2 * j + 1];
    }
}

/* fol_tissue_frame_fn: runs on MPI rank 0 only; the first frame sizes the record */
static int keep_frame(void *ctx, const fol_tissue_post_step *st, const fol_tissue_frame *fr, fol_error *err)
{
    frame_sink *s = ctx;
    tissue_post *pp = s->pp;
    const size_t ns = (size_t)fr->s1 * fr->s2 * fr->s3;
    (void)st;
    if (s->k == 0) {
        pp->s1 = fr->s1, pp->s2 = fr->s2, pp->s3 = fr->s3;
        pp->X = malloc(3 * ns * sizeof *pp->X);
        pp->x = malloc(3 * ns * (size_t)s->cap * sizeof *pp->x);
        if (!pp->X || !pp->x)
            return fol_error_set(err, FOL_ENOMEM, "out of memory for the post-buckling frames");
        to_xyz(fr->d, fr->X, ns, pp->X);
    }
    if (s->k >= s->cap || fr->s1 != pp->s1 || fr->s2 != pp->s2 || fr->s3 != pp->s3)
        return fol_error_set(err, FOL_EINPUT,
                             "tissue: post-buckling frame %d does not fit the record (%d steps, %d x %d x %d samples)",
                             s->k, s->cap, pp->s1, pp->s2, pp->s3);
    to_xyz(fr->d, fr->x, ns, pp->x + 3 * ns * (size_t)s->k);
    s->k++;
    return FOL_OK;
}

/* ---- the point in progress: its snapshots into the checkpoint, a signal between load steps -- */

typedef struct point_hooks {
    run_ctx *x;
    int i;
} point_hooks;

/* tissue_hooks.poll: stop on a signal, save when the checkpoint interval has passed (by
 * the writer's clock: the other ranks' last_ckpt stays at the start) */
static int poll_point(void *ctx)
{
    const run_ctx *x = ((point_hooks *)ctx)->x;
    return x->o->stop && *x->o->stop ? 2 : x->writer && fol_ckpt_due(x);
}

/* tissue_hooks.save: the whole checkpoint with snap as its point in progress */
static int save_point(void *ctx, const tissue_snapshot *snap, fol_error *err)
{
    point_hooks *ph = ctx;
    tissue_results *t = &ph->x->tissue;
    t->cur = ph->i;
    t->cur_snap = snap;
    int rc = fol_ckpt_write(ph->x, NULL, -1, err);
    t->cur_snap = NULL;
    return rc;
}

/* the hooks of point i, continuing the checkpoint's snapshot when it is this point's */
static tissue_hooks point_hooks_of(run_ctx *x, int i, point_hooks *ph)
{
    *ph = (point_hooks){x, i};
    tissue_results *t = &x->tissue;
    return (tissue_hooks){.poll = poll_point, .save = save_point, .ctx = ph,
                          .from = t->resume_point == i ? &t->resume : NULL};
}

/* A continuation resumed at step k: the table and the frames so far (the checkpoint's)
 * grown to the scene's steps. */
static int grow_post(tissue_post *pp, int steps, int k, fol_error *err)
{
    const size_t ns = (size_t)pp->s1 * pp->s2 * pp->s3;
    fol_tissue_post_step *st = realloc(pp->steps, (size_t)steps * sizeof *st);
    if (st)
        pp->steps = st;
    double *xx = st ? realloc(pp->x, 3 * ns * (size_t)steps * sizeof *xx) : NULL;
    if (xx)
        pp->x = xx;
    if (!st || !xx)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    memset(pp->steps + k, 0, (size_t)(steps - k) * sizeof *pp->steps);
    return FOL_OK;
}

/* The onset (the same result and control net as fol_tissue_onset_field) and its
 * continuation from post_from to post_to t_c in one call, on every rank; from the
 * checkpoint's snapshot when it is this point's. */
static int run_post(run_ctx *x, int i, const tissue_hooks *h, double *seconds, fol_error *err)
{
    tissue_results *t = &x->tissue;
    const fol_tissue_stage_params *tp = &x->p->tissue;
    tissue_post *pp = &t->post[i];
    const int k0 = h->from && h->from->phase == TISSUE_SNAP_POST ? h->from->next : 0;
    int rc = FOL_OK;
    if (k0)
        rc = grow_post(pp, tp->post_steps, k0, err);
    else if (!(pp->steps = calloc((size_t)tp->post_steps, sizeof *pp->steps)))
        rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
    if (rc)
        return rc;
    frame_sink sink = {.pp = pp, .cap = tp->post_steps, .k = k0};
    const double t0 = fol_wall_seconds();
    rc = tissue_postbuckle_hooked(&t->pt[i].par, tp->post_from, tp->post_to, tp->post_steps, tp->post_amplitude, h,
                                  &t->res[i], &t->field[i], pp->steps, keep_frame, &sink, err);
    *seconds = fol_wall_seconds() - t0;
    if (!rc && fol_tissue_is_root() && sink.k != tp->post_steps)
        rc = fol_error_set(err, FOL_EINPUT, "tissue: post-buckling gave %d frames for %d steps", sink.k, tp->post_steps);
    if (rc)
        return rc;
    pp->n = tp->post_steps;
    for (int k = 0; t->pt[i].swapped && k < pp->n; k++) /* the growth in the fit's frame, as the onset's */
        swap2(&pp->steps[k].g[0], &pp->steps[k].g[1]);
    return FOL_OK;
}

/* The stage's ETA after this point: the points left at the mean time of those this run
 * computed (points of one scene cost alike within a factor of a few). */
static double points_eta(const run_ctx *x, double started)
{
    const tissue_results *t = &x->tissue;
    int left = 0;
    for (int k = 0; k < t->n; k++)
        left += !t->done[k];
    return (fol_wall_seconds() - started) / x->sum->tissue_points_run * left;
}

/* "resumed after load step 7 (bracket 0.0812 .. 0.0830, ...)" of the checkpoint's snapshot
 * h->from; before the search has an upper end (t_hi < 0 in the snapshot), "stable up to" */
static void say_resumed(const run_ctx *x, int i, const tissue_snapshot *f)
{
    if (!x->o->progress)
        return;
    if (f->phase == TISSUE_SNAP_POST)
        fprintf(x->o->progress, "tissue %d/%d: resumed after post-buckling step %d of %d\n", i + 1, x->tissue.n, f->next,
                x->p->tissue.post_steps);
    else if (f->t_hi < 0)
        fprintf(x->o->progress, "tissue %d/%d: resumed after load step %d (stable up to t = %.8g, no unstable load yet, %ld Newton iterations)\n",
                i + 1, x->tissue.n, f->steps, f->t_lo, f->newton_its);
    else
        fprintf(x->o->progress, "tissue %d/%d: resumed after load step %d (bracket t = %.8g .. %.8g, %ld Newton iterations)\n",
                i + 1, x->tissue.n, f->steps, f->t_lo, f->t_hi, f->newton_its);
}

/* the point's error: an interruption says where the checkpoint is */
static int point_error(const run_ctx *x, int i, const char *label, int rc, fol_error *err)
{
    if (rc == FOL_EINTERRUPT)
        return fol_error_prefix(err, "interrupted in tissue point %d of %d (%s); checkpoint written to %s (continue with "
                                "--resume): ", i + 1, x->tissue.n, label, x->ckpt_path);
    return fol_error_prefix(err, "tissue point %d of %d (%s): ", i + 1, x->tissue.n, label);
}

static int run_point(run_ctx *x, int i, double started, fol_error *err)
{
    tissue_results *t = &x->tissue;
    char label[160];
    point_label(&t->pt[i], x->p, label, sizeof label);
    double post_s = 0.0;
    point_hooks ph;
    const tissue_hooks h = point_hooks_of(x, i, &ph);
    if (h.from)
        say_resumed(x, i, h.from);
    /* the reduced model where it can answer (tissue.model), the cell where the field is needed */
    const int post = x->p->tissue.post_steps > 0, model = fol_tissue_model_for(&t->pt[i].par, post, err);
    int rc = model < 0                          ? -model
             : post                             ? run_post(x, i, &h, &post_s, err)
             : model == FOL_TISSUE_MODEL_REDUCED ? fol_tissue_reduced_onset(&t->pt[i].par, &t->res[i], err)
                                                : tissue_onset_hooked(&t->pt[i].par, &h, &t->res[i], &t->field[i], err);
    if (h.from) { /* used: a later checkpoint has this run's state of the point */
        tissue_snapshot_free(&t->resume);
        t->resume_point = -1;
    }
    if (rc)
        return point_error(x, i, label, rc, err);
    fol_tissue_result *r = &t->res[i];
    if (t->pt[i].swapped) /* back to the fit's frame: X1 <-> X2 */
        tissue_result_mirror(r);
    t->done[i] = 1;
    x->sum->tissue_points_run++;
    char how[64];
    if (r->model == FOL_TISSUE_MODEL_REDUCED)
        snprintf(how, sizeof how, "reduced model, %ld determinants", r->evals);
    else
        snprintf(how, sizeof how, "cell%s, %d steps", r->mirrored ? " (mirrored)" : "", r->steps);
    if (x->o->progress)
        fprintf(x->o->progress, "tissue %d/%d %s: eps_xx = %.6g, eps_yy = %.6g, mode %s%s, kh = %.4g, rho_h = %.4g (%s, "
                "%.2f s; stage ETA %.0f s)\n", i + 1, t->n, label, r->eps_xx, r->eps_yy,
                r->unresolved ? "not named (plane strain)" : fol_mode_name(r->mode), r->tie ? " (tie)" : "", r->kh, r->rho_h,
                how, r->seconds, points_eta(x, started));
    const tissue_post *pp = &t->post[i];
    if (pp->n && x->o->progress)
        fprintf(x->o->progress, "  post-buckling %g .. %g t_c in %d steps: amplitude %.4g .. %.4g h, n_neg %d at the end (%.2f s with the onset)\n",
                pp->steps[0].factor, pp->steps[pp->n - 1].factor, pp->n, pp->steps[0].amplitude,
                pp->steps[pp->n - 1].amplitude, pp->steps[pp->n - 1].n_neg, post_s);
    return FOL_OK;
}

/* a signal, on any MPI rank (every rank takes the same turn) */
static int stop_requested(run_ctx *x)
{
    int stop = x->o->stop && *x->o->stop;
    fol_error e;
    if (x->ranks > 1)
        stop = fol_dist_all(x, stop ? FOL_EINTERRUPT : FOL_OK, &e) != FOL_OK;
    return stop;
}

int fol_stage_tissue(run_ctx *x, fol_error *err)
{
    tissue_results *t = &x->tissue;
    int rc = alloc_points(x, err), from_ckpt = 0;
    if (!rc && x->o->resume)
        rc = fol_tissue_results_read_checkpoint(x, &from_ckpt, err);
    if (rc)
        return rc;
    if (from_ckpt && x->o->progress)
        fprintf(x->o->progress, "tissue: %d of %d points from the checkpoint\n", from_ckpt, t->n);
    if (from_ckpt == t->n)
        return FOL_OK;
    /* PETSc is up: fol_run brings it up for a scene with this stage (mpi_roles) */
    const double started = fol_wall_seconds();
    for (int i = 0; i < t->n && !rc; i++) {
        if (t->done[i])
            continue;
        if (stop_requested(x)) {
            rc = fol_ckpt_write(x, NULL, -1, err);
            if (!rc)
                rc = fol_error_set(err, FOL_EINTERRUPT, "interrupted before tissue point %d of %d; checkpoint written to %s "
                                   "(continue with --resume)", i + 1, t->n, x->ckpt_path);
            break;
        }
        rc = run_point(x, i, started, err);
        /* a point costs seconds to minutes, a checkpoint milliseconds: one after each */
        if (!rc)
            rc = fol_ckpt_write(x, NULL, -1, err);
    }
    return rc;
}
