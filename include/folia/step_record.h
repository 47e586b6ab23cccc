/* folia: what one step of a clone leaves behind (fol_sim_history, the ensembles, the
 * checkpoints): the step's cell count, divisions, Delta CN, its two relaxations and the
 * fitted F. */
#ifndef FOLIA_STEP_RECORD_H
#define FOLIA_STEP_RECORD_H

#include <stddef.h>

/* One relaxation of the clone to equilibrium (src/cells/relax.c). */
typedef struct fol_relax_stats {
    int iterations;     /* iterations used */
    int settle_iterations; /* overdamped: of them, the settling's (relax_overdamped.c) */
    double residual;    /* final dimensionless residual */
    int capped;         /* 1 if the iteration cap was reached before tol */
    int rebuilds;       /* neighbour-list rebuilds */
    int remasses;       /* mass updates after bonds joined a horizon between rebuilds */
    double max_move;    /* largest distance a cell moved in this relaxation [m] */
    int unbonded;       /* cells left without any bond (eqns 21-22, 27) at the end; a
                         * one-cell clone has none */
    int unbonded_markers; /* fiducial markers among them */
    int refreshes;      /* relaxations again from eqn 21's horizons (relax.refresh) */
    int changed;        /* bonds (list entries) at the end that differ from eqn 21's at the
                         * final positions: 0 for an equilibrium of eqn 21 itself */
} fol_relax_stats;

typedef struct fol_step_record {
    int step;                       /* 1-based step index (0: the initial relaxation) */
    size_t cells;                   /* cell count after the step */
    int divisions;                  /* divisions in this step */
    double dcn;                     /* Delta CN of eqn 4: log2 CN_k - log2 CN_{k-1} */
    fol_relax_stats relax_growth;   /* relaxation after the growth substep */
    fol_relax_stats relax_division; /* relaxation after the division substep (0 iters if none) */
    double F[9];                    /* fitted F (eqn 8) after the step, row-major; only if the
                                       fit stage is on and the step is a fit step, else NaN */
    double detF;                    /* det F (NaN when F is not computed) */
    double fit_cond;                /* condition number of the fit (NaN when not computed) */
} fol_step_record;

#endif
