/* folia: von Mises-Fisher sampling of the division directions (eqn 5) and the
 * division-plane statistics of Fig 4, on the streams of folia/rng.h.
 *
 * vMF on S^2 (eqn 5): the cosine w = mu.x has density kappa e^{kappa w} / (2 sinh kappa)
 * on [-1, 1] and the azimuth about mu is uniform.  Both samplers return t = 1 - w (the
 * "complement"), which keeps full relative precision near w = 1 at large kappa:
 *  - FOL_VMF_WOOD: Ulrich (1984) / Wood (1994) rejection, rewritten in terms of t;
 *  - FOL_VMF_INVERSE: t = -log1p(v expm1(-2 kappa)) / kappa, v ~ U(0,1), the exact
 *    inverse CDF.
 * Both are exact in distribution for every finite kappa >= 0 (kappa = 0: uniform sphere)
 * and never produce NaN/inf. */
#ifndef FOLIA_VMF_H
#define FOLIA_VMF_H

#include <signal.h>
#include <stddef.h>

#include "folia/api.h"
#include "folia/error.h"
#include "folia/rng.h"

/* ---- von Mises-Fisher (eqn 5) ---- */

/* One complement t = 1 - mu.x of a vMF(kappa) direction, t in [0, 2].  sampler is
 * enum fol_sampler (params.h).  kappa must be finite and >= 0 (not checked here). */
FOL_API double fol_vmf_sample_t(fol_rng *r, double kappa, int sampler);

/* One unit direction x ~ vMF(mu, kappa) (eqn 5).  mu must be a unit vector (see
 * fol_vmf_frame).  The azimuth about mu is uniform, in the frame of fol_vmf_frame. */
FOL_API void fol_vmf_sample(fol_rng *r, const double mu[3], double kappa, int sampler, double x[3]);

/* Orthonormal e1, e2 with (e1, e2, mu) right-handed, continuous and stable for every unit
 * mu (Duff et al. 2017, "Building an orthonormal basis, revisited"). */
FOL_API void fol_vmf_frame(const double mu[3], double e1[3], double e2[3]);

/* Check and normalise a mean direction: finite and nonzero, else FOL_EINPUT. */
FOL_API int fol_vmf_normalize_mu(const double mu_in[3], double mu[3], fol_error *err);

/* Exact CDF of the complement: P(1 - mu.x <= t), stable for kappa in [0, inf). */
FOL_API double fol_vmf_cdf_t(double kappa, double t);
/* Exact mean cosine E[mu.x] = coth(kappa) - 1/kappa (0 at kappa = 0), stable form. */
FOL_API double fol_vmf_mean_cos(double kappa);
/* 1 - E[mu.x], accurate also when it is tiny (large kappa). */
FOL_API double fol_vmf_mean_t(double kappa);

/* ---- Division-plane statistics (Fig. 4) ----
 *
 * Conventions: X1 anterior-posterior (the paper's mu = e1), X2 medial-lateral,
 * X3 dorsal-ventral.  Cuts: sagittal = X1-X3 plane (first axis X1), transverse = X1-X2
 * (first axis X1), coronal = X2-X3 (first axis X2).  The division plane has normal x
 * (the division direction); its trace in a cut with normal n_c is the line along
 * n_c x x.  The angle is between that trace and the cut's first axis, folded into
 * [0, 90] degrees, i.e. with (a, b) the components of x along the cut's (first, second)
 * axes, angle = atan2(|a|, |b|): a plane perpendicular to the first axis (x along it)
 * reads 90 (vertical), a plane containing it reads 0 (horizontal).  Classes:
 * horizontal [0, 30), oblique [30, 60), vertical [60, 90].  A direction normal to the
 * cut (a = b = 0) has no trace there and is counted in `degenerate`, not in the
 * histogram.  Standard errors are binomial: sqrt(p (1 - p) / counted). */
enum fol_cut { FOL_CUT_SAGITTAL = 0, FOL_CUT_TRANSVERSE = 1, FOL_CUT_CORONAL = 2 };
#define FOL_NCUTS 3
#define FOL_PLANE_MAX_BINS 360

typedef struct fol_plane_stats {
    size_t samples;                            /* directions drawn */
    int bins;                                  /* histogram bins over [0, 90] degrees */
    size_t hist[FOL_NCUTS][FOL_PLANE_MAX_BINS];/* counts per bin (last bin closed) */
    size_t degenerate[FOL_NCUTS];              /* directions normal to the cut */
    double fractions[FOL_NCUTS][3];            /* horizontal, oblique, vertical */
    double stderr_[FOL_NCUTS][3];              /* binomial standard errors */
} fol_plane_stats;

/* Name of a cut ("sagittal", "transverse", "coronal"). */
FOL_API const char *fol_cut_name(int cut);

/* Angle [degrees, 0..90] of the division plane with normal x in a cut (see above);
 * returns -1 for a direction normal to the cut. */
FOL_API double fol_plane_angle(const double x[3], int cut);

/* Draw `samples` directions from vMF(mu, kappa) and fill st.  FOL_EINPUT for bad
 * arguments (kappa < 0 or not finite, bins outside 1..FOL_PLANE_MAX_BINS, samples 0);
 * FOL_EINTERRUPT once *stop is set (checked every 65 536 draws; stop may be NULL). */
FOL_API int fol_plane_stats_sample(fol_rng *r, const double mu[3], double kappa, int sampler,
                                   size_t samples, int bins, const volatile sig_atomic_t *stop, fol_plane_stats *st,
                                   fol_error *err);

#endif
