/* Tests of the rng module: Philox known answers, stream independence and checkpointing,
 * exactness of both vMF samplers (eqn 5) by Kolmogorov-Smirnov tests, and the Fig. 4
 * division-plane statistics against quadrature and limiting cases. */
#include <criterion/criterion.h>

#include <math.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>

#include "folia/params.h"
#include "folia/vmf.h"
#include "folia/scene.h"

#include "testutil.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static double cdf_t(double t, const void *ctx) { return fol_vmf_cdf_t(*(const double *)ctx, t); }
static double cdf_unif_pi(double phi, const void *ctx) { (void)ctx; return (phi + M_PI) / (2.0 * M_PI); }
static double cdf_normal(double z, const void *ctx) { (void)ctx; return 0.5 * erfc(-z / sqrt(2.0)); }
static double cdf_unit(double u, const void *ctx) { (void)ctx; return u; }

static void cross(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* ---- generator ---- */

Test(rng, philox_known_answers)
{
    /* Random123 tests/kat_vectors, rows "philox4x32 10". */
    static const uint32_t kat[3][10] = {
        {0, 0, 0, 0, 0, 0, 0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8},
        {0xffffffff, 0xffffffff, 0xffffffff, 0xffffffff, 0xffffffff, 0xffffffff,
         0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd},
        {0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344, 0xa4093822, 0x299f31d0,
         0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1}};
    for (int i = 0; i < 3; i++) {
        uint32_t out[4];
        fol_philox4x32_10(kat[i], kat[i] + 4, out);
        for (int j = 0; j < 4; j++)
            cr_assert_eq(out[j], kat[i][6 + j], "KAT %d word %d: %08x != %08x", i, j, out[j], kat[i][6 + j]);
    }
}

Test(rng, streams_distinct_and_reproducible)
{
    fol_rng a, b;
    cr_assert_eq(fol_rng_init(&a, 1, 0, 0, FOL_STREAM_RATES, NULL), FOL_OK);
    cr_assert_eq(fol_rng_init(&b, 1, 0, 0, FOL_STREAM_RATES, NULL), FOL_OK);
    for (int i = 0; i < 100; i++)
        cr_assert_eq(fol_rng_u64(&a), fol_rng_u64(&b));
    /* Neighbouring seeds, kappa indices, clone indices and purposes: different streams. */
    uint64_t first[5];
    int cfg[5][4] = {{1, 0, 0, 0}, {2, 0, 0, 0}, {1, 1, 0, 0}, {1, 0, 1, 0}, {1, 0, 0, 1}};
    for (int i = 0; i < 5; i++) {
        cr_assert_eq(fol_rng_init(&a, (uint64_t)cfg[i][0], cfg[i][1], cfg[i][2], cfg[i][3], NULL), FOL_OK);
        first[i] = fol_rng_u64(&a);
        for (int j = 0; j < i; j++)
            cr_assert_neq(first[i], first[j], "streams %d and %d coincide", i, j);
    }
    fol_error e;
    cr_assert_eq(fol_rng_init(&a, 1, -1, 0, 0, &e), FOL_EINPUT);
    cr_assert_eq(fol_rng_init(&a, 1, 0, -3, 0, &e), FOL_EINPUT);
    cr_assert_eq(fol_rng_init(&a, 1, 0, 0, 256, &e), FOL_EINPUT);
}

Test(rng, save_load_continues_exactly)
{
    for (int skip = 0; skip < 9; skip++) {
        fol_rng a, b;
        fol_rng_init(&a, 42, 3, 7, FOL_STREAM_DIRECTIONS, NULL);
        for (int i = 0; i < skip; i++)
            (void)fol_rng_u32(&a);
        uint64_t w[FOL_RNG_STATE_WORDS];
        fol_rng_save(&a, w);
        memset(&b, 0xAB, sizeof b);
        cr_assert_eq(fol_rng_load(&b, w, NULL), FOL_OK);
        for (int i = 0; i < 20; i++)
            cr_assert_eq(fol_rng_u32(&a), fol_rng_u32(&b), "skip %d draw %d", skip, i);
    }
    uint64_t bad[FOL_RNG_STATE_WORDS] = {1, 0, 0, 5};
    fol_rng c;
    fol_error e;
    cr_assert_eq(fol_rng_load(&c, bad, &e), FOL_EINPUT);
    bad[3] = 2; /* live buffer but no block drawn */
    cr_assert_eq(fol_rng_load(&c, bad, &e), FOL_EINPUT);
}

Test(rng, uniform_open_interval_and_normal_exact)
{
    enum { N = 50000 };
    double *v = malloc(N * sizeof *v);
    fol_rng r;
    fol_rng_init(&r, 9, 0, 0, 0, NULL);
    for (int i = 0; i < N; i++) {
        v[i] = fol_rng_uniform(&r);
        cr_assert(v[i] > 0.0 && v[i] < 1.0);
    }
    cr_assert_gt(ks_pvalue(v, N, cdf_unit, NULL), 1e-3);
    for (int i = 0; i < N; i++) {
        v[i] = fol_rng_normal(&r);
        cr_assert(isfinite(v[i]));
    }
    cr_assert_gt(ks_pvalue(v, N, cdf_normal, NULL), 1e-3);
    free(v);
}

/* ---- vMF (eqn 5) ---- */

static const double kappas[] = {0.0, 1e-9, 0.5, 2.0, 16.0, 1e4, 1e8};
#define NKAPPA (sizeof kappas / sizeof kappas[0])

/* Independent of fol_vmf_frame: Gram-Schmidt from the axis least aligned with mu. */
static void test_frame(const double mu[3], double u1[3], double u2[3])
{
    int k = 0;
    for (int i = 1; i < 3; i++)
        if (fabs(mu[i]) < fabs(mu[k]))
            k = i;
    double h[3] = {0, 0, 0};
    h[k] = 1.0;
    double d = mu[k];
    for (int i = 0; i < 3; i++)
        u1[i] = h[i] - d * mu[i];
    double n = sqrt(u1[0] * u1[0] + u1[1] * u1[1] + u1[2] * u1[2]);
    for (int i = 0; i < 3; i++)
        u1[i] /= n;
    cross(mu, u1, u2);
}

static void check_vmf(const double mu_in[3], int sampler, double kappa, size_t n, uint64_t seed)
{
    double mu[3];
    cr_assert_eq(fol_vmf_normalize_mu(mu_in, mu, NULL), FOL_OK);
    double u1[3], u2[3];
    test_frame(mu, u1, u2);
    double *t = malloc(n * sizeof *t), *phi = malloc(n * sizeof *phi);
    fol_rng r;
    fol_rng_init(&r, seed, 0, 0, FOL_STREAM_DIRECTIONS, NULL);
    double sw = 0.0, st = 0.0, st2 = 0.0;
    for (size_t i = 0; i < n; i++) {
        double x[3];
        fol_vmf_sample(&r, mu, kappa, sampler, x);
        double nn = 0.0, dd = 0.0, w = 0.0, a = 0.0, b = 0.0;
        for (int k = 0; k < 3; k++) {
            cr_assert(isfinite(x[k]), "non-finite x at kappa %g", kappa);
            nn += x[k] * x[k];
            dd += (x[k] - mu[k]) * (x[k] - mu[k]);
            w += mu[k] * x[k];
            a += u1[k] * x[k];
            b += u2[k] * x[k];
        }
        cr_assert(fabs(nn - 1.0) < 1e-13, "|x|^2 = %.17g", nn);
        t[i] = 0.5 * dd;   /* = 1 - mu.x, without cancellation near mu */
        phi[i] = atan2(b, a);
        sw += w;
        st += t[i];
        st2 += t[i] * t[i];
    }
    double mt = st / (double)n;
    double sd = sqrt(fmax(st2 / (double)n - mt * mt, 0.0));
    double se = sd / sqrt((double)n);
    double mean_w = sw / (double)n;
    cr_assert(fabs(mean_w - fol_vmf_mean_cos(kappa)) <= 5.0 * se + 1e-14,
              "sampler %d kappa %g: mean cos %.12g vs %.12g (se %.3g)", sampler, kappa, mean_w,
              fol_vmf_mean_cos(kappa), se);
    cr_assert(fabs(mt - fol_vmf_mean_t(kappa)) <= 5.0 * se + 1e-300,
              "sampler %d kappa %g: mean 1-cos %.12g vs %.12g", sampler, kappa, mt, fol_vmf_mean_t(kappa));
    double pt = ks_pvalue(t, n, cdf_t, &kappa);
    cr_assert_gt(pt, 1e-3, "sampler %d kappa %g: KS p(cos) = %g", sampler, kappa, pt);
    double pp = ks_pvalue(phi, n, cdf_unif_pi, NULL);
    cr_assert_gt(pp, 1e-3, "sampler %d kappa %g: KS p(azimuth) = %g", sampler, kappa, pp);
    free(t);
    free(phi);
}

Test(rng, vmf_wood_exact_e1)
{
    const double mu[3] = {1, 0, 0};
    for (size_t k = 0; k < NKAPPA; k++)
        check_vmf(mu, FOL_VMF_WOOD, kappas[k], 20000, 11 + k);
}

Test(rng, vmf_inverse_exact_e1)
{
    const double mu[3] = {1, 0, 0};
    for (size_t k = 0; k < NKAPPA; k++)
        check_vmf(mu, FOL_VMF_INVERSE, kappas[k], 20000, 31 + k);
}

Test(rng, vmf_arbitrary_mu)
{
    const double mus[4][3] = {{0.3, -0.5, 0.8}, {0, 0, -1}, {0, 0, 1}, {-2, 1e-12, -1e-9}};
    for (int m = 0; m < 4; m++)
        for (int s = 0; s < 2; s++)
            for (size_t k = 2; k < NKAPPA; k += 2)
                check_vmf(mus[m], s, kappas[k], 8000, 100 + 10 * m + s + k);
}

Test(rng, vmf_frame_orthonormal)
{
    fol_rng r;
    fol_rng_init(&r, 5, 0, 0, 0, NULL);
    for (int i = 0; i < 2000; i++) {
        double v[3] = {fol_rng_normal(&r), fol_rng_normal(&r), fol_rng_normal(&r)};
        if (i < 6) { /* the axes themselves, both signs */
            memset(v, 0, sizeof v);
            v[i % 3] = (i < 3) ? 1.0 : -1.0;
        }
        double mu[3], e1[3], e2[3], c[3];
        cr_assert_eq(fol_vmf_normalize_mu(v, mu, NULL), FOL_OK);
        fol_vmf_frame(mu, e1, e2);
        cross(e1, e2, c);
        double d11 = 0, d22 = 0, d12 = 0, d1m = 0, d2m = 0, dc = 0;
        for (int k = 0; k < 3; k++) {
            d11 += e1[k] * e1[k]; d22 += e2[k] * e2[k]; d12 += e1[k] * e2[k];
            d1m += e1[k] * mu[k]; d2m += e2[k] * mu[k]; dc += c[k] * mu[k];
        }
        cr_assert(fabs(d11 - 1) < 1e-14 && fabs(d22 - 1) < 1e-14 && fabs(d12) < 1e-14);
        cr_assert(fabs(d1m) < 1e-14 && fabs(d2m) < 1e-14 && fabs(dc - 1) < 1e-14);
    }
    double zero[3] = {0, 0, 0}, nan3[3] = {NAN, 0, 0}, mu[3];
    fol_error e;
    cr_assert_eq(fol_vmf_normalize_mu(zero, mu, &e), FOL_EINPUT);
    cr_assert_eq(fol_vmf_normalize_mu(nan3, mu, &e), FOL_EINPUT);
}

Test(rng, vmf_extreme_kappa_finite)
{
    const double ks[] = {0.0, 5e-324, 1e-300, 1e-100, 1e-20, 1e-3, 0.1, 1.0, 50.0, 400.0, 1e6, 1e12, 1e100, 1e300};
    const double mu[3] = {0.0, 0.6, 0.8};
    for (size_t k = 0; k < sizeof ks / sizeof ks[0]; k++) {
        cr_assert(isfinite(fol_vmf_mean_cos(ks[k])) && isfinite(fol_vmf_mean_t(ks[k])));
        cr_assert(fol_vmf_mean_t(ks[k]) >= 0.0);
        for (int s = 0; s < 2; s++) {
            fol_rng r;
            fol_rng_init(&r, 77, 0, 0, 0, NULL);
            for (int i = 0; i < 2000; i++) {
                double x[3];
                fol_vmf_sample(&r, mu, ks[k], s, x);
                cr_assert(isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]), "kappa %g", ks[k]);
                cr_assert(fabs(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] - 1.0) < 1e-13);
            }
        }
        for (double t = 0.0; t <= 2.0; t += 0.125) {
            double f = fol_vmf_cdf_t(ks[k], t);
            cr_assert(isfinite(f) && f >= 0.0 && f <= 1.0);
        }
    }
}

Test(rng, vmf_mean_formula)
{
    /* Against a long-double evaluation of coth k - 1/k where that is accurate. */
    for (double k = 0.02; k < 40.0; k *= 1.1) {
        long double kl = k;
        long double ref = coshl(kl) / sinhl(kl) - 1.0L / kl;
        cr_assert(fabsl(fol_vmf_mean_cos(k) - ref) <= 1e-13L * ref, "kappa %g", k);
        cr_assert(fabsl(fol_vmf_mean_t(k) - (1.0L - ref)) <= 1e-13L * (1.0L - ref) + 1e-16L, "kappa %g", k);
    }
    cr_assert(fabs(fol_vmf_mean_cos(1e-9) - 1e-9 / 3.0) < 1e-24);
    cr_assert_eq(fol_vmf_mean_cos(0.0), 0.0);
    cr_assert(fabs(fol_vmf_mean_t(1e8) - 1e-8) < 1e-22);
    cr_assert(fabs(fol_vmf_mean_cos(1e8) - (1.0 - 1e-8)) < 1e-16);
}

/* ---- Fig. 4 statistics ---- */

Test(rng, plane_angle_brute_force)
{
    /* Angle of the trace n_c x x with the cut's first axis, via acos. */
    const double nc[3][3] = {{0, 1, 0}, {0, 0, 1}, {1, 0, 0}};
    const int first[3] = {0, 0, 1};
    fol_rng r;
    fol_rng_init(&r, 3, 0, 0, 0, NULL);
    for (int i = 0; i < 5000; i++) {
        double x[3] = {fol_rng_normal(&r), fol_rng_normal(&r), fol_rng_normal(&r)};
        for (int c = 0; c < 3; c++) {
            double d[3];
            cross(nc[c], x, d);
            double n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            double ref = acos(fmin(1.0, fabs(d[first[c]]) / n)) * 180.0 / M_PI;
            cr_assert(fabs(fol_plane_angle(x, c) - ref) < 1e-6, "cut %d: %g vs %g", c, fol_plane_angle(x, c), ref);
        }
    }
    const double e1[3] = {1, 0, 0}, e2[3] = {0, 1, 0}, e3[3] = {0, 0, 1};
    cr_assert_eq(fol_plane_angle(e1, FOL_CUT_SAGITTAL), 90.0); /* plane normal to A-P: vertical */
    cr_assert_eq(fol_plane_angle(e3, FOL_CUT_SAGITTAL), 0.0);
    cr_assert_eq(fol_plane_angle(e1, FOL_CUT_TRANSVERSE), 90.0);
    cr_assert_eq(fol_plane_angle(e2, FOL_CUT_CORONAL), 90.0);
    cr_assert_eq(fol_plane_angle(e1, FOL_CUT_CORONAL), -1.0);   /* no trace */
}

/* P(horizontal) in the sagittal cut for mu = e1, by quadrature over w = x1:
 * x3 = s sin(phi), angle < 30 deg iff |sin phi| > c = |w| / (s tan 30). */
static double p_class_quadrature(double kappa, double lo_deg, double hi_deg)
{
    const int n = 400000;
    double p = 0.0;
    for (int i = 0; i < n; i++) {
        double w = -1.0 + (i + 0.5) * (2.0 / n);
        double s = sqrt(1.0 - w * w);
        double f = kappa * exp(kappa * (w - 1.0)) / (1.0 - exp(-2.0 * kappa)); /* density of w */
        double frac_below[2];
        double lims[2] = {lo_deg, hi_deg};
        for (int j = 0; j < 2; j++) {
            /* fraction of phi with angle < lim: |sin phi| > |w| / (s tan lim) */
            double tl = tan(lims[j] * M_PI / 180.0);
            if (lims[j] <= 0.0) { frac_below[j] = 0.0; continue; }
            if (lims[j] >= 90.0) { frac_below[j] = 1.0; continue; }
            double c = fabs(w) / (s * tl);
            frac_below[j] = c < 1.0 ? 1.0 - (2.0 / M_PI) * asin(c) : 0.0;
        }
        p += f * (frac_below[1] - frac_below[0]) * (2.0 / n);
    }
    return p;
}

Test(rng, plane_stats_match_quadrature_kappa2)
{
    const double mu[3] = {1, 0, 0};
    for (int s = 0; s < 2; s++) {
        fol_rng r;
        fol_rng_init(&r, 2019, 0, 0, FOL_STREAM_DIRECTIONS, NULL);
        fol_plane_stats *st = malloc(sizeof *st);
        cr_assert_eq(fol_plane_stats_sample(&r, mu, 2.0, s, 100000, 18, NULL, st, NULL), FOL_OK);
        const double lim[4] = {0, 30, 60, 90};
        for (int k = 0; k < 3; k++) {
            double p = p_class_quadrature(2.0, lim[k], lim[k + 1]);
            for (int c = 0; c < 2; c++) /* sagittal and transverse agree by symmetry */
                cr_assert(fabs(st->fractions[c][k] - p) < 5.0 * st->stderr_[c][k] + 1e-4,
                          "sampler %d cut %d class %d: %g vs %g", s, c, k, st->fractions[c][k], p);
            cr_assert(fabs(st->fractions[FOL_CUT_CORONAL][k] - 1.0 / 3.0) < 5.0 * st->stderr_[2][k]);
        }
        for (int c = 0; c < 3; c++) {
            size_t tot = 0, h = 0;
            for (int b = 0; b < 18; b++) tot += st->hist[c][b];
            for (int b = 0; b < 6; b++) h += st->hist[c][b];
            cr_assert_eq(tot + st->degenerate[c], 100000);
            cr_assert(fabs((double)h / (double)tot - st->fractions[c][0]) < 1e-12);
            cr_assert(fabs(st->fractions[c][0] + st->fractions[c][1] + st->fractions[c][2] - 1.0) < 1e-12);
        }
        /* kappa = 2: planes more often vertical than horizontal in the sagittal cut. */
        cr_assert_gt(st->fractions[0][2], st->fractions[0][0]);
        free(st);
    }
}

Test(rng, plane_stats_limits)
{
    const double mu[3] = {1, 0, 0};
    fol_plane_stats *st = malloc(sizeof *st);
    fol_rng r;
    fol_rng_init(&r, 1, 0, 0, 0, NULL);
    /* Uniform sphere: the projection's angle is uniform, so each class holds 1/3. */
    cr_assert_eq(fol_plane_stats_sample(&r, mu, 0.0, FOL_VMF_WOOD, 60000, 9, NULL, st, NULL), FOL_OK);
    for (int c = 0; c < 3; c++)
        for (int k = 0; k < 3; k++)
            cr_assert(fabs(st->fractions[c][k] - 1.0 / 3.0) < 5.0 * st->stderr_[c][k]);
    /* Concentrated on X1: vertical in sagittal and transverse, uniform in coronal. */
    cr_assert_eq(fol_plane_stats_sample(&r, mu, 1e8, FOL_VMF_INVERSE, 30000, 9, NULL, st, NULL), FOL_OK);
    cr_assert_gt(st->fractions[FOL_CUT_SAGITTAL][2], 0.9999);
    cr_assert_gt(st->fractions[FOL_CUT_TRANSVERSE][2], 0.9999);
    for (int k = 0; k < 3; k++)
        cr_assert(fabs(st->fractions[FOL_CUT_CORONAL][k] - 1.0 / 3.0) < 5.0 * st->stderr_[2][k]);
    fol_error e;
    cr_assert_eq(fol_plane_stats_sample(&r, mu, -1.0, 0, 10, 9, NULL, st, &e), FOL_EINPUT);
    cr_assert_eq(fol_plane_stats_sample(&r, mu, INFINITY, 0, 10, 9, NULL, st, &e), FOL_EINPUT);
    cr_assert_eq(fol_plane_stats_sample(&r, mu, 1.0, 0, 10, 0, NULL, st, &e), FOL_EINPUT);
    cr_assert_eq(fol_plane_stats_sample(&r, mu, 1.0, 0, 0, 9, NULL, st, &e), FOL_EINPUT);
    cr_assert_eq(fol_plane_stats_sample(&r, mu, 1.0, 7, 10, 9, NULL, st, &e), FOL_EINPUT);
    free(st);
}

/* ---- the folia vmf command ---- */

static int run_cli(const char *args, char *out, size_t cap)
{
    const char *exe = getenv("FOLIA_EXE");
    cr_assert_not_null(exe, "FOLIA_EXE not set (run through meson test)");
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "'%s' vmf %s 2>/dev/null", exe, args);
    FILE *f = popen(cmd, "r");
    cr_assert_not_null(f);
    size_t n = fread(out, 1, cap - 1, f);
    out[n] = '\0';
    int st = pclose(f);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* The three numbers after `"<cut>": {"<key>": [` in the JSON output. */
static void json_triple(const char *js, const char *cut, const char *key, double v[3])
{
    char pat[64];
    snprintf(pat, sizeof pat, "\"%s\": {", cut);
    const char *p = strstr(js, pat);
    cr_assert_not_null(p, "no cut %s", cut);
    snprintf(pat, sizeof pat, "\"%s\": [", key);
    p = strstr(p, pat);
    cr_assert_not_null(p, "no %s in %s", key, cut);
    cr_assert_eq(sscanf(p + strlen(pat), "%lf, %lf, %lf", &v[0], &v[1], &v[2]), 3);
}

Test(rng, cli_vmf_json_and_errors)
{
    static char out[1 << 16];
    cr_assert_eq(run_cli("--kappa 0 --samples 30000 --seed 3 --sampler inverse --json", out, sizeof out), 0);
    const char *cuts[3] = {"sagittal", "transverse", "coronal"};
    for (int c = 0; c < 3; c++) {
        double fr[3], se[3];
        json_triple(out, cuts[c], "fractions", fr);
        json_triple(out, cuts[c], "stderr", se);
        for (int k = 0; k < 3; k++)
            cr_assert(fabs(fr[k] - 1.0 / 3.0) < 5.0 * se[k] && se[k] > 0.0, "%s %d: %g", cuts[c], k, fr[k]);
    }
    /* Same as the library with the documented stream. */
    fol_rng r;
    fol_rng_init(&r, 3, 0, 0, FOL_STREAM_PLANES, NULL);
    fol_plane_stats *st = malloc(sizeof *st);
    const double mu[3] = {1, 0, 0};
    fol_params d; /* folia vmf's defaults are the scene table's: bins from [planes] */
    fol_params_defaults(&d);
    fol_plane_stats_sample(&r, mu, 0.0, FOL_VMF_INVERSE, 30000, d.planes.bins, NULL, st, NULL);
    double fr[3];
    json_triple(out, "sagittal", "fractions", fr);
    cr_assert(fabs(fr[2] - st->fractions[0][2]) < 1e-15);
    free(st);
    cr_assert_eq(run_cli("--kappa 2 --samples 1000", out, sizeof out), 0);
    cr_assert_not_null(strstr(out, "sagittal"));
    cr_assert_eq(run_cli("--kappa -1 --samples 10", out, sizeof out), 2);
    cr_assert_eq(run_cli("--kappa nan --samples 10", out, sizeof out), 2);
    cr_assert_eq(run_cli("--kappa 1 --samples 0", out, sizeof out), 2);
    /* the ranges and defaults of the scene parameters the options stand for */
    cr_assert_eq(run_cli("--samples 1e5 --kappa 1e8", out, sizeof out), 0, "a scene takes 1e5 and 1e8");
    cr_assert_eq(run_cli("--kappa 1.1e8 --samples 10", out, sizeof out), 2);
    cr_assert_eq(run_cli("--kappa 1,2 --samples 10", out, sizeof out), 2);
    cr_assert_eq(run_cli("--kappa 1 --samples 10 --bins 361", out, sizeof out), 2);
    cr_assert_eq(run_cli("--samples 10 --json", out, sizeof out), 0);
    cr_assert(strstr(out, "\"kappa\": 2,") && strstr(out, "\"bins\": 90,"), "defaults: %s", out);
    cr_assert_eq(run_cli("--kappa 1 --samples 10 --sampler foo", out, sizeof out), 2);
    cr_assert_eq(run_cli("--kappa 1 --samples 10 --bogus", out, sizeof out), 2);
    cr_assert_eq(run_cli("--kappa 1 --samples 10 extra", out, sizeof out), 2);
    cr_assert_eq(run_cli("--help", out, sizeof out), 0);
}
