/* folia: the cell population of one clone, as structure-of-arrays.
 *
 * Positions are SI metres.  Cells may be reordered (along a space-filling curve, for
 * memory locality) at any time by fol_clone_permute; anything that must survive a
 * reorder is stored per cell here, so identity lives in `id`, not in the index. */
#ifndef FOLIA_CLONE_H
#define FOLIA_CLONE_H

#include <stddef.h>
#include <stdint.h>

#include "folia/api.h"
#include "folia/error.h"

typedef struct fol_clone {
    size_t n;          /* number of cells */
    size_t cap;        /* allocated capacity (cells) */
    double *pos;       /* 3n: current position y_j, interleaved x,y,z [m] */
    double *g;         /* radial growth g_j (eqn 3), dimensionless */
    double *rate;      /* growth rate r_j for the current cell cycle (eqn 2) */
    double *radius;    /* base radius r_j of eqn 25 [m] (r0 for every cell in the paper) */
    int32_t *label;    /* clone label: ancestor among the first four cells (Fig 5) */
    int32_t *marker;   /* fiducial marker index 0..n_markers-1, or -1 (section 2.2) */
    int64_t *id;       /* unique cell id, never reused */
    int64_t *parent;   /* id of the parent cell, -1 for initial cells */
    int32_t *birth;    /* step at which the cell was born (0 for initial cells) */
    int64_t next_id;   /* next unused id */
    size_t n_markers;  /* number of fiducial markers (fixed after creation) */
    double *marker_ref;/* 3*n_markers: marker positions at t0 [m] */
} fol_clone;

FOL_API int fol_clone_init(fol_clone *c, size_t cap, fol_error *err);
FOL_API void fol_clone_free(fol_clone *c);

/* Make room for at least `cap` cells; preserves contents. */
FOL_API int fol_clone_reserve(fol_clone *c, size_t cap, fol_error *err);

/* Append one cell (all per-cell fields given); returns its index through *index. */
FOL_API int fol_clone_push(fol_clone *c, const double pos[3], double g, double rate, double radius,
                           int32_t label, int32_t marker, int64_t parent, int32_t birth,
                           size_t *index, fol_error *err);

/* Reorder cells: new cell i is old cell perm[i].  `scratch` must hold 3n doubles
 * (NULL: allocated internally). */
FOL_API int fol_clone_permute(fol_clone *c, const size_t *perm, double *scratch, fol_error *err);

/* Record current positions of all marker cells as their reference positions. */
FOL_API int fol_clone_set_marker_reference(fol_clone *c, fol_error *err);

/* Deep copy (dst must be zero-initialised or freed). */
FOL_API int fol_clone_copy(fol_clone *dst, const fol_clone *src, fol_error *err);

/* Bytes held by the clone's arrays (for memory reports). */
FOL_API size_t fol_clone_bytes(const fol_clone *c);

#endif
