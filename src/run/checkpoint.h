/* Internal: the checkpoint format (doc/results.md, "Checkpoints"): what a run has
 * finished and the one clone in progress, written beside the result as OUT.h5.ckpt. */
#ifndef FOLIA_SRC_CHECKPOINT_H
#define FOLIA_SRC_CHECKPOINT_H

#include "folia/sim.h"

#include "run/run_state.h"

/* Write x->ckpt_path: finished clones, frames and (s non-NULL) the clone s in progress,
 * of kappa index ki.  The previous checkpoint stays when this one fails. */
int fol_ckpt_write(run_ctx *x, const fol_sim *s, int ki, fol_error *err);
/* Is a periodic checkpoint due ([output] checkpoint_minutes)? */
int fol_ckpt_due(const run_ctx *x);
/* Read x->o->resume into x (finished clones, frames) and *s (the clone in progress of a
 * single-clone run, of kappa index *ki; NULL and -1 when there is none). */
int fol_ckpt_load(run_ctx *x, fol_sim **s, int *ki, fol_error *err);
/* FOL_EINPUT for a fresh run whose x->ckpt_path exists: the message names the checkpoint,
 * what it holds and the two ways on (--resume, --overwrite-checkpoint). */
int fol_ckpt_refuse_overwrite(const run_ctx *x, fol_error *err);

#endif
