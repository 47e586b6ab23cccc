/* Internal: the cells stage over MPI ranks (`mpirun -np N folia run`).
 *
 * Every rank computes the same plan: the clones of every kappa not finished yet (in a
 * checkpoint), largest expected cost first, each to the least loaded rank
 * (fol_dist_assign).  A rank runs its clones of each kappa on its OpenMP threads
 * (fol_ensemble_run with a mask) and ships each finished clone (its history through the
 * step-record codec, its final frame) to rank 0 as it finishes; rank 0 keeps them as if it
 * had run them, so its checkpoints hold every finished clone of every rank, and the result
 * is the one a single process writes, bit for bit.  MPI is only called from the thread that
 * started it (MPI_THREAD_FUNNELED): thread 0 of each rank, through the ensemble's poll hook.
 *
 * Messages (MPI point-to-point, MPI_COMM_WORLD): a worker sends rank 0 its finished clones
 * and, at the end of its part, its status; rank 0 sends the workers STOP (a signal, or a
 * failure elsewhere: they stop at their next step) and, once every worker's part has
 * ended, the run's status, the same on every rank. */
#ifndef FOLIA_SRC_DISTRIBUTE_H
#define FOLIA_SRC_DISTRIBUTE_H

#include <stddef.h>

#include "run/run_state.h"

/* owner[i] = the rank of item i (n items of expected cost cost[i]): longest processing
 * time first, ties in index order, each item to the least loaded rank (the lowest of equals).
 * Equal costs give a round robin in index order. */
void fol_dist_assign(size_t n, const double *cost, int ranks, int *owner);

/* Every unfinished clone of every kappa over the x->ranks ranks (x->p->cells.clones > 1).
 * Every rank returns the same status; on rank 0, x->kr then holds every clone, as after
 * one process's run, or (interrupted, or failed) the checkpoint holds the finished ones. */
int fol_dist_cells(run_ctx *x, fol_error *err);
/* Every rank's status before the run starts: the first failing rank's (with its message,
 * prefixed with the rank on the others), or FOL_OK if none failed. */
int fol_dist_all(run_ctx *x, int rc, fol_error *err);
/* Rank 0's status (and message) on every rank: after a part that rank 0 alone ran. */
int fol_dist_agree(run_ctx *x, int rc, fol_error *err);
/* Every history of rank 0 onto the other ranks (a stage after cells runs on all ranks:
 * the tissue stage takes the fit's F). */
int fol_dist_share(run_ctx *x, fol_error *err);

#endif
