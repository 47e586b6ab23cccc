/* folia: the growth deformation gradient from fiducial markers (section 2.2, eqns 6-8). */
#ifndef FOLIA_FIT_H
#define FOLIA_FIT_H

#include <stddef.h>

#include "folia/api.h"
#include "folia/clone.h"
#include "folia/error.h"

/* Largest accepted 2-norm condition number of the centred reference marker positions
 * (s_max / s_min of the m x 3 matrix Y_c, rows Y_j - Ybar).  Beyond it the markers are
 * taken as (numerically) coplanar or collinear and the fit is FOL_ENUMERIC: rounding then
 * leaves F with relative errors near 1e-8 (cond times machine epsilon) in the out-of-plane
 * column, far above what a physical marker set needs, while exactly planar sets in
 * floating point give 1e15 or more.  Any block or clone of cells sits near cond ~ 1. */
#define FOL_FIT_COND_MAX 1e8

/* F (row-major 3x3) best fitting cur = F ref over all marker pairs (eqn 8), computed in
 * O(m) from centred sums and solved by least squares; *cond (may be NULL) receives the
 * condition number of the centred reference positions.  Fewer than four markers or
 * coplanar markers: FOL_ENUMERIC with a message, F untouched.
 * ref and cur hold 3m doubles, marker j at [3j, 3j+3) (x, y, z).  Non-finite input is
 * FOL_ENUMERIC.  When the markers are rejected as coplanar *cond still receives the
 * condition number that was too large. */
FOL_API int fol_fit_points(const double *ref, const double *cur, size_t m, double F[9], double *cond,
                           fol_error *err);

/* The literal eqn 8 (O(m^2)): Lambda_t Lambda_0^T and Lambda_0 Lambda_0^T summed over all
 * m(m-1)/2 marker pairs, then F Lambda_0 Lambda_0^T = Lambda_t Lambda_0^T solved by LU
 * (fol_solve).  For tests and benchmarks of fol_fit_points.  *cond is the same quantity
 * (condition of Lambda_0, from the square root of that of Lambda_0 Lambda_0^T) and the
 * same FOL_FIT_COND_MAX / m >= 4 rules apply, but forming Lambda_0 Lambda_0^T squares the
 * condition number, so a plane that is exact only up to rounding (cond ~ 1e16 there, ~1e8
 * after the square root) may slip through: production code uses fol_fit_points. */
FOL_API int fol_fit_points_pairs(const double *ref, const double *cur, size_t m, double F[9],
                                 double *cond, fol_error *err);

/* fol_fit_points for count independent marker sets (the clones of an ensemble, say): set i
 * has m[i] markers at ref[i], cur[i] (3 m[i] doubles each) and gives F + 9 i, cond[i] (cond
 * may be NULL) and status[i] (status may be NULL).  The sets are a batch on `threads`
 * threads (fol_batch_run in src/core/linalg.h: <= 0 the OpenMP default, 1 inside a parallel
 * region); every set is fitted alone, so the results are the same bits for any thread
 * count.  Returns FOL_OK when every set fitted, else the status of the first failing set,
 * with its message (prefixed "marker set i: ") in err. */
FOL_API int fol_fit_points_batch(size_t count, const double *const *ref, const double *const *cur,
                                 const size_t *m, int threads, double *F, double *cond, int *status,
                                 fol_error *err);

/* fol_fit_points on the fiducial markers of a clone (marker_ref vs current positions).
 * Every marker index 0..n_markers-1 must be carried by exactly one cell (FOL_EINPUT
 * otherwise). */
FOL_API int fol_fit_clone(const fol_clone *c, double F[9], double *cond, fol_error *err);

#endif
