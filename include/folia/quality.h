/* folia: is a grown clone a physically admissible result?  Quality flags of one clone
 * from its history (doc/validity.md).
 *
 * A relaxed clone is admissible when every relaxation reached relax.tol, no cell was
 * moved farther in one relaxation than relax.max_move, and at the end every cell is held
 * by at least one bond (k in H_j or j in H_k, eqns 21-22, unbroken by eqn 27).  A cell
 * that no horizon holds feels no force (eqn 23): the relaxation leaves it where it is, so
 * it is an equilibrium of the model, but a detached one; its clone is flagged.  The fit
 * stage leaves flagged clones out of the F statistics unless fit.keep_flagged is set. */
#ifndef FOLIA_QUALITY_H
#define FOLIA_QUALITY_H

#include <stddef.h>

#include "folia/api.h"
#include "folia/sim.h"

enum fol_quality_flag {
    FOL_QUALITY_DETACHED = 1,    /* a cell without a bond at the end */
    FOL_QUALITY_CAPPED = 2,      /* a relaxation reached relax.max_iter */
    FOL_QUALITY_MOVED = 4,       /* a relaxation moved a cell farther than relax.max_move */
    FOL_QUALITY_LOST_MARKER = 8  /* a fiducial marker without a bond at the end */
};
#define FOL_QUALITY_NFLAGS 4

typedef struct fol_clone_quality {
    int detached;          /* cells without a bond after the last step */
    int lost_markers;      /* fiducial markers among them */
    int capped;            /* relaxations that reached the cap */
    int capped_step;       /* step of the first of them (-1: none) */
    double max_move;       /* largest move of one cell in one relaxation [m] */
    int max_move_step;     /* its step */
    unsigned flags;        /* enum fol_quality_flag bits */
} fol_clone_quality;

/* The quality of the clone whose history is h[0 .. len), len >= 1; max_move [m] is the
 * move that flags it. */
FOL_API void fol_clone_quality_of(const fol_step_record *h, size_t len, double max_move,
                                  fol_clone_quality *q);

/* Name of flag bit i (0 .. FOL_QUALITY_NFLAGS - 1): "detached", "capped", "moved",
 * "lost_marker". */
FOL_API const char *fol_quality_flag_name(int i);

#endif
