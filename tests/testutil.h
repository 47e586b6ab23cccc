/* Helpers several suites share, header-only (each test is its own executable): a tiny
 * deterministic generator for synthetic data that needs no RNG module, and the
 * one-sample Kolmogorov-Smirnov test. */
#ifndef FOLIA_TESTUTIL_H
#define FOLIA_TESTUTIL_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include "bench/blob.h"

/* splitmix64 (bench/blob.h's): uniform in [0, 1). */
static inline double urand(uint64_t *s) { return blob_uniform(s); }

static inline int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Kolmogorov distribution tail Q(lambda) = 2 sum (-1)^{k-1} e^{-2 k^2 lambda^2}. */
static inline double ks_q(double lambda)
{
    if (lambda < 0.2)
        return 1.0;
    double s = 0.0;
    for (int k = 1; k <= 100; k++)
        s += ((k & 1) ? 2.0 : -2.0) * exp(-2.0 * k * k * lambda * lambda);
    return s < 0.0 ? 0.0 : (s > 1.0 ? 1.0 : s);
}

/* p-value of the one-sample KS test of data (sorted in place) against cdf. */
static inline double ks_pvalue(double *v, size_t n, double (*cdf)(double, const void *), const void *ctx)
{
    qsort(v, n, sizeof *v, cmp_double);
    double d = 0.0;
    for (size_t i = 0; i < n; i++) {
        double f = cdf(v[i], ctx);
        double lo = f - (double)i / (double)n, hi = (double)(i + 1) / (double)n - f;
        if (lo > d) d = lo;
        if (hi > d) d = hi;
    }
    double sn = sqrt((double)n);
    return ks_q((sn + 0.12 + 0.11 / sn) * d);
}

#endif
