/* folia: running a scene.  Stages run in order (cells -> fit -> tissue, then stability
 * and planes as the result is written) and only when named; results are collected in memory and written to the result file at the
 * end, under a temporary name renamed on success.  Runs with the cells stage checkpoint.
 * The pieces: src/run/stages.c (stage drivers), src/run/checkpoint.c (checkpoint format),
 * src/run/results.c (result schema), src/run/frames.c (frames and XDMF). */
#include "folia/run.h"

#include <errno.h>
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "folia/io.h"
#include "folia/mpi.h"
#include "core/progress.h"
#include "folia/tissue.h"

#include "run/checkpoint.h"
#include "run/distribute.h"
#include "run/results.h"
#include "run/run_state.h"
#include "run/stages.h"
#include "run/tissue_stage.h"

double fol_run_memory_estimate(const fol_params *p, int threads)
{
    if (!(p->stages & FOL_STAGE_CELLS))
        return 64e6;
    double n0 = p->cells.initial == FOL_INIT_BLOCK ? pow(p->cells.block_n, 3) : 1;
    double n = 0;
    if (p->cells.stop_cells > 0)
        n = (double)p->cells.stop_cells;
    if (p->cells.stop_factor > 0 && (n == 0 || p->cells.stop_factor * n0 < n))
        n = p->cells.stop_factor * n0;
    if (n == 0) /* only the step cap: growth doubles every cell cycle at most */
        n = n0 * pow(2.0, fmin(60.0, p->cells.max_steps * p->cells.r_mean / (cbrt(2.0) - 1)));
    double concurrent = fmin((double)(threads > 0 ? threads : 1), (double)p->cells.clones);
    /* ~1 KB per cell for mechanics and the clone, plus buffered frames */
    double frames = p->out.frame_every > 0 ? fmin(p->cells.max_steps / p->out.frame_every + 1.0, 1e4) : 1;
    /* every clone's history is kept to the end: a step record per step, a doubling taking
     * (2^(1/3) - 1) / r_mean steps (a cell's volume doubles), at most max_steps */
    double steps = fmin(p->cells.max_steps, log2(fmax(n / n0, 2.0)) * (cbrt(2.0) - 1.0) / p->cells.r_mean + 1.0);
    double histories = (double)p->cells.n_kappa * p->cells.clones * (steps + 1.0) * sizeof(fol_step_record);
    return 64e6 + concurrent * n * 1200.0 + frames * n * 60.0 + histories;
}

static void free_results(run_ctx *x)
{
    if (x->kr) {
        for (int ki = 0; ki < x->p->cells.n_kappa; ki++) {
            kappa_result *r = &x->kr[ki];
            for (int c = 0; c < r->n_clones && r->hist; c++)
                free(r->hist[c]);
            free(r->hist);
            free(r->len);
            free(r->quality);
            if (r->have_stats)
                fol_ensemble_stats_free(&r->stats);
        }
        free(x->kr);
    }
    fol_frames_free(&x->frames);
    fol_tissue_results_free(&x->tissue);
}

/* One kappa_result per kappa with a slot per clone, all empty. */
static int alloc_results(run_ctx *x, fol_error *err)
{
    const fol_params *p = x->p;
    x->kr = calloc((size_t)p->cells.n_kappa, sizeof *x->kr);
    if (!x->kr)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    for (int ki = 0; ki < p->cells.n_kappa; ki++) {
        kappa_result *r = &x->kr[ki];
        r->n_clones = p->cells.clones;
        r->len = calloc((size_t)r->n_clones, sizeof *r->len);
        r->hist = calloc((size_t)r->n_clones, sizeof *r->hist);
        if (!r->len || !r->hist)
            return fol_error_set(err, FOL_ENOMEM, "out of memory");
    }
    return FOL_OK;
}

/* The cells, fit and tissue stages, resumed from a checkpoint when asked: they keep
 * their results in x for the result file. */
static int run_kept_stages(run_ctx *x, fol_error *err)
{
    int rc = alloc_results(x, err);
    fol_sim *resumed = NULL;
    int rki = -1;
    if (!rc && x->o->resume)
        rc = fol_ckpt_load(x, &resumed, &rki, err);
    if (!rc && (x->p->stages & FOL_STAGE_CELLS))
        rc = fol_stage_cells(x, resumed, rki, err);
    else
        fol_sim_destroy(resumed);
    if (!x->writer && !(x->p->stages & FOL_STAGE_TISSUE))
        return rc; /* another MPI rank: its part ended with its clones (rank 0 fits and writes) */
    if (!rc && (x->p->stages & FOL_STAGE_FIT))
        rc = fol_stage_fit(x, err);
    if (!rc && (x->p->stages & FOL_STAGE_TISSUE))
        rc = fol_stage_tissue(x, err);
    return rc;
}

/* The result file (the stability and planes stages run as it is written), then its
 * XDMF sidecar. */
static int write_result(run_ctx *x, double t0, fol_error *err)
{
    const fol_params *p = x->p;
    fol_run_summary *sum = x->sum;
    fol_h5 h = {.file = -1};
    int rc = fol_h5_create(&h, x->o->output, err);
    if (!rc) rc = fol_results_write_provenance(x, &h, "result", err);
    if (!rc && (p->stages & FOL_STAGE_CELLS)) rc = fol_results_write_cells(&h, x, err);
    if (!rc && (p->stages & FOL_STAGE_FIT)) rc = fol_results_write_fit(&h, x, err);
    if (!rc && (p->stages & FOL_STAGE_STABILITY)) rc = fol_stage_stability(x, &h, err);
    if (!rc && (p->stages & FOL_STAGE_PLANES)) rc = fol_stage_planes(x, &h, err);
    if (!rc && (p->stages & FOL_STAGE_TISSUE)) rc = fol_results_write_tissue(&h, x, "/tissue", err);
    sum->seconds = fol_wall_seconds() - t0;
    if (!rc) rc = fol_h5_attr_f64(&h, "/", "wall_seconds", sum->seconds, err);
    if (!rc) rc = fol_h5_attr_i64(&h, "/", "warnings", sum->warnings, err);
    if (!rc)
        rc = fol_h5_commit(&h, err);
    else
        fol_h5_abort(&h);
    if (!rc)
        rc = fol_frames_write_xdmf(&x->frames, x->o->output, sum->xdmf, sizeof sum->xdmf, err);
    if (!rc)
        rc = fol_tissue_write_xdmf(x, x->o->output, sum->tissue_xdmf, sizeof sum->tissue_xdmf, err);
    if (!rc)
        rc = fol_tissue_write_post_xdmf(x, x->o->output, sum->post_xdmf, sizeof sum->post_xdmf, err);
    return rc;
}

/* The result's path checked before anything is computed: not a directory, and in a
 * directory that exists and takes new files. */
static int check_output(const char *out, fol_error *err)
{
    struct stat st;
    if (stat(out, &st) == 0 && S_ISDIR(st.st_mode))
        return fol_error_set(err, FOL_EINPUT, "%s is a directory; -o takes the result file's name", out);
    char dir[4200];
    snprintf(dir, sizeof dir, "%s", out);
    char *slash = strrchr(dir, '/');
    if (!slash)
        snprintf(dir, sizeof dir, ".");
    else if (slash == dir)
        dir[1] = '\0';
    else
        *slash = '\0';
    if (stat(dir, &st) != 0)
        return fol_error_set(err, FOL_EINPUT, "%s: the directory %s: %s", out, dir, strerror(errno));
    if (!S_ISDIR(st.st_mode))
        return fol_error_set(err, FOL_EINPUT, "%s: %s is not a directory", out, dir);
    if (access(dir, W_OK | X_OK) != 0)
        return fol_error_set(err, FOL_EINPUT, "%s: the directory %s is not writable", out, dir);
    return FOL_OK;
}

/* Under `mpirun -np N` (o->mpi, or a scene with the tissue stage) every rank runs fol_run:
 * the clones of the cells stage are spread over the ranks (src/run/distribute.c), the tissue
 * stage's solves too (its solvers are PETSc's, one problem over the ranks); rank 0 alone
 * writes (result, checkpoints, sidecars) and reports.  MPI comes up here, before any clone,
 * so that every rank knows which it is from the start: through PETSc for the tissue stage,
 * else directly (a cells-only scene never initialises PETSc). */
static int mpi_roles(const fol_scene *sc, fol_run_options *ro, int *rank, int *ranks, fol_error *err)
{
    int rc = FOL_OK;
    if (sc->p.stages & FOL_STAGE_TISSUE)
        rc = fol_tissue_init(err); /* also the error of a build without the stage */
    else if (ro->mpi)
        rc = fol_mpi_start(err);
    *rank = fol_mpi_rank();
    *ranks = fol_mpi_size();
    if (!rc && *rank)
        ro->progress = NULL;
    return rc;
}

/* The checks before anything is computed: the output's place, the memory, --resume. */
static int preflight(const run_ctx *x, fol_error *err)
{
    const fol_params *p = x->p;
    int rc = check_output(x->o->output, err);
    /* the writer proves it can write the result (and its checkpoint beside it) now, not
     * after the computation: a directory that takes no new file (/proc, a read-only mount) */
    if (!rc && x->writer && fol_probe_writable(x->o->output, err))
        rc = fol_error_prefix(err, "the result cannot be written, so nothing was computed: ");
    if (!rc && x->writer && !x->o->resume && !x->o->overwrite_checkpoint && access(x->ckpt_path, F_OK) == 0)
        rc = fol_ckpt_refuse_overwrite(x, err); /* an interrupted run's work is not lost silently */
    if (rc)
        return rc;
    double need = fol_run_memory_estimate(p, x->threads);
    double have = (double)sysconf(_SC_PHYS_PAGES) * (double)sysconf(_SC_PAGE_SIZE);
    if (have > 0 && need > 0.8 * have)
        return fol_error_set(err, FOL_EINPUT, "%s: this run would need about %.3g GB of memory; the machine has %.3g GB. Lower [cells] stop_cells / stop_factor, clones or the kappa values.",
                             x->sc->path, need / 1e9, have / 1e9);
    if (x->o->resume && !(p->stages & (FOL_STAGE_CELLS | FOL_STAGE_TISSUE)))
        return fol_error_set(err, FOL_EINPUT,
                             "--resume: only runs with the cells or the tissue stage checkpoint (this scene runs %s)",
                             "neither");
    return FOL_OK;
}

int fol_run(const fol_scene *sc, const fol_run_options *o, fol_run_summary *sum, fol_error *err)
{
    fol_run_summary local;
    if (!sum)
        sum = &local;
    memset(sum, 0, sizeof *sum);
    double t0 = fol_wall_seconds();
    fol_run_options ro = *o; /* the options as this rank follows them */
    int rank, ranks;
    int rc = mpi_roles(sc, &ro, &rank, &ranks, err);
    if (rc)
        return rc;
    o = &ro;
    if (sc->unused && o->progress) /* a typo'd stage list, or a key meant for another scene */
        fprintf(o->progress, "%s%swarning: set but not read by this scene's stages:\n%s", FOL_RUN_TAG(o), sc->unused);
    fol_params run_params = sc->p; /* the scene's, with how to compute from the options */
    run_params.relax.kernel = o->kernel;
    run_ctx x = {.sc = sc, .p = &run_params, .o = o, .sum = sum, .threads = omp_get_max_threads(),
                 .writer = rank == 0, .rank = rank, .ranks = ranks};
    snprintf(x.ckpt_path, sizeof x.ckpt_path, "%s.ckpt", o->output);
    const fol_params *p = x.p;
    rc = preflight(&x, err);
    if (ranks > 1) /* a rank refused (its node's memory, directory): none starts */
        rc = fol_dist_all(&x, rc, err);
    if (rc)
        return rc;
    if (x.writer) { /* temp files of earlier runs killed mid-write (never a live run's) */
        fol_remove_stale_temps(o->output);
        fol_remove_stale_temps(x.ckpt_path);
    }
    const int kept = FOL_STAGE_CELLS | FOL_STAGE_TISSUE; /* the stages that checkpoint */
    x.last_ckpt = fol_wall_seconds();

    rc = (p->stages & kept) ? run_kept_stages(&x, err) : FOL_OK;
    if (!rc && x.writer)
        rc = write_result(&x, t0, err);
    else
        sum->seconds = fol_wall_seconds() - t0;
    if (!rc && x.writer) { /* finished: a checkpoint of this output is obsolete */
        unlink(x.ckpt_path);
        sum->checkpoint[0] = '\0';
    }
    free_results(&x);
    return rc;
}
