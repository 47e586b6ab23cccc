/* folia: the reduced models' internal entry points (src/tissue/tissue_reduced.c, the flat
 * box; src/tissue/tissue_reduced_ring.c, the curved domain's cross-section). */
#ifndef FOLIA_TISSUE_REDUCED_H
#define FOLIA_TISSUE_REDUCED_H

#include "folia/tissue.h"

/* The onset of the ring or sector of p (tissue.geometry = cylinder; dim 2 the
 * cross-section, dim 3 the segment with axial waves) one wave at a time; fills out as
 * fol_tissue_reduced_onset (wave_m: the waves across the sector, kh_cell the one-wave kh,
 * rho_h the axial wave). */
int tissue_reduced_ring_onset(const fol_tissue_params *p, fol_tissue_result *out, fol_error *err);

#endif
