/* Internal: the stage drivers of a run (cells, fit, stability, planes), in the order
 * fol_run calls them.  Each works on the run's state; stability and planes write their
 * groups of the result as they go (they keep nothing for later stages). */
#ifndef FOLIA_SRC_STAGES_H
#define FOLIA_SRC_STAGES_H

#include "folia/io.h"
#include "core/progress.h"
#include "folia/sim.h"

#include "run/run_state.h"

/* Every clone of every kappa not finished already (a checkpoint's), then each clone's
 * quality.  resumed (may be NULL) is the clone in progress of kappa index rki; the
 * stage takes it over. */
int fol_stage_cells(run_ctx *x, fol_sim *resumed, int rki, fol_error *err);
/* The F statistics of each kappa over its admissible clones. */
int fol_stage_fit(run_ctx *x, fol_error *err);
/* The onset (one path), the Fig 8 curve, or one onset per kappa from the fit. */
int fol_stage_stability(run_ctx *x, fol_h5 *h, fol_error *err);
/* Division-plane statistics per kappa (Fig 4). */
int fol_stage_planes(run_ctx *x, fol_h5 *h, fol_error *err);

#endif
