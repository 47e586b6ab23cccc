/* Internal: the onset points of a scene's [tissue] section (growth = path), one per Fig 8
 * case (or the one loading) and path value; the scene's check counts them, the tissue stage
 * (src/run/tissue_stage.c) computes them. */
#ifndef FOLIA_SRC_TISSUE_POINTS_H
#define FOLIA_SRC_TISSUE_POINTS_H

#include "folia/params.h"

#define FOL_TISSUE_MAX_POINTS 256

/* One onset point: the model's parameters and where the point comes from. */
typedef struct fol_tissue_stage_point {
    fol_tissue_params par;
    int case_id;     /* Fig 8 case 0-4 ([tissue] cases), else -1 */
    int kappa_index; /* growth = fit: the fit's kappa index, else -1 */
    int swapped;     /* 1: the cell's X1, X2 are the fit's X2, X1 (plane strain follows X1
                      * waves, so X1 is the direction of the larger in-plane growth); the
                      * result is reported in the fit's frame, the control net in the cell's */
} fol_tissue_stage_point;

/* growth = path: one point per case (or the one loading) and path value, in that order;
 * the count, or -1 when there would be more than max. */
int fol_tissue_points(const fol_tissue_stage_params *tp, fol_tissue_stage_point *pts, int max);

#endif
