/* folia: relaxation of a clone to mechanical equilibrium (eqn 23), from the clone's
 * current positions (the previous equilibrium, moved by growth or division).
 *
 * relax.dynamics = overdamped (default): the end of the cells' overdamped motion
 * zeta_j dy_j/dt = F_j with zeta_j proportional to (1+g_j) r_j (cells/relax_overdamped.c);
 * = adr: the paper's adaptive dynamic relaxation (Kilic & Madenci 2010, paper ref 47;
 * cells/relax_adr.c).
 * The residual is dimensionless: max_j |F_j| / (E r0^2), F_j the force on cell j
 * (force density of eqn 23 times the cell volume of eqn 24). */
#ifndef FOLIA_RELAX_H
#define FOLIA_RELAX_H

#include "folia/clone.h"
#include "folia/error.h"
#include "folia/params.h"
#include "folia/step_record.h"

/* Workspace reused across relaxations of one clone: neighbour grid and lists,
 * positions and forces of the integrators.  One relaxer per clone; not shared between threads. */
typedef struct fol_relaxer fol_relaxer;

int fol_relaxer_create(fol_relaxer **out, fol_error *err);
void fol_relaxer_destroy(fol_relaxer *r);

/* Relax clone c in place.  May reorder the cells of c (space-filling curve).  Reaching
 * the cap (rp->max_iter force evaluations) returns FOL_OK with stats->capped = 1 when rp->on_cap is FOL_CAP_WARN, and
 * FOL_ECAP otherwise; NaN or a runaway residual returns FOL_ENUMERIC naming the cell.
 * Uses OpenMP threads when called outside a parallel region; bitwise identical results
 * for any thread count. */
int fol_relax(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech,
              const fol_relax_params *rp, fol_relax_stats *stats, fol_error *err);

/* Bytes held by the relaxer's workspace (for memory reports). */
size_t fol_relaxer_bytes(const fol_relaxer *r);

#endif
