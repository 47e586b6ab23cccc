/* folia: ensembles of clone runs for one kappa, and their growth statistics
 * (section 3.1, Figs 6 and 7).
 *
 * An ensemble runs p->cells.clones clones of concentration p->cells.kappa[kappa_index]
 * on the OpenMP threads.  Each clone's random streams derive from (seed, kappa index,
 * clone index) only (fol_sim_create) and every reduction runs in clone order after the
 * parallel loop, so the result is bitwise identical for any thread count and any split
 * of the work.
 *
 * Definitions used by the statistics (of the final F, see fol_ensemble_stats):
 *   growth-anisotropy ratio      a_xy = (F_xx - 1) / (F_yy - 1)   (likewise a_xz with F_zz)
 *   equivalent compressive strain eps_i = 1 - 1/F_ii: a film that grew by F_ii but is held
 *                                at its original size by the substrate carries the elastic
 *                                stretch 1/F_ii, i.e. the compression eps_i;
 *   strain ratio                 eps_xx / eps_yy = (1 - 1/F_xx) / (1 - 1/F_yy).
 * Both ratios are taken of the mean final F (ratio of means, not mean of ratios: single
 * clones can have F_yy - 1 near 0).  The stability stage consumes eps_xx / eps_yy. */
#ifndef FOLIA_ENSEMBLE_H
#define FOLIA_ENSEMBLE_H

#include <signal.h>
#include <stddef.h>
#include <stdint.h>

#include "folia/api.h"
#include "folia/error.h"
#include "folia/params.h"
#include "folia/sim.h"

/* Ensemble statistics of F (eqn 8) across clones.  Standard deviations are sample ones
 * (divisor n - 1) and standard errors are std / sqrt(n), both NaN when n < 2; a mean over
 * no value is NaN.
 *
 * Per-step rows: row k belongs to history record k of every clone (step k).  Clones run
 * different numbers of steps to doubling: a clone whose history has no record k (it has
 * already stopped) holds its final value (its last finite F) in row k, so late rows
 * describe the whole ensemble, with n_running[k] telling how many clones still move.  A
 * record without F (fit stage off, or not a fit step when fit.every > 1) does not enter
 * its row; n_valid[k] counts the clones that did.  det F per row is the mean of the
 * clones' det F (not the det of the mean F).
 *
 * Final values: each clone's last record with a finite F (at doubling, or wherever the
 * clone stopped); clones with no finite F at all are left out (n_final counts the rest). */
typedef struct fol_ensemble_stats {
    int n_clones;         /* clones in the statistics */
    int n_excluded;       /* clones left out by the keep mask */
    size_t n_steps;       /* rows of the per-step arrays: the longest history */
    double *F_mean;       /* 9 n_steps, row-major F per row */
    double *F_std;        /* 9 n_steps */
    double *detF_mean;    /* n_steps */
    double *detF_std;     /* n_steps */
    int *n_running;       /* n_steps: clones with a record k of their own */
    int *n_valid;         /* n_steps: clones entering row k */

    int n_final;
    double final_F_mean[9], final_F_std[9], final_F_sem[9];
    double final_detF_mean, final_detF_std, final_detF_sem;
    /* Off-diagonal means and standard errors, order xy, xz, yx, yz, zx, zy (they should
     * vanish within a few standard errors: the division axis mu is e_x). */
    double offdiag_mean[6], offdiag_sem[6];
    double aniso_ratio, aniso_ratio_xz; /* (F_xx - 1)/(F_yy - 1), (F_xx - 1)/(F_zz - 1) */
    double eps[3];                      /* 1 - 1/F_ii of final_F_mean */
    /* the strain ratios in the options' convention (--eps-ratio, [stability] eps_ratio):
     * over the dominant expansion direction's strain eps_xx */
    double eps_ratio;                   /* eps_yy / eps_xx: what the stability stage takes */
    double eps_ratio_z;                 /* eps_zz / eps_xx */
    double final_cells_mean;            /* mean cell count of the last records */
    double final_step_mean;             /* mean step index of the last records */
} fol_ensemble_stats;

/* Statistics of n_clones histories, clone c being hist[c][0 .. len[c]) (a pure function:
 * the runner calls it, tests feed it synthetic series), over the clones with keep[c] != 0
 * (keep NULL: all; the rest are counted in n_excluded, see folia/quality.h).  An empty
 * history, or no clone kept, is an input error.  st is overwritten; free with
 * fol_ensemble_stats_free. */
FOL_API int fol_ensemble_compute_stats(int n_clones, const fol_step_record *const *hist,
                                       const size_t *len, const uint8_t *keep, fol_ensemble_stats *st,
                                       fol_error *err);
FOL_API void fol_ensemble_stats_free(fol_ensemble_stats *st);

/* Optional caller hooks (any pointer may be NULL).  Both are called from the worker
 * threads inside `#pragma omp critical(fol_ensemble_hook)`, so one at a time, in
 * completion order (which varies run to run: do not accumulate results here that must
 * be reproducible).  on_clone_done sees the finished clone before it is destroyed (e.g.
 * to write a final frame); on_progress follows it with the number of clones done.
 * Neither is called for a clone that failed or was abandoned after another's failure. */
typedef struct fol_ensemble_hooks {
    void *ctx;
    /* set (by a signal handler) to stop: each clone checks it before every step and the
     * run then returns FOL_EINTERRUPT; the clones finished so far were reported through
     * on_clone_done, which is what a caller checkpoints. */
    const volatile sig_atomic_t *stop;
    /* Clones already run (from a checkpoint): have[ci], have_len[ci] is clone ci's
     * history, or NULL to run it.  Those clones are copied into the result, not run
     * again, and get no on_clone_done; on_progress counts them as done. */
    const fol_step_record *const *have;
    const size_t *have_len;
    void (*on_clone_done)(void *ctx, int clone_index, const fol_sim *sim);
    void (*on_progress)(void *ctx, int done, int total);
    /* The clones this call runs: mine[ci] != 0 (NULL: all).  The others are neither run
     * nor reported, and their slots of the result stay empty (another process runs them:
     * src/run/distribute.c spreads an ensemble over MPI ranks this way). */
    const uint8_t *mine;
    /* Called on the thread that called fol_ensemble_run only (thread 0 of the team), inside
     * the same critical section as the other hooks: between the steps of its clones, and
     * every few milliseconds while it waits for the other threads at the end.  The place
     * where a caller with MPI_THREAD_FUNNELED talks to MPI during the run. */
    void (*poll)(void *ctx);
} fol_ensemble_hooks;

/* The result of one ensemble: every clone's full history (a copy of fol_sim_history,
 * record 0 the initial state) and, once fol_ensemble_summarise ran, the statistics.
 * The run itself computes none: which clones enter them is the caller's choice (the
 * fit stage leaves out the flagged ones, folia/quality.h), and it computes them once. */
typedef struct fol_ensemble {
    int kappa_index;
    double kappa;
    int n_clones;
    size_t *len;              /* n_clones history lengths */
    fol_step_record **hist;   /* n_clones histories, in clone order */
    fol_ensemble_stats stats;
} fol_ensemble;

/* Run the ensemble of kappa p->cells.kappa[kappa_index]: p->cells.clones clones in
 * parallel (`omp parallel for schedule(dynamic, 1)`; each clone fol_sim_create(p,
 * kappa_index, i) then fol_sim_step until fol_sim_finished, its relaxations
 * single-threaded inside the loop) and keep every history (res->stats stays empty).
 * A failing clone stops the clones of higher index; the error reported is that of the
 * lowest failing clone index (whatever the schedule), prefixed with the clone and kappa,
 * and res is then left empty.  res is overwritten; free with fol_ensemble_free. */
FOL_API int fol_ensemble_run(const fol_params *p, int kappa_index, const fol_ensemble_hooks *hooks,
                             fol_ensemble *res, fol_error *err);
FOL_API void fol_ensemble_free(fol_ensemble *res);

/* res->stats = fol_ensemble_compute_stats of res's histories over the clones with
 * keep[c] != 0 (keep NULL: all). */
FOL_API int fol_ensemble_summarise(fol_ensemble *res, const uint8_t *keep, fol_error *err);

#endif

