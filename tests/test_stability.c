/* Tests of the stability module: known limits (Biot, stiff film), symmetry, bad
 * input, and two independently derived determinants (plane-strain stream function,
 * and the raw 3-D 9x9 system of eqns 37-39 with the paper's exponentials). */
#include <criterion/criterion.h>
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_min.h>
#include <gsl/gsl_poly.h>
#include <gsl/gsl_roots.h>

#include "folia/stability.h"

static fol_stab_params defaults(double mu_ratio)
{
    fol_stab_params p;
    fol_stab_defaults(&p);
    p.mu_ratio = mu_ratio;
    return p;
}

static double rel(double a, double b) { return fabs(a - b) / fabs(b); }

/* Biot's surface instability of an incompressible neo-Hookean half-space: the stretch
 * ratio xi = lambda_wave / lambda_normal at onset is the real root of
 * xi^3 + xi^2 + 3 xi - 1 = 0 (Biot 1963).  Plane strain: xi = lambda^2; equi-biaxial:
 * xi = lambda^3. */
static double biot_xi(void)
{
    double x0, x1, x2;
    int n = gsl_poly_solve_cubic(1.0, 3.0, -1.0, &x0, &x1, &x2);
    cr_assert_eq(n, 1);
    return x0;
}

Test(stability, biot_plane_strain_half_space)
{
    fol_stab_params p = defaults(1.0);
    fol_onset o;
    fol_error e;
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_ETA, 1.0, 0, &o, &e), FOL_OK, "%s", e.msg);
    cr_assert_lt(fabs(o.lambda - 0.543689), 1e-6, "lambda_c = %.9f", o.lambda);
    cr_assert_lt(fabs(o.lambda - sqrt(biot_xi())), 1e-8, "lambda_c = %.12f", o.lambda);
    cr_assert_eq(o.eta, 1.0);
    cr_assert_eq(o.mode, FOL_MODE_UNIAXIAL_X1);
    cr_assert_eq(o.rho_h, 0.0);
    /* independent of kh: every wave number buckles at the same stretch */
    const double khs[] = {1e-4, 1e-2, 0.3, 1.0, 7.0, 100.0, 1e3};
    for (size_t i = 0; i < sizeof khs / sizeof khs[0]; i++) {
        fol_onset c;
        cr_assert_eq(fol_stability_critical(&p, FOL_PATH_ETA, 1.0, khs[i], 0.0, &c, &e), FOL_OK,
                     "%s", e.msg);
        cr_assert_lt(fabs(c.lambda - 0.543689), 1e-6, "kh = %g: lambda_c = %.9f", khs[i], c.lambda);
    }
}

Test(stability, biot_equibiaxial_half_space)
{
    fol_stab_params p = defaults(1.0);
    fol_onset o;
    fol_error e;
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, 1.0, 0, &o, &e), FOL_OK, "%s", e.msg);
    cr_assert_lt(fabs(o.lambda - 0.666142), 1e-6, "lambda_c = %.9f", o.lambda);
    cr_assert_lt(fabs(o.lambda - cbrt(biot_xi())), 1e-8);
    cr_assert_eq(o.lambda, o.eta);
    cr_assert(o.tie, "equi-biaxial onset must report a tie");
    cr_assert_eq(o.mode, FOL_MODE_CHECKERBOARD);
    cr_assert_eq(o.kh, o.rho_h);
    /* any wave direction: oblique wave vectors also buckle at Biot's stretch */
    fol_onset c;
    cr_assert_eq(fol_stability_critical(&p, FOL_PATH_RATIO, 1.0, 0.7, 2.9, &c, &e), FOL_OK);
    cr_assert_lt(fabs(c.lambda - 0.666142), 1e-6);
}

Test(stability, stiff_film_limit_from_below)
{
    const double mr[2] = {1e3, 1e4}, tol[2] = {0.01, 0.003};
    for (int i = 0; i < 2; i++) {
        fol_stab_params p = defaults(mr[i]);
        fol_onset o;
        fol_error e;
        cr_assert_eq(fol_stability_onset(&p, FOL_PATH_ETA, 1.0, 0, &o, &e), FOL_OK, "%s", e.msg);
        double eps_a = 0.25 * pow(3.0 / mr[i], 2.0 / 3.0), kh_a = cbrt(3.0 / mr[i]);
        cr_assert_lt(o.eps_xx, eps_a, "mu_ratio %g: eps_c %.6g not below %.6g", mr[i], o.eps_xx, eps_a);
        cr_assert_lt(rel(o.eps_xx, eps_a), tol[i], "mu_ratio %g: eps_c %.6g vs %.6g", mr[i], o.eps_xx,
                     eps_a);
        cr_assert_lt(rel(o.kh, kh_a), 2.0 * tol[i], "mu_ratio %g: kh %.6g vs %.6g", mr[i], o.kh, kh_a);
        cr_assert_eq(o.mode, FOL_MODE_UNIAXIAL_X1);
    }
}

Test(stability, swapping_lambda_and_eta_swaps_mode_and_wave_vector)
{
    fol_stab_params p = defaults(10.0);
    fol_error e;
    const double c[] = {0.0, 0.4, 0.8};
    for (size_t i = 0; i < 3; i++) {
        fol_onset a, b;
        cr_assert_eq(fol_stability_onset_dir(&p, 1.0, c[i], 0, &a, &e), FOL_OK, "%s", e.msg);
        cr_assert_eq(fol_stability_onset_dir(&p, c[i], 1.0, 0, &b, &e), FOL_OK, "%s", e.msg);
        cr_assert_lt(rel(a.eps_xx, b.eps_yy), 1e-9);
        cr_assert_lt(fabs(a.eps_yy - b.eps_xx), 1e-9 * a.eps_xx);
        cr_assert_lt(rel(a.kh, b.rho_h), 1e-5);
        cr_assert_eq(a.rho_h, 0.0);
        cr_assert_eq(b.kh, 0.0);
        cr_assert_eq(a.mode, FOL_MODE_UNIAXIAL_X1);
        cr_assert_eq(b.mode, FOL_MODE_UNIAXIAL_X2);
        cr_assert(!a.tie && !b.tie);
    }
    /* the ratio path with c and 1/c */
    fol_onset a, b;
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, 0.5, 0, &a, &e), FOL_OK);
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, 2.0, 0, &b, &e), FOL_OK);
    cr_assert_lt(rel(a.eps_xx, b.eps_yy), 1e-9);
    cr_assert_lt(rel(a.eps_yy, b.eps_xx), 1e-9);
    /* and the determinant itself */
    double d1, d2;
    cr_assert_eq(fol_stability_det(0.9, 0.95, 0.3, 1.7, 10.0, &d1, &e), FOL_OK);
    cr_assert_eq(fol_stability_det(0.95, 0.9, 1.7, 0.3, 10.0, &d2, &e), FOL_OK);
    cr_assert_lt(fabs(d1 - d2), 1e-12 * fabs(d1));
}

Test(stability, determinant_finite_and_of_fixed_sign_unstrained)
{
    const double mr[] = {1.0, 10.0, 1e2, 1e3, 1e4};
    const double st[][2] = {{1.0, 1.0}, {1.0 - 1e-12, 1.0}, {0.999, 0.9995}, {0.9, 0.95}, {0.5, 0.7}, {0.3, 1.0}};
    double sign = 0.0;
    fol_error e;
    for (size_t m = 0; m < 5; m++)
        for (int i = 0; i <= 70; i++) {
            double kh = pow(10.0, -4.0 + i / 10.0);
            for (size_t s = 0; s < 6; s++)
                for (int dir = 0; dir < 3; dir++) {
                    double k = dir == 1 ? 0.0 : kh, r = dir == 0 ? 0.0 : kh * 0.6;
                    double d;
                    cr_assert_eq(fol_stability_det(st[s][0], st[s][1], k, r, mr[m], &d, &e), FOL_OK,
                                 "%s", e.msg);
                    cr_assert(isfinite(d) && fabs(d) < 1e6, "det %g at kh %g", d, kh);
                    if (s == 0) {
                        cr_assert_neq(d, 0.0);
                        if (sign == 0.0) sign = d > 0 ? 1.0 : -1.0;
                        cr_assert_gt(d * sign, 0.0, "unstrained det changes sign at kh %g", kh);
                    }
                }
        }
}

Test(stability, determinant_continuous_as_roots_merge)
{
    /* r1 -> r2 as the strain -> 0: the basis stays independent, so the determinant is
     * continuous and nonzero through the unstrained state */
    fol_error e;
    const double khs[] = {1e-4, 0.05, 1.0, 30.0, 1e3};
    for (size_t i = 0; i < 5; i++)
        for (int m = 0; m < 3; m++) {
            double mr = pow(100.0, m), d0, d1, d2;
            cr_assert_eq(fol_stability_det(1.0, 1.0, khs[i], 0.0, mr, &d0, &e), FOL_OK);
            cr_assert_eq(fol_stability_det(1.0 - 1e-9, 1.0, khs[i], 0.0, mr, &d1, &e), FOL_OK);
            cr_assert_eq(fol_stability_det(1.0 + 1e-9, 1.0 - 2e-9, khs[i] * 0.6, khs[i] * 0.8, mr, &d2, &e), FOL_OK);
            cr_assert_lt(fabs(d1 - d0), 1e-6 * fabs(d0), "kh %g: %g vs %g", khs[i], d1, d0);
            cr_assert_lt(fabs(d2 - d0), 1e-6 * fabs(d0));
        }
}

Test(stability, critical_strain_finite_and_continuous_in_kh)
{
    const double mr[] = {1.0, 10.0, 1e2, 1e3, 1e4};
    fol_error e;
    for (size_t m = 0; m < 5; m++) {
        fol_stab_params p = defaults(mr[m]);
        p.root_tol = 1e-9;
        double prev = 0.0;
        for (int i = 0; i <= 112; i++) {
            double kh = pow(10.0, -4.0 + i / 16.0);
            fol_onset c;
            cr_assert_eq(fol_stability_critical(&p, FOL_PATH_RATIO, 0.3, kh, 0.0, &c, &e), FOL_OK,
                         "mu %g kh %g: %s", mr[m], kh, e.msg);
            cr_assert(c.eps_xx > 0.0 && c.eps_xx < 0.5, "eps %g", c.eps_xx);
            /* |d ln eps / d ln kh| stays below 3 (it peaks near 2 where the film's
             * bending and surface modes hand over): no jumps */
            if (i > 0)
                cr_assert_lt(fabs(log(c.eps_xx / prev)), 3.0 * log(10.0) / 16.0,
                             "jump at mu %g kh %g: %g -> %g", mr[m], kh, prev, c.eps_xx);
            prev = c.eps_xx;
        }
        /* a thick film is a half-space: Biot's stretch ratio (1-t)^2 (1-0.3t) = xi */
        double xi = biot_xi(), lo = 0.0, hi = 0.9;
        for (int it = 0; it < 200; it++) {
            double mid = 0.5 * (lo + hi);
            if ((1 - mid) * (1 - mid) * (1 - 0.3 * mid) > xi) lo = mid; else hi = mid;
        }
        cr_assert_lt(rel(prev, lo), 1e-7, "mu %g: kh = 1e3 gives %.10g, Biot %.10g", mr[m], prev, lo);
    }
}

Test(stability, onset_continuous_and_decreasing_in_mu_ratio)
{
    fol_error e;
    double prev = 1.0;
    for (int i = 0; i <= 8; i++) {
        fol_stab_params p = defaults(pow(10.0, i / 2.0));
        fol_onset o;
        cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, 0.25, 0, &o, &e), FOL_OK, "%s", e.msg);
        cr_assert_lt(o.eps_xx, prev);
        cr_assert_gt(o.eps_xx, 0.7 * prev * pow(10.0, -1.0 / 3.0));
        prev = o.eps_xx;
    }
}

/* The onset is a true minimum over the wave vector: no wave vector, oblique or not,
 * buckles earlier. */
Test(stability, onset_is_minimum_over_wave_vectors)
{
    fol_stab_params p = defaults(30.0);
    fol_error e;
    fol_onset o;
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, 0.6, 0, &o, &e), FOL_OK);
    for (int i = 0; i < 9; i++)
        for (int j = 0; j < 7; j++) {
            double q = o.kh * pow(2.0, (i - 4) / 3.0), th = 1.57079632679489661923 * j / 6.0;
            fol_onset c;
            cr_assert_eq(fol_stability_critical(&p, FOL_PATH_RATIO, 0.6, q * cos(th), q * sin(th), &c, &e),
                         FOL_OK);
            cr_assert_geq(c.eps_xx, o.eps_xx * (1.0 - 1e-9));
        }
}

Test(stability, eta_path_fig8)
{
    fol_stab_params p = defaults(10.0);
    fol_error e;
    fol_onset o, s;
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_ETA, 0.95, 0, &o, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(o.eta, 0.95);
    cr_assert_lt(o.lambda, 0.95);
    cr_assert_eq(o.mode, FOL_MODE_UNIAXIAL_X1);
    /* the same point lies on the proportional path through it */
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, o.eps_yy / o.eps_xx, 0, &s, &e), FOL_OK);
    cr_assert_lt(rel(s.eps_xx, o.eps_xx), 1e-8);
    /* eta on the X2 branch: the first mode is along X2 */
    fol_onset x2;
    cr_assert_eq(fol_stability_onset_dir(&p, 0.0, 1.0, 0, &x2, &e), FOL_OK);
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_ETA, x2.eta + 0.002, 0, &o, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(o.mode, FOL_MODE_UNIAXIAL_X2);
    cr_assert_gt(o.lambda, o.eta);
}

Test(stability, bad_input)
{
    fol_stab_params p = defaults(10.0);
    fol_error e;
    fol_onset o;
    double d;
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_ETA, 1.1, 0, &o, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "eta") != NULL);
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_ETA, 0.0, 0, &o, &e), FOL_EINPUT);
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_ETA, NAN, 0, &o, &e), FOL_EINPUT);
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_ETA, 0.5, 0, &o, &e), FOL_EINPUT); /* past onset */
    cr_assert(strstr(e.msg, "past the onset") != NULL, "%s", e.msg);
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, -0.5, 0, &o, &e), FOL_EINPUT);
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_CURVE, 0.5, 0, &o, &e), FOL_EINPUT);
    cr_assert_eq(fol_stability_onset_dir(&p, 0.5, 0.5, 0, &o, &e), FOL_EINPUT);
    cr_assert_eq(fol_stability_curve(&p, 1, 0, NULL, &o, &e), FOL_EINPUT);
    cr_assert_eq(fol_stability_critical(&p, FOL_PATH_RATIO, 0.5, 0.0, 0.0, &o, &e), FOL_EINPUT);
    cr_assert_eq(fol_stability_det(0.0, 1.0, 1.0, 0.0, 10.0, &d, &e), FOL_EINPUT);
    cr_assert_eq(fol_stability_det(1.0, 1.0, -1.0, 0.0, 10.0, &d, &e), FOL_EINPUT);
    fol_stab_params q = p;
    q.mu_ratio = 0.5;
    cr_assert_eq(fol_stability_onset(&q, FOL_PATH_RATIO, 0.5, 0, &o, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "mu_ratio") != NULL);
    q = p; q.mu_ratio = NAN;
    cr_assert_eq(fol_stability_onset(&q, FOL_PATH_RATIO, 0.5, 0, &o, &e), FOL_EINPUT);
    q = p; q.grid = 2;
    cr_assert_eq(fol_stability_onset(&q, FOL_PATH_RATIO, 0.5, 0, &o, &e), FOL_EINPUT);
    q = p; q.root_tol = 0.0;
    cr_assert_eq(fol_stability_onset(&q, FOL_PATH_RATIO, 0.5, 0, &o, &e), FOL_EINPUT);
    cr_assert_eq(fol_stability_onset(NULL, FOL_PATH_RATIO, 0.5, 0, &o, NULL), FOL_EINPUT);
    cr_assert_str_eq(fol_mode_name(FOL_MODE_CHECKERBOARD), "checkerboard");
    cr_assert_str_eq(fol_mode_name(42), "unknown");
}

Test(stability, curve_symmetric_and_thread_independent)
{
    fol_stab_params p = defaults(10.0);
    enum { N = 41 };
    fol_onset a[N], b[N], c[N];
    fol_error e;
    cr_assert_eq(fol_stability_curve(&p, N, 1, NULL, a, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(fol_stability_curve(&p, N, 2, NULL, b, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(fol_stability_curve(&p, N, 2, NULL, c, &e), FOL_OK, "%s", e.msg);
    for (int i = 0; i < N; i++) {
        cr_assert_eq(memcmp(&a[i], &b[i], sizeof a[i]), 0, "point %d depends on the thread count", i);
        cr_assert_eq(memcmp(&b[i], &c[i], sizeof a[i]), 0, "point %d differs between runs", i);
    }
    cr_assert_eq(a[0].eps_yy, 0.0);
    cr_assert_eq(a[N - 1].eps_xx, 0.0);
    cr_assert_eq(a[N / 2].eps_xx, a[N / 2].eps_yy);
    cr_assert(a[N / 2].tie);
    cr_assert_eq(a[N / 2].mode, FOL_MODE_CHECKERBOARD);
    for (int i = 0; i < N; i++) {
        cr_assert_lt(rel(a[i].eps_xx + 1e-300, a[N - 1 - i].eps_yy + 1e-300), 1e-9);
        if (i < N / 2) cr_assert_eq(a[i].mode, FOL_MODE_UNIAXIAL_X1);
        if (i > N / 2) cr_assert_eq(a[i].mode, FOL_MODE_UNIAXIAL_X2);
        if (i > 0) {
            cr_assert_lt(a[i].eps_xx, a[i - 1].eps_xx);
            cr_assert_gt(a[i].eps_yy, a[i - 1].eps_yy);
        }
    }
}

Test(stability, onset_grid_thread_independent)
{
    /* The coarse grid's columns run as a batch: 1 and 2 threads, and a call from inside a
     * parallel region (serial there), give the same bits, evaluation count included. */
    fol_error e;
    for (int k = 0; k < 3; k++) {
        fol_stab_params p = defaults(k == 0 ? 1.0 : k == 1 ? 10.0 : 1e4);
        p.grid = k == 2 ? 11 : 8;
        fol_onset a, b, c;
        cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, 0.3, 1, &a, &e), FOL_OK, "%s", e.msg);
        cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, 0.3, 2, &b, &e), FOL_OK, "%s", e.msg);
        int rc = FOL_OK;
#pragma omp parallel num_threads(2)
#pragma omp single
        rc = fol_stability_onset(&p, FOL_PATH_RATIO, 0.3, 2, &c, NULL);
        cr_assert_eq(rc, FOL_OK);
        cr_assert_eq(memcmp(&a, &b, sizeof a), 0, "mu_ratio %g: the onset depends on the thread count", p.mu_ratio);
        cr_assert_eq(memcmp(&a, &c, sizeof a), 0, "mu_ratio %g: nested call differs", p.mu_ratio);
    }
}

Test(stability, looser_tolerances_stay_close)
{
    fol_stab_params p = defaults(100.0);
    fol_error e;
    fol_onset tight, loose;
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, 0.3, 0, &tight, &e), FOL_OK);
    p.root_tol = 1e-5;
    p.min_tol = 1e-3;
    p.grid = 4;
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, 0.3, 0, &loose, &e), FOL_OK);
    cr_assert_lt(rel(loose.eps_xx, tight.eps_xx), 1e-4);
    cr_assert_lt(loose.evals, tight.evals);
}

/* ---- independent method 1: plane strain (rho = 0) by a stream function ---------- *
 * With k = 1, incompressibility gives U1 = -(lambda/gamma) U3', U1's equation gives
 * P = (lambda^2/gamma)(U3''' - U3'), and U3's equation the 4th-order ODE
 * (lambda/gamma)^2 U3'''' - (1 + (lambda/gamma)^2) U3'' + U3 = 0, roots +-1, +-gamma/lambda.
 * Plain exponentials e^{r zeta}; the substrate enters through its 2x2 surface
 * impedance, leaving a 4x4 determinant for the film. */
typedef struct { double eta, H, mr; } ps_par;

static void ps_state(double lam, double gam, double r, double zeta, double v[4])
{
    double e = exp(r * zeta), lg = lam / gam;
    v[0] = -lg * r * e;                                  /* U1 */
    v[1] = e;                                            /* U3 */
    v[2] = (-lg * r * r - 1.0 / lg) * e;                 /* T1 = U1' - (gamma/lambda) U3 */
    v[3] = (2.0 * r - lg * lg * (r * r * r - r)) * e;    /* T3 = 2 U3' - P/gamma */
}

static double ps_det(double t, void *vp)
{
    const ps_par *q = vp;
    double lam = 1.0 - t, gam = 1.0 / (lam * q->eta), b = gam / lam;
    double rs[4] = {1.0, -1.0, b, -b};
    double s1[4], s2[4];
    ps_state(lam, gam, 1.0, 0.0, s1);
    ps_state(lam, gam, b, 0.0, s2);
    /* substrate impedance Z = T U^-1 (2x2) */
    double U[4] = {s1[0], s2[0], s1[1], s2[1]}, T[4] = {s1[2], s2[2], s1[3], s2[3]};
    double du = U[0] * U[3] - U[1] * U[2];
    double Ui[4] = {U[3] / du, -U[1] / du, -U[2] / du, U[0] / du};
    double Z[4] = {T[0] * Ui[0] + T[1] * Ui[2], T[0] * Ui[1] + T[1] * Ui[3],
                   T[2] * Ui[0] + T[3] * Ui[2], T[2] * Ui[1] + T[3] * Ui[3]};
    gsl_matrix *A = gsl_matrix_alloc(4, 4);
    for (int j = 0; j < 4; j++) {
        double top[4], bot[4];
        ps_state(lam, gam, rs[j], q->H, top);
        ps_state(lam, gam, rs[j], 0.0, bot);
        gsl_matrix_set(A, 0, j, top[2]);
        gsl_matrix_set(A, 1, j, top[3]);
        gsl_matrix_set(A, 2, j, q->mr * bot[2] - Z[0] * bot[0] - Z[1] * bot[1]);
        gsl_matrix_set(A, 3, j, q->mr * bot[3] - Z[2] * bot[0] - Z[3] * bot[1]);
    }
    gsl_permutation *pm = gsl_permutation_alloc(4);
    int sg;
    gsl_linalg_LU_decomp(A, pm, &sg);
    double d = gsl_linalg_LU_det(A, sg);
    gsl_matrix_free(A);
    gsl_permutation_free(pm);
    return d;
}

/* First root in t of a determinant, by a fine upward scan from t0 and Brent. */
static double first_root(double (*f)(double, void *), void *par, double t0)
{
    double lo = t0, flo = f(lo, par), hi = lo, fhi = flo;
    while (fhi * flo > 0.0) {
        lo = hi; flo = fhi;
        hi = fmin(lo * 1.03, lo + 0.005);
        cr_assert_lt(hi, 0.9, "no root found");
        fhi = f(hi, par);
    }
    gsl_root_fsolver *s = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    gsl_function F = {f, par};
    gsl_root_fsolver_set(s, &F, lo, hi);
    for (int i = 0; i < 200; i++) {
        gsl_root_fsolver_iterate(s);
        if (gsl_root_test_interval(gsl_root_fsolver_x_lower(s), gsl_root_fsolver_x_upper(s), 0.0,
                                   1e-13) == GSL_SUCCESS)
            break;
    }
    double r = gsl_root_fsolver_root(s);
    gsl_root_fsolver_free(s);
    return r;
}

static double ps_tc(double u, void *vp)
{
    ps_par *q = vp;
    q->H = exp(u);
    return first_root(ps_det, q, 1e-3);
}

static double ps_onset(double mr, double eta)
{
    ps_par q = {eta, 1.0, mr};
    /* scan log kh, then Brent's minimiser around the best sample */
    int n = 40, ib = 0;
    double ulo = log(1e-2), uhi = log(8.0), best = 1e9;
    for (int i = 0; i < n; i++) {
        double t = ps_tc(ulo + (uhi - ulo) * i / (n - 1), &q);
        if (t < best) { best = t; ib = i; }
    }
    cr_assert(ib > 0 && ib < n - 1, "minimum at the edge of the scan");
    gsl_min_fminimizer *m = gsl_min_fminimizer_alloc(gsl_min_fminimizer_brent);
    gsl_function F = {ps_tc, &q};
    gsl_min_fminimizer_set(m, &F, ulo + (uhi - ulo) * ib / (n - 1), ulo + (uhi - ulo) * (ib - 1) / (n - 1),
                           ulo + (uhi - ulo) * (ib + 1) / (n - 1));
    for (int i = 0; i < 100; i++) {
        gsl_min_fminimizer_iterate(m);
        if (gsl_min_test_interval(gsl_min_fminimizer_x_lower(m), gsl_min_fminimizer_x_upper(m), 1e-7,
                                  0.0) == GSL_SUCCESS)
            break;
    }
    double t = gsl_min_fminimizer_f_minimum(m);
    gsl_min_fminimizer_free(m);
    return t;
}

Test(stability, independent_plane_strain_method_agrees)
{
    const double mr[] = {1.5, 5.0, 30.0, 300.0, 3000.0};
    const double eta[] = {1.0, 1.0, 0.99, 1.0, 1.0};
    fol_error e;
    for (int i = 0; i < 5; i++) {
        double t_ind = ps_onset(mr[i], eta[i]);
        fol_stab_params p = defaults(mr[i]);
        fol_onset o;
        cr_assert_eq(fol_stability_onset(&p, FOL_PATH_ETA, eta[i], 0, &o, &e), FOL_OK, "%s", e.msg);
        cr_assert_lt(rel(o.eps_xx, t_ind), 1e-6, "mu_ratio %g: %.12g vs independent %.12g", mr[i],
                     o.eps_xx, t_ind);
    }
}

/* ---- independent method 2: the raw 3-D system of eqns 37-39 --------------------- *
 * Film: for r = +-q two P = 0 modes U = (r/gamma, 0, -k/lambda) and (0, r/gamma, -rho/eta),
 * for r = +-s (eqn 40) the pressure mode U = (-k/lambda, -rho/eta, r/gamma)/(r^2 - q^2),
 * P = 1; substrate: the three decaying modes.  9 unknowns, 9 conditions (3 traction-free,
 * 3 displacement and 3 traction continuity).  Includes the SH block the main code drops. */
typedef struct { double dx, dy, k, rho, mr; } d3_par;

static void d3_mode(double lam, double eta, double gam, double k, double rho, double r, int kind,
                    double zeta, double v[6])
{
    double q2 = k * k + rho * rho, U[3], P = 0.0;
    if (kind == 0) { U[0] = r / gam; U[1] = 0.0; U[2] = -k / lam; }
    else if (kind == 1) { U[0] = 0.0; U[1] = r / gam; U[2] = -rho / eta; }
    else {
        double a = r * r - q2;
        U[0] = -k / lam / a; U[1] = -rho / eta / a; U[2] = r / gam / a; P = 1.0;
    }
    double e = exp(r * zeta);
    v[0] = U[0] * e; v[1] = U[1] * e; v[2] = U[2] * e;
    v[3] = (r * U[0] - gam * k / lam * U[2]) * e;   /* dP13 / mu */
    v[4] = (r * U[1] - gam * rho / eta * U[2]) * e; /* dP23 / mu */
    v[5] = (2.0 * r * U[2] - P / gam) * e;          /* dP33 / mu */
}

static double d3_det(double t, void *vp)
{
    const d3_par *q = vp;
    double lam = 1.0 - t * q->dx, eta = 1.0 - t * q->dy, gam = 1.0 / (lam * eta);
    double qq = hypot(q->k, q->rho), s = gam * hypot(q->k / lam, q->rho / eta);
    gsl_matrix *A = gsl_matrix_calloc(9, 9);
    const double rf[6] = {qq, qq, s, -qq, -qq, -s};
    const int kf[6] = {0, 1, 2, 0, 1, 2};
    for (int j = 0; j < 6; j++) {
        double top[6], bot[6];
        d3_mode(lam, eta, gam, q->k, q->rho, rf[j], kf[j], 1.0, top);
        d3_mode(lam, eta, gam, q->k, q->rho, rf[j], kf[j], 0.0, bot);
        for (int i = 0; i < 3; i++) {
            gsl_matrix_set(A, i, j, top[3 + i]);
            gsl_matrix_set(A, 3 + i, j, bot[i]);
            gsl_matrix_set(A, 6 + i, j, q->mr * bot[3 + i]);
        }
    }
    for (int j = 0; j < 3; j++) {
        double sub[6];
        d3_mode(lam, eta, gam, q->k, q->rho, rf[j], kf[j], 0.0, sub);
        for (int i = 0; i < 3; i++) {
            gsl_matrix_set(A, 3 + i, 6 + j, -sub[i]);
            gsl_matrix_set(A, 6 + i, 6 + j, -sub[3 + i]);
        }
    }
    gsl_permutation *pm = gsl_permutation_alloc(9);
    int sg;
    gsl_linalg_LU_decomp(A, pm, &sg);
    double d = gsl_linalg_LU_det(A, sg);
    gsl_matrix_free(A);
    gsl_permutation_free(pm);
    return d;
}

Test(stability, independent_3d_system_agrees_for_oblique_waves)
{
    const double wv[][2] = {{0.4, 0.3}, {0.2, 0.9}, {1.0, 1.0}, {0.0, 0.6}, {2.5, 0.7}};
    const double mr[] = {10.0, 10.0, 4.0, 50.0, 200.0};
    fol_error e;
    for (int i = 0; i < 5; i++) {
        fol_stab_params p = defaults(mr[i]);
        p.root_tol = 1e-12;
        fol_onset c;
        cr_assert_eq(fol_stability_critical(&p, FOL_PATH_RATIO, 0.5, wv[i][0], wv[i][1], &c, &e), FOL_OK);
        d3_par q = {1.0, 0.5, wv[i][0], wv[i][1], mr[i]};
        double t = first_root(d3_det, &q, 1e-3);
        cr_assert_lt(rel(c.eps_xx, t), 1e-8, "wave (%g, %g): %.12g vs 3-D %.12g", wv[i][0], wv[i][1],
                     c.eps_xx, t);
    }
}

/* the fixed-wave-vector critical strain against the stream-function determinant, down
 * to kh = 1e-4 where naive film exponentials cancel and up to a stiff film */
Test(stability, independent_plane_strain_fixed_wave_numbers)
{
    const double mr[] = {1e2, 1e4}, khs[] = {1e-4, 1e-3, 1e-2, 0.1, 1.0, 5.0};
    fol_error e;
    for (int m = 0; m < 2; m++)
        for (int i = 0; i < 6; i++) {
            fol_stab_params p = defaults(mr[m]);
            p.root_tol = 1e-13;
            fol_onset c;
            cr_assert_eq(fol_stability_critical(&p, FOL_PATH_ETA, 1.0, khs[i], 0.0, &c, &e), FOL_OK);
            ps_par q = {1.0, khs[i], mr[m]};
            double t = first_root(ps_det, &q, 1e-3);
            cr_assert_lt(rel(c.eps_xx, t), 1e-8, "mu %g kh %g: %.15g vs %.15g", mr[m], khs[i], c.eps_xx, t);
        }
}

/* the command: JSON keys, Biot's value, exit status 2 on bad arguments */
static int run_cmd(const char *args, char *out, size_t n)
{
    const char *exe = getenv("FOLIA_EXE");
    if (!exe)
        return -1;
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "'%s' stability %s 2>/dev/null", exe, args);
    FILE *f = popen(cmd, "r");
    cr_assert(f != NULL);
    size_t got = fread(out, 1, n - 1, f);
    out[got] = '\0';
    int st = pclose(f);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static double json_num(const char *s, const char *key)
{
    char pat[64];
    snprintf(pat, sizeof pat, "\"%s\": ", key);
    const char *p = strstr(s, pat);
    cr_assert(p != NULL, "key %s missing in %s", key, s);
    return strtod(p + strlen(pat), NULL);
}

Test(stability, command_line)
{
    if (!getenv("FOLIA_EXE"))
        cr_skip_test("FOLIA_EXE not set");
    char out[4096];
    cr_assert_eq(run_cmd("--mu-ratio 1 --eta 1 --json", out, sizeof out), 0);
    cr_assert_lt(fabs(json_num(out, "lambda") - 0.543689), 1e-6, "%s", out);
    cr_assert_eq(json_num(out, "eta"), 1.0);
    cr_assert_eq(json_num(out, "rho_h"), 0.0);
    cr_assert_gt(json_num(out, "kh"), 0.0);
    cr_assert_lt(fabs(json_num(out, "eps_xx") - (1.0 - 0.543689)), 1e-6);
    cr_assert_eq(json_num(out, "eps_yy"), 0.0);
    cr_assert(strstr(out, "\"mode\": \"uniaxial-x1\"") != NULL, "%s", out);
    cr_assert_eq(run_cmd("--mu-ratio 10 --eps-ratio 1 --json", out, sizeof out), 0);
    cr_assert(strstr(out, "\"mode\": \"checkerboard\"") != NULL && strstr(out, "\"tie\": true") != NULL,
              "%s", out);
    cr_assert_eq(run_cmd("--mu-ratio 10 --eta 1.5", out, sizeof out), 2);
    cr_assert_eq(run_cmd("--mu-ratio 10", out, sizeof out), 2);
    cr_assert_eq(run_cmd("--mu-ratio 10 --eta 1 --eps-ratio 1", out, sizeof out), 2);
    cr_assert_eq(run_cmd("--mu-ratio ten --eta 1", out, sizeof out), 2);
    cr_assert_eq(run_cmd("--eta 1", out, sizeof out), 2);
    cr_assert_eq(run_cmd("--mu-ratio 10 --eta 1 --bogus", out, sizeof out), 2);
    cr_assert_eq(run_cmd("--mu-ratio 10 --eta 1 extra", out, sizeof out), 2);
    cr_assert_eq(run_cmd("--help", out, sizeof out), 0);
    cr_assert(strstr(out, "--mu-ratio") != NULL);
}

/* Every mode is said in words wherever it is printed: the wave vector's direction and the
 * folds', relative to X1, the dominant expansion direction. */
Test(stability, modes_in_words)
{
    cr_assert(strstr(fol_mode_meaning(FOL_MODE_UNIAXIAL_X1), "wave vector along X1") &&
              strstr(fol_mode_meaning(FOL_MODE_UNIAXIAL_X1), "folds run along X2"));
    cr_assert(strstr(fol_mode_meaning(FOL_MODE_UNIAXIAL_X2), "wave vector along X2") &&
              strstr(fol_mode_meaning(FOL_MODE_UNIAXIAL_X2), "folds run along X1"));
    cr_assert(strstr(fol_mode_meaning(FOL_MODE_CHECKERBOARD), "no fold direction"));
    cr_assert(strstr(fol_mode_meaning(FOL_MODE_OBLIQUE), "folds run at an angle"));
    for (int m = 0; m < 4; m++)
        cr_assert(strstr(fol_mode_meaning(m), "dominant expansion direction"), "%s", fol_mode_meaning(m));
    if (!getenv("FOLIA_EXE"))
        cr_skip_test("FOLIA_EXE not set");
    char out[4096];
    cr_assert_eq(run_cmd("--mu-ratio 10 --eta 1", out, sizeof out), 0);
    cr_assert(strstr(out, "mode = uniaxial-x1\n         wave vector along X1"), "%s", out);
    cr_assert_eq(run_cmd("--mu-ratio 10 --eta 1 --json", out, sizeof out), 0);
    cr_assert(strstr(out, "\"mode_meaning\": \"wave vector along X1"), "%s", out);
}

/* The library switches GSL's aborting error handler off itself (a library caller need
 * not know that GSL is inside): after a first call, the handler is no longer GSL's
 * default (NULL, which aborts the process). */
Test(stability, entry_points_turn_gsl_abort_off)
{
    fol_stab_params p = defaults(10.0);
    fol_onset o;
    fol_error e;
    cr_assert_eq(fol_stability_onset(&p, FOL_PATH_RATIO, 0.5, 1, &o, &e), FOL_OK, "%s", e.msg);
    gsl_error_handler_t *before = gsl_set_error_handler(NULL);
    cr_assert_not_null(before, "GSL's default (aborting) handler is still installed");
}
