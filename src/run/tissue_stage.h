/* Internal: the tissue stage of a run (doc/tissue.md, "The stage"): the onset points of
 * a scene's [tissue] section (or one per kappa of the fit), computed one after the other
 * with a checkpoint after each; what they leave is run/tissue_results.h. */
#ifndef FOLIA_SRC_TISSUE_STAGE_H
#define FOLIA_SRC_TISSUE_STAGE_H

#include "folia/error.h"

struct run_ctx;
/* Every point not finished (by a checkpoint x->o->resume): PETSc up, the onset, a
 * checkpoint.  A failed point is an error naming it (and its load step). */
int fol_stage_tissue(struct run_ctx *x, fol_error *err);

#endif
