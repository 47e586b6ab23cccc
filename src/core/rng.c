#include "folia/rng.h"

#include <math.h>
#include <string.h>

#include "folia/params.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

uint64_t fol_splitmix64(uint64_t x)
{
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

/* Philox4x32-10, as in Random123 (Salmon, Moraes, Dror, Shaw, SC'11). */
void fol_philox4x32_10(const uint32_t ctr[4], const uint32_t key[2], uint32_t out[4])
{
    uint32_t c0 = ctr[0], c1 = ctr[1], c2 = ctr[2], c3 = ctr[3];
    uint32_t k0 = key[0], k1 = key[1];
    for (int round = 0; round < 10; round++) {
        if (round > 0) {
            k0 += 0x9E3779B9u;
            k1 += 0xBB67AE85u;
        }
        uint64_t p0 = (uint64_t)0xD2511F53u * c0;
        uint64_t p1 = (uint64_t)0xCD9E8D57u * c2;
        uint32_t hi0 = (uint32_t)(p0 >> 32), lo0 = (uint32_t)p0;
        uint32_t hi1 = (uint32_t)(p1 >> 32), lo1 = (uint32_t)p1;
        c0 = hi1 ^ c1 ^ k0;
        c1 = lo1;
        c2 = hi0 ^ c3 ^ k1;
        c3 = lo0;
    }
    out[0] = c0; out[1] = c1; out[2] = c2; out[3] = c3;
}

int fol_rng_init(fol_rng *r, uint64_t seed, int kappa_index, long clone_index, int purpose,
                 fol_error *err)
{
    if (kappa_index < 0 || kappa_index >= (1 << 24))
        return fol_error_set(err, FOL_EINPUT, "rng: kappa index %d outside [0, 2^24)", kappa_index);
    if (clone_index < 0 || (unsigned long)clone_index > 0xFFFFFFFFul)
        return fol_error_set(err, FOL_EINPUT, "rng: clone index %ld outside [0, 2^32)", clone_index);
    if (purpose < 0 || purpose > 255)
        return fol_error_set(err, FOL_EINPUT, "rng: stream purpose %d outside [0, 256)", purpose);
    memset(r, 0, sizeof *r);
    uint64_t k = fol_splitmix64(seed);
    r->key[0] = (uint32_t)k;
    r->key[1] = (uint32_t)(k >> 32);
    /* The stream word is part of the counter: distinct streams never share a block. */
    r->ctr[2] = (uint32_t)clone_index;
    r->ctr[3] = ((uint32_t)purpose << 24) | (uint32_t)kappa_index;
    r->used = 4;
    return FOL_OK;
}

static void refill(fol_rng *r)
{
    fol_philox4x32_10(r->ctr, r->key, r->buf);
    if (++r->ctr[0] == 0)
        ++r->ctr[1];
    r->used = 0;
}

uint32_t fol_rng_u32(fol_rng *r)
{
    if (r->used >= 4)
        refill(r);
    return r->buf[r->used++];
}

uint64_t fol_rng_u64(fol_rng *r)
{
    uint64_t hi = fol_rng_u32(r);
    uint64_t lo = fol_rng_u32(r);
    return (hi << 32) | lo;
}

double fol_rng_uniform(fol_rng *r)
{
    /* (k + 1/2) 2^-53, k in [0, 2^53): strictly inside (0, 1), symmetric about 1/2. */
    return ((double)(fol_rng_u64(r) >> 11) + 0.5) * 0x1.0p-53;
}

double fol_rng_normal(fol_rng *r)
{
    double u1 = fol_rng_uniform(r);
    double u2 = fol_rng_uniform(r);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * M_PI * u2);
}

void fol_rng_save(const fol_rng *r, uint64_t out[FOL_RNG_STATE_WORDS])
{
    out[0] = (uint64_t)r->key[0] | ((uint64_t)r->key[1] << 32);
    out[1] = (uint64_t)r->ctr[0] | ((uint64_t)r->ctr[1] << 32);
    out[2] = (uint64_t)r->ctr[2] | ((uint64_t)r->ctr[3] << 32);
    out[3] = (uint64_t)r->used;
}

int fol_rng_load(fol_rng *r, const uint64_t in[FOL_RNG_STATE_WORDS], fol_error *err)
{
    if (in[3] > 4)
        return fol_error_set(err, FOL_EINPUT, "rng: saved state has %llu used words (max 4)",
                             (unsigned long long)in[3]);
    if (in[3] < 4 && in[1] == 0)
        return fol_error_set(err, FOL_EINPUT, "rng: saved state has a live buffer but no block drawn");
    memset(r, 0, sizeof *r);
    r->key[0] = (uint32_t)in[0];
    r->key[1] = (uint32_t)(in[0] >> 32);
    r->ctr[2] = (uint32_t)in[2];
    r->ctr[3] = (uint32_t)(in[2] >> 32);
    r->used = (int)in[3];
    if (r->used < 4) {
        /* Regenerate the live buffer: it is the block before the counter. */
        uint64_t prev = in[1] - 1;
        r->ctr[0] = (uint32_t)prev;
        r->ctr[1] = (uint32_t)(prev >> 32);
        fol_philox4x32_10(r->ctr, r->key, r->buf);
    }
    r->ctr[0] = (uint32_t)in[1];
    r->ctr[1] = (uint32_t)(in[1] >> 32);
    return FOL_OK;
}

/* ---- von Mises-Fisher ---- */

/* Below this kappa the vMF cosine is uniform to double precision (corrections O(kappa)). */
#define KAPPA_UNIFORM 1e-100

/* Exact inverse CDF of t = 1 - w (eqn 5 integrated over the azimuth):
 * P(t <= s) = expm1(-kappa s) / expm1(-2 kappa), so t = -log1p(v expm1(-2 kappa)) / kappa.
 * The naive 1 + log(u + (1 - u) e^{-2 kappa}) / kappa cancels for small kappa. */
static double vmf_t_inverse(fol_rng *r, double kappa)
{
    double v = fol_rng_uniform(r);
    if (kappa < KAPPA_UNIFORM)
        return 2.0 * v;
    double t = -log1p(v * expm1(-2.0 * kappa)) / kappa;
    return t < 0.0 ? 0.0 : (t > 2.0 ? 2.0 : t);
}

/* Ulrich-Wood rejection (Wood 1994, dimension 3, so Z ~ Beta(1, 1) = U(0, 1)), with
 * every quantity written through t = 1 - W and a = 1 - x0 = 2b / (1 + b) so nothing
 * cancels near W = 1.  The test  kappa W + 2 log(1 - x0 W) - c >= log U  with
 * c = kappa x0 + 2 log(1 - x0^2) becomes
 *   kappa (a - t) + 2 log((a + x0 t) / (a (1 + x0))) >= log U. */
static double vmf_t_wood(fol_rng *r, double kappa)
{
    double b = 1.0 / (kappa + hypot(kappa, 1.0)); /* = (-2k + sqrt(4k^2 + 4)) / 2 */
    double x0 = (1.0 - b) / (1.0 + b);
    double a = 2.0 * b / (1.0 + b);
    if (!(a > 0.0))
        return 0.0; /* kappa so large that b underflows: the point mass at mu */
    double norm = a * (1.0 + x0);
    for (;;) {
        double z = fol_rng_uniform(r);
        double u = fol_rng_uniform(r);
        double t = 2.0 * b * z / ((1.0 - z) + b * z);
        if (t > 2.0)
            t = 2.0;
        double e = kappa * (a - t) + 2.0 * log((a + x0 * t) / norm);
        if (e >= log(u))
            return t;
    }
}

double fol_vmf_sample_t(fol_rng *r, double kappa, int sampler)
{
    return sampler == FOL_VMF_INVERSE ? vmf_t_inverse(r, kappa) : vmf_t_wood(r, kappa);
}

void fol_vmf_frame(const double mu[3], double e1[3], double e2[3])
{
    double sign = copysign(1.0, mu[2]);
    double a = -1.0 / (sign + mu[2]);
    double b = mu[0] * mu[1] * a;
    e1[0] = 1.0 + sign * mu[0] * mu[0] * a;
    e1[1] = sign * b;
    e1[2] = -sign * mu[0];
    e2[0] = b;
    e2[1] = sign + mu[1] * mu[1] * a;
    e2[2] = -mu[1];
}

int fol_vmf_normalize_mu(const double mu_in[3], double mu[3], fol_error *err)
{
    double n = hypot(hypot(mu_in[0], mu_in[1]), mu_in[2]);
    if (!isfinite(n) || !(n > 0.0))
        return fol_error_set(err, FOL_EINPUT, "vMF mean direction (%g, %g, %g) is not a finite nonzero vector",
                             mu_in[0], mu_in[1], mu_in[2]);
    for (int i = 0; i < 3; i++)
        mu[i] = mu_in[i] / n;
    return FOL_OK;
}

/* Direction of eqn 5: x = (1 - t) mu + sqrt(t (2 - t)) (cos phi e1 + sin phi e2). */
void fol_vmf_sample(fol_rng *r, const double mu[3], double kappa, int sampler, double x[3])
{
    double t = fol_vmf_sample_t(r, kappa, sampler);
    double phi = 2.0 * M_PI * fol_rng_uniform(r);
    double s = sqrt(t * (2.0 - t));
    double c = s * cos(phi), d = s * sin(phi);
    double e1[3], e2[3];
    fol_vmf_frame(mu, e1, e2);
    for (int i = 0; i < 3; i++)
        x[i] = (1.0 - t) * mu[i] + c * e1[i] + d * e2[i];
}

double fol_vmf_cdf_t(double kappa, double t)
{
    if (!(t > 0.0))
        return 0.0;
    if (t >= 2.0)
        return 1.0;
    if (kappa < KAPPA_UNIFORM)
        return 0.5 * t;
    return expm1(-kappa * t) / expm1(-2.0 * kappa);
}

double fol_vmf_mean_cos(double kappa)
{
    if (kappa < 0.1) {
        /* Langevin series: terms shrink by ~kappa^2 / 10, five terms are exact here. */
        double k2 = kappa * kappa;
        return kappa * (1.0 / 3.0 + k2 * (-1.0 / 45.0 + k2 * (2.0 / 945.0 +
                        k2 * (-1.0 / 4725.0 + k2 * (2.0 / 93555.0)))));
    }
    double m = expm1(-2.0 * kappa);   /* coth k = -(2 + m) / m, no overflow */
    return -(2.0 + m) / m - 1.0 / kappa;
}

double fol_vmf_mean_t(double kappa)
{
    if (kappa < 1.0)
        return 1.0 - fol_vmf_mean_cos(kappa);
    /* 1 - coth k + 1/k = 1/k + 2 e^{-2k} / expm1(-2k) */
    return 1.0 / kappa + 2.0 * exp(-2.0 * kappa) / expm1(-2.0 * kappa);
}

/* ---- Fig. 4 ---- */

const char *fol_cut_name(int cut)
{
    switch (cut) {
    case FOL_CUT_SAGITTAL: return "sagittal";
    case FOL_CUT_TRANSVERSE: return "transverse";
    case FOL_CUT_CORONAL: return "coronal";
    default: return "unknown";
    }
}

double fol_plane_angle(const double x[3], int cut)
{
    /* (first, second) axes of the cut: sagittal (X1, X3), transverse (X1, X2),
     * coronal (X2, X3).  The trace n_c x x has components (b, -a) up to sign, so its
     * angle with the first axis is atan2(|a|, |b|). */
    static const int axes[FOL_NCUTS][2] = {{0, 2}, {0, 1}, {1, 2}};
    double a = fabs(x[axes[cut][0]]), b = fabs(x[axes[cut][1]]);
    if (a == 0.0 && b == 0.0)
        return -1.0;
    return atan2(a, b) * (180.0 / M_PI);
}

int fol_plane_stats_sample(fol_rng *r, const double mu_in[3], double kappa, int sampler,
                           size_t samples, int bins, const volatile sig_atomic_t *stop, fol_plane_stats *st,
                           fol_error *err)
{
    if (!isfinite(kappa) || kappa < 0.0)
        return fol_error_set(err, FOL_EINPUT, "vMF kappa must be finite and >= 0, got %g", kappa);
    if (bins < 1 || bins > FOL_PLANE_MAX_BINS)
        return fol_error_set(err, FOL_EINPUT, "histogram bins must be in [1, %d], got %d",
                             FOL_PLANE_MAX_BINS, bins);
    if (samples == 0)
        return fol_error_set(err, FOL_EINPUT, "need at least one sample");
    if (sampler != FOL_VMF_WOOD && sampler != FOL_VMF_INVERSE)
        return fol_error_set(err, FOL_EINPUT, "unknown vMF sampler %d", sampler);
    double mu[3];
    int rc = fol_vmf_normalize_mu(mu_in, mu, err);
    if (rc)
        return rc;
    memset(st, 0, sizeof *st);
    st->samples = samples;
    st->bins = bins;
    size_t cls[FOL_NCUTS][3] = {{0}};
    for (size_t s = 0; s < samples; s++) {
        if ((s & 0xffff) == 0 && stop && *stop) /* every 65 536 draws: a few ms */
            return fol_error_set(err, FOL_EINTERRUPT, "interrupted after %zu of %zu directions", s, samples);
        double x[3];
        fol_vmf_sample(r, mu, kappa, sampler, x);
        for (int c = 0; c < FOL_NCUTS; c++) {
            double ang = fol_plane_angle(x, c);
            if (ang < 0.0) {
                st->degenerate[c]++;
                continue;
            }
            int k = (int)(ang / 90.0 * bins);
            if (k >= bins)
                k = bins - 1;
            st->hist[c][k]++;
            cls[c][ang < 30.0 ? 0 : (ang < 60.0 ? 1 : 2)]++;
        }
    }
    for (int c = 0; c < FOL_NCUTS; c++) {
        size_t n = samples - st->degenerate[c];
        for (int k = 0; k < 3; k++) {
            double p = n ? (double)cls[c][k] / (double)n : 0.0;
            st->fractions[c][k] = p;
            st->stderr_[c][k] = n ? sqrt(p * (1.0 - p) / (double)n) : 0.0;
        }
    }
    return FOL_OK;
}
