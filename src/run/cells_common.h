/* Internal: what the cells stage's two drivers share, in one process (run/stages.c) and
 * over MPI ranks (run/distribute.c): a clone's size at its start and at its stop rule, the
 * work it is expected to cost, and the warnings of its capped relaxations. */
#ifndef FOLIA_SRC_CELLS_COMMON_H
#define FOLIA_SRC_CELLS_COMMON_H

#include <stddef.h>

#include "folia/params.h"
#include "folia/step_record.h"

#include "core/progress.h"
#include "run/run_state.h"

/* Cells a clone starts from (1, or the block's n^3). */
double fol_cells_start(const fol_params *p);
/* Cells at the stop rule from n0 cells: stop_cells or stop_factor n0, the smaller where
 * both are set; 0 without either (max_steps only). */
double fol_cells_target(const fol_params *p, double n0);
/* The expected cost of one clone: the progress bar's measured cost model
 * (core/progress.h) from its start to its target, or max_steps without a target.  No
 * parameter of a kappa changes a clone's size: one cost for every clone of a run. */
double fol_cells_clone_cost(const fol_params *p);

/* The relaxations of history h (n records, the initial relaxation's included) that reached
 * max_iter, each reported as a warning (clone ci of kappa index ki) on x's progress
 * stream, breaking bar's line; their count. */
int fol_stage_count_capped(run_ctx *x, fol_progress *bar, int ki, int ci, const fol_step_record *h, size_t n);
/* The same for one record. */
int fol_stage_count_capped_step(run_ctx *x, fol_progress *bar, int ki, int ci, const fol_step_record *rec);

#endif
