/* folia: wrinkling onset of a neo-Hookean film on a neo-Hookean half-space
 * (section 2.3, appendix A.2, eqns 35-48, Fig 8).
 *
 * Both layers carry the homogeneous stretch F = diag(lambda, eta, gamma),
 * gamma = 1/(lambda eta) (eqn 36).  A perturbation with reference wave vector
 * (k, rho) (eqn 39) is possible when det Q(lambda, eta; kh, rho h, mu_f/mu_s) = 0
 * (eqn 48).  Only kh, rho h and mu_f/mu_s matter; all wave numbers here are
 * dimensionless (times the reference film thickness h).
 *
 * Compression is eps = 1 - stretch: eps_xx = 1 - lambda, eps_yy = 1 - eta. */
#ifndef FOLIA_STABILITY_H
#define FOLIA_STABILITY_H

#include <signal.h>

#include "folia/api.h"
#include "folia/error.h"
#include "folia/params.h"

enum fol_mode {
    FOL_MODE_UNIAXIAL_X1 = 0,  /* rho = 0: wrinkles with crests along X2, wave along X1 */
    FOL_MODE_UNIAXIAL_X2 = 1,  /* k = 0 */
    FOL_MODE_CHECKERBOARD = 2, /* k = rho */
    FOL_MODE_OBLIQUE = 3       /* any other wave vector */
};

/* One onset point. */
typedef struct fol_onset {
    double eps_xx, eps_yy;  /* compressive strains at onset (1 - stretch) */
    double lambda, eta;     /* stretches along X1, X2 at onset (gamma = 1/(lambda eta)) */
    double kh, rho_h;       /* critical reference wave numbers times h */
    int mode;               /* enum fol_mode */
    int tie;                /* 1: uniaxial X1, uniaxial X2 and checkerboard tie within the
                             * tolerance (equi-biaxial onset); mode is then reported as
                             * checkerboard with kh = rho_h */
    long evals;             /* determinant evaluations spent on this point */
} fol_onset;

/* The scene table's [stability] defaults (src/params/param_table.c): root_tol 1e-10, min_tol 1e-5,
 * grid 8, mu_ratio 10, path curve with 121 points; eta and eps_ratio unset (NaN): the
 * onset functions take the path and its value as arguments. */
FOL_API void fol_stab_defaults(fol_stab_params *p);

/* Check a parameter set (mu_ratio >= 1 finite, tolerances in (0, 0.1), grid in
 * [3, 200], path-specific value in range).  FOL_OK or FOL_EINPUT with a message. */
FOL_API int fol_stab_check(const fol_stab_params *p, fol_error *err);

/* Scaled determinant whose zeros are those of det Q (eqn 48) at stretches lambda,
 * eta (> 0), wave vector (kh, rho_h) (>= 0, not both 0) and mu_ratio = mu_f/mu_s > 0.
 * Every entry of the underlying matrix is bounded (exponentials referred to the
 * nearer film face, a basis that stays independent as the two decay rates merge),
 * so *det is finite for kh from 1e-4 to 1e3; its sign at lambda = eta = 1 is the
 * same for every wave vector and mu_ratio. */
FOL_API int fol_stability_det(double lambda, double eta, double kh, double rho_h, double mu_ratio,
                              double *det, fol_error *err);

/* Loading paths of the onset functions: path FOL_PATH_ETA holds eta = value in (0, 1]
 * fixed and lowers lambda from 1 (Fig 8 procedure); FOL_PATH_RATIO follows
 * eps_yy = value * eps_xx (value >= 0).  Other paths are rejected.
 *
 * threads: how many OpenMP threads the independent problems of one call (the columns of
 * the onset's coarse grid, the points of the curve) spread over, by fol_batch_run
 * (src/core/linalg.h): <= 0 the OpenMP default, and 1 inside a parallel region.  Results are
 * the same bits for any thread count. */

/* Least compression along a path at which the fixed wave vector (kh, rho_h) becomes
 * unstable (first root of det Q).  out->mode classifies the given wave vector.
 * FOL_ENUMERIC when no root exists before a stretch of 0.02. */
FOL_API int fol_stability_critical(const fol_stab_params *p, int path, double value, double kh,
                                   double rho_h, fol_onset *out, fol_error *err);

/* Onset: the least compression along the path at which det Q = 0 for some wave vector,
 * minimised over all (kh, rho_h) >= 0 with kh^2 + rho_h^2 in [1e-8, 1e6].
 * Method: a grid x grid coarse grid on (log|k|h, angle) (roots to 1e-4), then GSL
 * Nelder-Mead (nmsimplex2) on (log|k|h, phi), angle = (pi/4)(1 - cos phi), each value a
 * GSL Brent root to root_tol; it stops when the simplex is smaller than min_tol or the
 * value has not improved by root_tol for 40 iterations, so |k|h is located to about
 * max(min_tol, sqrt(root_tol)) while the onset strain is good to root_tol.  The result
 * snaps to an axis or the diagonal when that costs nothing within the tolerance, and
 * tie is set when another of those shapes is within 4 root_tol. */
FOL_API int fol_stability_onset(const fol_stab_params *p, int path, double value, int threads,
                                fol_onset *out, fol_error *err);

/* The onset curve of Fig 8: n >= 2 proportional paths with direction angle
 * psi_i = (pi/2) i/(n-1), i.e. (eps_xx, eps_yy) proportional to (cos psi, sin psi):
 * from uniaxial X1 (psi = 0, eps_yy = 0) through the diagonal (psi = pi/4, exactly a
 * point when n is odd) to uniaxial X2 (psi = pi/2, eps_xx = 0).  The points are a batch
 * on `threads` threads (each point's grid then runs on its thread alone).  On failure
 * out[] holds what was computed and err names the first failing point; once *stop is
 * set (stop may be NULL) the points left fail with FOL_EINTERRUPT. */
FOL_API int fol_stability_curve(const fol_stab_params *p, int n, int threads, const volatile sig_atomic_t *stop,
                                fol_onset *out, fol_error *err);

/* Onset along the proportional path with unit-max direction (dx, dy) >= 0,
 * max(dx, dy) = 1: eps_xx = t dx, eps_yy = t dy (the curve's per-point routine). */
FOL_API int fol_stability_onset_dir(const fol_stab_params *p, double dx, double dy, int threads,
                                    fol_onset *out, fol_error *err);

/* "uniaxial-x1", "uniaxial-x2", "checkerboard", "oblique"; "unknown" otherwise. */
FOL_API const char *fol_mode_name(int mode);
/* What the mode means for the tissue, in words: its wave vector's direction and the
 * direction its folds run, relative to X1 (the dominant expansion direction of the
 * clones, the larger compression eps_xx of the film), e.g. "wave vector along X1, the
 * dominant expansion direction; folds run along X2, perpendicular to it". */
FOL_API const char *fol_mode_meaning(int mode);

#endif
