/* folia: independent reproducible random streams and von Mises-Fisher sampling (eqn 5).
 *
 * Generator: Philox4x32-10 (Salmon et al., SC'11), a counter-based generator.  A stream
 * is (key, stream word, block counter): the key is splitmix64(scene seed); the stream word
 * packs (purpose, kappa index, clone index), so two streams of one seed never overlap
 * (Philox is a bijection of the counter for a fixed key).  The whole state is a few plain
 * integers (fol_rng_save / fol_rng_load), so checkpoints restore it exactly.  Nothing
 * here depends on threads: a stream belongs to one simulation.
 *
 * vMF on S^2 (eqn 5): the cosine w = mu.x has density kappa e^{kappa w} / (2 sinh kappa)
 * on [-1, 1] and the azimuth about mu is uniform.  Both samplers return t = 1 - w (the
 * "complement"), which keeps full relative precision near w = 1 at large kappa:
 *  - FOL_VMF_WOOD: Ulrich (1984) / Wood (1994) rejection, rewritten in terms of t;
 *  - FOL_VMF_INVERSE: t = -log1p(v expm1(-2 kappa)) / kappa, v ~ U(0,1), the exact
 *    inverse CDF.
 * Both are exact in distribution for every finite kappa >= 0 (kappa = 0: uniform sphere)
 * and never produce NaN/inf. */
#ifndef FOLIA_RNG_H
#define FOLIA_RNG_H

#include <signal.h>
#include <stddef.h>
#include <stdint.h>

#include "folia/error.h"

/* What a stream is for.  Each purpose of each simulation has its own stream. */
enum fol_stream_purpose {
    FOL_STREAM_SIZES = 0,      /* initial g of eqn 1 */
    FOL_STREAM_RATES = 1,      /* growth rates of eqn 2 */
    FOL_STREAM_DIRECTIONS = 2, /* division directions of eqn 5 */
    FOL_STREAM_MARKERS = 3,    /* which daughter keeps the fiducial marker */
    FOL_STREAM_PLANES = 4      /* division-plane statistics (Fig 4): the planes stage and
                                * `folia vmf`, stream (seed, kappa index, 0, planes) */
};

typedef struct fol_rng {
    uint32_t key[2];   /* from the scene seed */
    uint32_t ctr[4];   /* ctr[0..1]: block counter (low, high); ctr[2..3]: stream word */
    uint32_t buf[4];   /* output of the last block */
    int used;          /* 32-bit words of buf already consumed (4: buffer empty) */
} fol_rng;

/* Number of 64-bit words of a saved stream state. */
#define FOL_RNG_STATE_WORDS 4

/* Stream for (seed, kappa index, clone index, purpose).  kappa_index and clone_index
 * must lie in [0, 2^24) and [0, 2^32), purpose in [0, 256); returns FOL_EINPUT else. */
int fol_rng_init(fol_rng *r, uint64_t seed, int kappa_index, long clone_index, int purpose,
                 fol_error *err);

/* The Philox4x32-10 block function (exposed for known-answer tests). */
void fol_philox4x32_10(const uint32_t ctr[4], const uint32_t key[2], uint32_t out[4]);

/* splitmix64 finaliser: a bijective 64-bit mix (also used for hashing). */
uint64_t fol_splitmix64(uint64_t x);

uint32_t fol_rng_u32(fol_rng *r);
uint64_t fol_rng_u64(fol_rng *r);
/* Uniform on the open interval (0, 1), 53 random bits; never 0 or 1. */
double fol_rng_uniform(fol_rng *r);
/* Standard normal (Box-Muller, one value per two uniforms; exact). */
double fol_rng_normal(fol_rng *r);

/* Checkpointing: the state as FOL_RNG_STATE_WORDS integers, and back. */
void fol_rng_save(const fol_rng *r, uint64_t out[FOL_RNG_STATE_WORDS]);
int fol_rng_load(fol_rng *r, const uint64_t in[FOL_RNG_STATE_WORDS], fol_error *err);

/* ---- von Mises-Fisher (eqn 5) ---- */

/* One complement t = 1 - mu.x of a vMF(kappa) direction, t in [0, 2].  sampler is
 * enum fol_sampler (params.h).  kappa must be finite and >= 0 (not checked here). */
double fol_vmf_sample_t(fol_rng *r, double kappa, int sampler);

/* One unit direction x ~ vMF(mu, kappa) (eqn 5).  mu must be a unit vector (see
 * fol_vmf_frame).  The azimuth about mu is uniform, in the frame of fol_vmf_frame. */
void fol_vmf_sample(fol_rng *r, const double mu[3], double kappa, int sampler, double x[3]);

/* Orthonormal e1, e2 with (e1, e2, mu) right-handed, continuous and stable for every unit
 * mu (Duff et al. 2017, "Building an orthonormal basis, revisited"). */
void fol_vmf_frame(const double mu[3], double e1[3], double e2[3]);

/* Check and normalise a mean direction: finite and nonzero, else FOL_EINPUT. */
int fol_vmf_normalize_mu(const double mu_in[3], double mu[3], fol_error *err);

/* Exact CDF of the complement: P(1 - mu.x <= t), stable for kappa in [0, inf). */
double fol_vmf_cdf_t(double kappa, double t);
/* Exact mean cosine E[mu.x] = coth(kappa) - 1/kappa (0 at kappa = 0), stable form. */
double fol_vmf_mean_cos(double kappa);
/* 1 - E[mu.x], accurate also when it is tiny (large kappa). */
double fol_vmf_mean_t(double kappa);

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
const char *fol_cut_name(int cut);

/* Angle [degrees, 0..90] of the division plane with normal x in a cut (see above);
 * returns -1 for a direction normal to the cut. */
double fol_plane_angle(const double x[3], int cut);

/* Draw `samples` directions from vMF(mu, kappa) and fill st.  FOL_EINPUT for bad
 * arguments (kappa < 0 or not finite, bins outside 1..FOL_PLANE_MAX_BINS, samples 0);
 * FOL_EINTERRUPT once *stop is set (checked every 65 536 draws; stop may be NULL). */
int fol_plane_stats_sample(fol_rng *r, const double mu[3], double kappa, int sampler,
                           size_t samples, int bins, const volatile sig_atomic_t *stop, fol_plane_stats *st,
                           fol_error *err);

#endif
