/* folia: one-dimensional B-spline spaces (see src/tissue/spline.h). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "tissue/spline.h"

void fol_spline_free(fol_spline *s)
{
    if (!s)
        return;
    free(s->U);
    free(s->span);
    free(s->first);
    memset(s, 0, sizeof *s);
}

/* span and first of the non-empty spans of s->U */
static int index_elements(fol_spline *s, fol_error *err)
{
    int lo = s->p, hi = s->n_knots - s->p - 1; /* spans inside the valid range */
    s->span = malloc((size_t)(hi - lo) * sizeof *s->span);
    s->first = malloc((size_t)(hi - lo) * sizeof *s->first);
    if (!s->span || !s->first) {
        fol_spline_free(s);
        return fol_error_set(err, FOL_ENOMEM, "spline: out of memory");
    }
    s->n_el = 0;
    for (int i = lo; i < hi; i++)
        if (s->U[i] < s->U[i + 1]) {
            s->span[s->n_el] = i;
            s->first[s->n_el] = i - s->p;
            s->n_el++;
        }
    return FOL_OK;
}

int fol_spline_periodic(fol_spline *s, int p, double length, int n_el, fol_error *err)
{
    memset(s, 0, sizeof *s);
    if (p < 1 || p > FOL_SPLINE_MAX_P)
        return fol_error_set(err, FOL_EINPUT, "spline: degree %d outside [1, %d]", p, FOL_SPLINE_MAX_P);
    if (n_el < p + 1)
        return fol_error_set(err, FOL_EINPUT, "spline: a periodic space of degree %d needs at least %d elements, got %d",
                             p, p + 1, n_el);
    if (!(length > 0) || !isfinite(length))
        return fol_error_set(err, FOL_EINPUT, "spline: period %g is not positive", length);
    s->p = p;
    s->periodic = 1;
    s->n_knots = n_el + 2 * p + 1;
    s->U = malloc((size_t)s->n_knots * sizeof *s->U);
    if (!s->U)
        return fol_error_set(err, FOL_ENOMEM, "spline: out of memory");
    for (int i = 0; i < s->n_knots; i++)
        s->U[i] = length * (double)(i - p) / n_el;
    s->n_basis = n_el;
    return index_elements(s, err);
}

int fol_spline_open(fol_spline *s, int p, const double *x, const int *mult, int n_x, fol_error *err)
{
    memset(s, 0, sizeof *s);
    if (p < 1 || p > FOL_SPLINE_MAX_P)
        return fol_error_set(err, FOL_EINPUT, "spline: degree %d outside [1, %d]", p, FOL_SPLINE_MAX_P);
    if (n_x < 2)
        return fol_error_set(err, FOL_EINPUT, "spline: an open space needs at least 2 breakpoints, got %d", n_x);
    int n = 2 * (p + 1);
    for (int i = 1; i < n_x; i++) {
        if (!(x[i] > x[i - 1]) || !isfinite(x[i]))
            return fol_error_set(err, FOL_EINPUT, "spline: breakpoints must increase (x[%d] = %g, x[%d] = %g)",
                                 i - 1, x[i - 1], i, x[i]);
        if (i < n_x - 1) {
            int m = mult ? mult[i] : 1;
            if (m < 1 || m > p)
                return fol_error_set(err, FOL_EINPUT, "spline: multiplicity %d of breakpoint %d outside [1, %d]",
                                     m, i, p);
            n += m;
        }
    }
    s->p = p;
    s->n_knots = n;
    s->U = malloc((size_t)n * sizeof *s->U);
    if (!s->U)
        return fol_error_set(err, FOL_ENOMEM, "spline: out of memory");
    int k = 0;
    for (int i = 0; i < n_x; i++) {
        int m = (i == 0 || i == n_x - 1) ? p + 1 : (mult ? mult[i] : 1);
        for (int j = 0; j < m; j++)
            s->U[k++] = x[i];
    }
    s->n_basis = n - p - 1;
    return index_elements(s, err);
}

double fol_spline_el_lo(const fol_spline *s, int e) { return s->U[s->span[e]]; }
double fol_spline_el_hi(const fol_spline *s, int e) { return s->U[s->span[e] + 1]; }

/* Basis functions and first derivatives on span i (Piegl & Tiller, The NURBS Book,
 * algorithms A2.2 and A2.3 for one derivative). */
void fol_spline_eval(const fol_spline *s, int e, double x, double *N, double *dN)
{
    const int p = s->p, i = s->span[e];
    const double *U = s->U;
    double left[FOL_SPLINE_MAX_P + 1], right[FOL_SPLINE_MAX_P + 1];
    double ndu[FOL_SPLINE_MAX_P + 1][FOL_SPLINE_MAX_P + 1]; /* ndu[j][r]: basis; ndu[r][j] (r > j): knot differences */
    ndu[0][0] = 1.0;
    for (int j = 1; j <= p; j++) {
        left[j] = x - U[i + 1 - j];
        right[j] = U[i + j] - x;
        double saved = 0.0;
        for (int r = 0; r < j; r++) {
            ndu[j][r] = right[r + 1] + left[j - r];
            double t = ndu[r][j - 1] / ndu[j][r];
            ndu[r][j] = saved + right[r + 1] * t;
            saved = left[j - r] * t;
        }
        ndu[j][j] = saved;
    }
    for (int r = 0; r <= p; r++)
        N[r] = ndu[r][p];
    if (!dN)
        return;
    /* N'_{i-p+r,p} = p (N_{i-p+r,p-1} / (u_{i+r} - u_{i-p+r}) - N_{i-p+r+1,p-1} / (u_{i+r+1} - u_{i-p+r+1})) */
    for (int r = 0; r <= p; r++) {
        double d = 0.0;
        if (r >= 1)
            d += ndu[r - 1][p - 1] / ndu[p][r - 1];
        if (r <= p - 1)
            d -= ndu[r][p - 1] / ndu[p][r];
        dN[r] = p * d;
    }
}

int fol_spline_find_el(const fol_spline *s, double x)
{
    double a = s->U[s->p], b = s->U[s->n_knots - s->p - 1];
    if (s->periodic) {
        x = fmod(x - a, b - a);
        if (x < 0)
            x += b - a;
        x += a;
    }
    int lo = 0, hi = s->n_el - 1;
    while (lo < hi) {
        int mid = (lo + hi + 1) / 2;
        if (fol_spline_el_lo(s, mid) <= x)
            lo = mid;
        else
            hi = mid - 1;
    }
    return lo;
}

int fol_gauss_legendre(int n, double *x, double *w)
{
    if (n < 1 || n > 8)
        return FOL_EINPUT;
    /* Newton on the Legendre polynomial from the Chebyshev-like first guess */
    for (int i = 0; i < n; i++) {
        double z = cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 1.0;
        for (int it = 0; it < 100; it++) {
            double p0 = 1.0, p1 = 0.0;
            for (int k = 1; k <= n; k++) {
                double p2 = p1;
                p1 = p0;
                p0 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p2) / k;
            }
            dp = n * (z * p0 - p1) / (z * z - 1.0);
            double dz = p0 / dp;
            z -= dz;
            if (fabs(dz) < 1e-16)
                break;
        }
        x[n - 1 - i] = 0.5 * (1.0 + z) ;
        w[n - 1 - i] = 1.0 / ((1.0 - z * z) * dp * dp); /* 2/((1-z^2)p'^2), halved for [0, 1] */
    }
    if (n == 1) {
        x[0] = 0.5;
        w[0] = 1.0;
    }
    return FOL_OK;
}
