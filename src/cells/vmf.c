/* folia: von Mises-Fisher sampling (eqn 5) and the division-plane statistics (Fig 4). */
#include "folia/vmf.h"

#include <math.h>
#include <string.h>

#include "folia/params.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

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
