/* Tests of the spline module: partition of unity, derivatives against finite
 * differences, reproduction of linear functions (Greville abscissae), the C0 knot, the
 * periodic wrap, Gauss-Legendre exactness and bad input. */
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "tissue/spline.h"

static double eval_sum(const fol_spline *s, double x, const double *coef, int deriv)
{
    double N[FOL_SPLINE_MAX_P + 1], dN[FOL_SPLINE_MAX_P + 1], v = 0.0;
    int e = fol_spline_find_el(s, x);
    if (s->periodic) { /* find_el wraps; eval takes x inside the element */
        double period = s->U[s->n_knots - s->p - 1] - s->U[s->p];
        x -= period * floor((x - s->U[s->p]) / period);
    }
    fol_spline_eval(s, e, x, N, dN);
    for (int a = 0; a <= s->p; a++)
        v += (deriv ? dN[a] : N[a]) * coef[(s->first[e] + a) % s->n_basis];
    return v;
}

Test(spline, open_partition_derivative_linear)
{
    const double x[] = {-3.0, -1.0, 0.0, 0.5, 1.0};
    const int mult[] = {1, 1, 2, 1, 1};
    for (int p = 2; p <= 3; p++) {
        fol_spline s;
        fol_error e;
        cr_assert_eq(fol_spline_open(&s, p, x, mult, 5, &e), FOL_OK, "%s", e.msg);
        cr_assert_eq(s.n_el, 4);
        cr_assert_eq(s.n_basis, p + 5, "p = %d: %d basis functions", p, s.n_basis); /* 2(p+1) + 4 knots */
        double ones[16], grev[16];
        for (int i = 0; i < s.n_basis; i++) {
            ones[i] = 1.0;
            grev[i] = 0.0; /* Greville abscissa: mean of p knots reproduces f(x) = x */
            for (int k = 1; k <= p; k++)
                grev[i] += s.U[i + k] / p;
        }
        for (double t = -3.0; t <= 1.0; t += 0.037) {
            cr_assert_float_eq(eval_sum(&s, t, ones, 0), 1.0, 1e-13, "p = %d x = %g", p, t);
            cr_assert_float_eq(eval_sum(&s, t, grev, 0), t, 1e-13, "p = %d x = %g", p, t);
            cr_assert_float_eq(eval_sum(&s, t, grev, 1), 1.0, 1e-12, "p = %d x = %g", p, t);
            /* derivative of each basis function against a central difference */
            int el = fol_spline_find_el(&s, t);
            double lo = fol_spline_el_lo(&s, el), hi = fol_spline_el_hi(&s, el), hh = 1e-6;
            if (t - hh < lo || t + hh > hi)
                continue;
            double N[4], dN[4], Np[4], Nm[4];
            fol_spline_eval(&s, el, t, N, dN);
            fol_spline_eval(&s, el, t + hh, Np, NULL);
            fol_spline_eval(&s, el, t - hh, Nm, NULL);
            for (int a = 0; a <= p; a++)
                cr_assert_float_eq(dN[a], (Np[a] - Nm[a]) / (2 * hh), 1e-6, "p = %d a = %d x = %g", p, a, t);
        }
        fol_spline_free(&s);
    }
}

Test(spline, c0_knot_is_interpolatory_and_kinks)
{
    /* multiplicity p at x = 0: one basis function is 1 there, all others 0, and a
     * coefficient vector can have different slopes on either side */
    const double x[] = {-1.0, 0.0, 1.0};
    const int mult[] = {1, 2, 1};
    fol_spline s;
    fol_error e;
    cr_assert_eq(fol_spline_open(&s, 2, x, mult, 3, &e), FOL_OK, "%s", e.msg);
    double N[3];
    fol_spline_eval(&s, 1, 0.0, N, NULL);
    cr_assert_float_eq(N[0], 1.0, 1e-15);
    cr_assert_float_eq(N[1] + N[2], 0.0, 1e-15);
    double c[5] = {0.0, 0.0, 0.0, 1.0, 2.0}; /* 0 on the left, rising on the right */
    cr_assert_float_eq(eval_sum(&s, -1e-9, c, 1), 0.0, 1e-9);
    cr_assert_gt(eval_sum(&s, 1e-9, c, 1), 1.0);
    fol_spline_free(&s);
}

Test(spline, periodic_wraps_and_reproduces_a_constant)
{
    fol_spline s;
    fol_error e;
    cr_assert_eq(fol_spline_periodic(&s, 2, 2.0 * M_PI, 12, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(s.n_basis, 12);
    double c[12];
    for (int i = 0; i < 12; i++)
        c[i] = cos(2.0 * M_PI * i / 12.0);
    for (double t = 0.0; t < 2.0 * M_PI; t += 0.05) {
        double ones[12] = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
        cr_assert_float_eq(eval_sum(&s, t, ones, 0), 1.0, 1e-13);
        /* the periodic spline of a sampled cosine is periodic: same value a period on */
        cr_assert_float_eq(eval_sum(&s, t, c, 0), eval_sum(&s, t + 2.0 * M_PI, c, 0), 1e-12);
    }
    fol_spline_free(&s);
}

Test(spline, gauss_legendre_exact_to_degree_2n_minus_1)
{
    for (int n = 1; n <= 8; n++) {
        double x[8], w[8];
        cr_assert_eq(fol_gauss_legendre(n, x, w), FOL_OK);
        for (int k = 0; k <= 2 * n - 1; k++) {
            double q = 0.0;
            for (int i = 0; i < n; i++)
                q += w[i] * pow(x[i], k);
            cr_assert_float_eq(q, 1.0 / (k + 1), 1e-14, "n = %d, x^%d", n, k);
        }
    }
    double x[9], w[9];
    cr_assert_neq(fol_gauss_legendre(9, x, w), FOL_OK);
}

Test(spline, bad_input_is_rejected)
{
    fol_spline s;
    fol_error e;
    const double x[] = {0.0, 1.0, 1.0};
    cr_assert_eq(fol_spline_open(&s, 2, x, NULL, 3, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "increase"), "%s", e.msg);
    cr_assert_eq(fol_spline_periodic(&s, 2, 1.0, 2, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "at least 3"), "%s", e.msg);
    const double y[] = {0.0, 0.5, 1.0};
    const int m[] = {1, 3, 1};
    cr_assert_eq(fol_spline_open(&s, 2, y, m, 3, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "multiplicity"), "%s", e.msg);
}
