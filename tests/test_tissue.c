/* Tests of the tissue model.  References independent of the code under test: the
 * analytical onset of the stability module (appendix A.2: a different method, the
 * incompressible half-space determinant), finite differences of the element's energy
 * and residual, and the identities growth <-> compression.  Meshes: the command's
 * defaults (24 elements per wavelength, 3 per film thickness) unless said. */
#define _GNU_SOURCE /* dladdr */
#include <criterion/criterion.h>
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include <hdf5.h>

#include "folia/params.h"
#include "folia/stability.h"
#include "folia/tissue.h"
#include "tissue/tissue_elem.h"

static void init(void)
{
    fol_error e;
    cr_assert_eq(fol_tissue_init(&e), FOL_OK, "%s", e.msg);
}

static void fini(void) { fol_tissue_finalize(); }

static fol_tissue_params params(double mu_ratio, int loading)
{
    fol_tissue_params p;
    fol_tissue_defaults(&p);
    p.mu_ratio = mu_ratio;
    p.loading = loading;
    return p;
}

static fol_tissue_result onset(const fol_tissue_params *p)
{
    fol_tissue_result r;
    fol_error e;
    cr_assert_eq(fol_tissue_onset(p, &r, &e), FOL_OK, "%s", e.msg);
    return r;
}

/* The stability stage's onset at mu_ratio along a path (FOL_PATH_ETA or _RATIO). */
static fol_onset analytic_path(double mu_ratio, int path, double value)
{
    fol_stab_params sp;
    fol_stab_defaults(&sp);
    sp.mu_ratio = mu_ratio;
    fol_onset o;
    fol_error e;
    cr_assert_eq(fol_stability_onset(&sp, path, value, 1, &o, &e), FOL_OK, "%s", e.msg);
    return o;
}

/* Plane strain (eta = 1). */
static fol_onset analytic(double mu_ratio) { return analytic_path(mu_ratio, FOL_PATH_ETA, 1.0); }

/* ---- the element: tangent and residual against finite differences -------------------- */

static void qp_random(fol_tissue_qp *q, int nq, int nb, unsigned seed)
{
    srand(seed);
    for (int g = 0; g < nq; g++) {
        q[g].w = 0.1 + 0.1 * g;
        for (int a = 0; a < 2 * nb; a++)
            q[g].dN[a] = (double)rand() / RAND_MAX - 0.5;
    }
}

Test(tissue, element_residual_and_tangent_are_derivatives)
{
    const int nb = 9, n = 18;
    fol_tissue_qp qs[9], qb[4];
    qp_random(qs, 9, nb, 1);
    qp_random(qb, 4, nb, 2);
    fol_tissue_mat m = {.mu = 3.0, .lam = 40.0, .g = {1.2, 1.1}, .g_out = 0.9, .f_out = 0.95};
    double u[18], Fbar[4] = {0.93, 0.0, 0.0, 1.0};
    for (int a = 0; a < n; a++)
        u[a] = 0.02 * sin(1.0 + a);
    double W = 0, R[18] = {0}, K[324] = {0};
    cr_assert_eq(fol_tissue_element(2, nb, u, Fbar, &m, qs, 9, qb, 4, &W, R, K), 0);
    const double h = 1e-6;
    for (int b = 0; b < n; b++) {
        double up[18], um[18], Wp = 0, Wm = 0, Rp[18] = {0}, Rm[18] = {0};
        memcpy(up, u, sizeof u);
        memcpy(um, u, sizeof u);
        up[b] += h;
        um[b] -= h;
        cr_assert_eq(fol_tissue_element(2, nb, up, Fbar, &m, qs, 9, qb, 4, &Wp, Rp, NULL), 0);
        cr_assert_eq(fol_tissue_element(2, nb, um, Fbar, &m, qs, 9, qb, 4, &Wm, Rm, NULL), 0);
        cr_assert_float_eq(R[b], (Wp - Wm) / (2 * h), 1e-6 * (1 + fabs(R[b])), "R[%d]", b);
        for (int a = 0; a < n; a++)
            cr_assert_float_eq(K[a * n + b], (Rp[a] - Rm[a]) / (2 * h), 1e-6 * (1 + fabs(K[a * n + b])),
                               "K[%d][%d]", a, b);
        for (int a = 0; a < n; a++) /* hyperelastic: symmetric */
            cr_assert_float_eq(K[a * n + b], K[b * n + a], 1e-10 * (1 + fabs(K[a * n + b])));
    }
}

Test(tissue, point_growth_is_the_elastic_part)
{
    /* growth g on a stress-free body: F = G gives no stress; F = diag(1,1) on a grown
     * body is the compression F^e = G^-1, and P = J^g P^e G^-T */
    fol_tissue_mat m = {.mu = 1.0, .lam = 100.0, .g = {1.25, 1.1}, .g_out = 1.05, .f_out = 1.05};
    double F[4] = {1.25, 0, 0, 1.1}, P[4], W = 0;
    cr_assert_eq(fol_tissue_point(2, F, &m, FOL_TISSUE_BOTH, &W, P, NULL), 0);
    for (int i = 0; i < 4; i++)
        cr_assert_float_eq(P[i], 0.0, 1e-12);
    cr_assert_float_eq(W, 0.0, 1e-12);
    fol_tissue_mat e = {.mu = 1.0, .lam = 100.0, .g = {1, 1}, .g_out = 1, .f_out = 1.0 / 1.05};
    double I[4] = {1, 0, 0, 1}, Fe[4] = {1 / 1.25, 0, 0, 1 / 1.1}, Pg[4], Pe[4];
    m.f_out = 1.0;
    cr_assert_eq(fol_tissue_point(2, I, &m, FOL_TISSUE_BOTH, NULL, Pg, NULL), 0);
    cr_assert_eq(fol_tissue_point(2, Fe, &e, FOL_TISSUE_BOTH, NULL, Pe, NULL), 0);
    const double Jg = 1.25 * 1.1 * 1.05;
    cr_assert_float_eq(Pg[0], Jg * Pe[0] / 1.25, 1e-12);
    cr_assert_float_eq(Pg[3], Jg * Pe[3] / 1.1, 1e-12);
    double bad[4] = {-1, 0, 0, 1};
    cr_assert_eq(fol_tissue_point(2, bad, &e, FOL_TISSUE_BOTH, NULL, Pe, NULL), -1);
}

/* ---- compression against the analytical onset ------------------------------------------- */

static void check_compression(double mu_ratio)
{
    fol_tissue_params p = params(mu_ratio, FOL_TISSUE_COMPRESSION);
    fol_tissue_result r = onset(&p);
    fol_onset o = analytic(mu_ratio);
    double err = (r.eps_xx - o.eps_xx) / o.eps_xx;
    cr_assert_lt(fabs(err), 0.01, "mu_f/mu_s = %g: eps_c %.6f vs analytical %.6f (%+.3f %%)", mu_ratio, r.eps_xx,
                 o.eps_xx, 100 * err);
    cr_assert_gt(err, -1e-3, "the discrete onset comes from above (%+.3f %%)", 100 * err);
    cr_assert_eq(r.mode, FOL_MODE_UNIAXIAL_X1, "mode %s", fol_mode_name(r.mode));
    cr_assert_eq(r.wave_m, 1);
    cr_assert_eq(r.rho_h, 0.0);
    cr_assert_eq(r.eps_yy, 0.0);
    cr_assert_gt(r.eig_lo, 0.0);
    cr_assert_lt(r.eig_hi, 0.0);
    cr_assert_lt(r.t_hi - r.t_lo, 2e-4 * r.t_hi);
    cr_assert_eq(r.n_neg, 2, "one wave crossing is a cos/sin pair: %d negative eigenvalues", r.n_neg);
    cr_assert(!r.tie);
}

Test(tissue, thin_film_limit, .init = init, .fini = fini)
{
    /* mu_f/mu_s = 1000: eps_c -> (1/4)(3 mu_s/mu_f)^(2/3), kh -> (3 mu_s/mu_f)^(1/3) (DESIGN);
     * the numerical onset within 1 % of the analytical one and within 1.5 % of the limit */
    fol_tissue_params p = params(1000.0, FOL_TISSUE_COMPRESSION);
    fol_tissue_result r = onset(&p);
    fol_onset o = analytic(1000.0);
    cr_assert_lt(fabs(r.eps_xx / o.eps_xx - 1.0), 0.01, "%.7f vs %.7f", r.eps_xx, o.eps_xx);
    cr_assert_lt(fabs(r.eps_xx / (0.25 * pow(3e-3, 2.0 / 3.0)) - 1.0), 0.015, "%.7f", r.eps_xx);
    cr_assert_lt(fabs(r.kh / cbrt(3e-3) - 1.0), 0.015, "kh %.5f", r.kh);
}

Test(tissue, compression_onset_mu1_biot, .init = init, .fini = fini) { check_compression(1.0); }
Test(tissue, compression_onset_mu10, .init = init, .fini = fini) { check_compression(10.0); }
Test(tissue, compression_onset_mu100, .init = init, .fini = fini) { check_compression(100.0); }

Test(tissue, biaxial_points_of_the_stability_stage, .init = init, .fini = fini)
{
    /* eps_yy = c eps_xx, c = 0.5 and 1 (the equi-biaxial tie: an X1 wave of the
     * analytical |k| is one of the critical modes): the plane-strain cell with the
     * out-of-plane stretch 1 - eps_yy within 1 % of the analytical onset */
    const double c[] = {0.5, 1.0};
    for (int i = 0; i < 2; i++) {
        fol_tissue_params p = params(10.0, FOL_TISSUE_COMPRESSION);
        p.path = FOL_PATH_RATIO;
        p.path_value = c[i];
        fol_tissue_result r = onset(&p);
        fol_onset o = analytic_path(10.0, FOL_PATH_RATIO, c[i]);
        cr_assert_lt(fabs(r.eps_xx / o.eps_xx - 1.0), 0.01, "c = %g: %.6f vs %.6f", c[i], r.eps_xx, o.eps_xx);
        cr_assert_float_eq(r.eps_yy, c[i] * r.eps_xx, 1e-12);
        /* at the tie the cell cannot compare the directions: it names no mode */
        cr_assert_eq(r.mode, c[i] < 1 ? FOL_MODE_UNIAXIAL_X1 : -1);
        cr_assert_eq(o.mode, c[i] < 1 ? FOL_MODE_UNIAXIAL_X1 : FOL_MODE_CHECKERBOARD);
        cr_assert_float_eq(r.kh, hypot(o.kh, o.rho_h), 1e-9, "the cell takes the analytical |k|");
    }
}

Test(tissue, eta_path_holds_eps_yy_from_the_start, .init = init, .fini = fini)
{
    /* eta = 0.95: eps_yy = 0.05 is in place (an equilibrium solved first) before eps_xx
     * grows; the analytical mode is still uniaxial-x1 */
    fol_tissue_params p = params(10.0, FOL_TISSUE_COMPRESSION);
    p.path_value = 0.95;
    fol_tissue_result r = onset(&p);
    fol_onset o = analytic_path(10.0, FOL_PATH_ETA, 0.95);
    cr_assert_eq(o.mode, FOL_MODE_UNIAXIAL_X1);
    cr_assert_lt(fabs(r.eps_xx / o.eps_xx - 1.0), 0.01, "%.6f vs %.6f", r.eps_xx, o.eps_xx);
    cr_assert_float_eq(r.eps_yy, 0.05, 1e-12);
}

/* The critical wavenumber: onsets on cells of kh = kh_a (1 + s), s in {-0.1, 0, 0.1}, a
 * parabola through them in log kh; its vertex is the numerical critical kh (the same
 * fit to the analytical eps_c(kh) is off by 0.25 %, 0.19 % at mu_f/mu_s = 10, 100). */
static void check_kh(double mu_ratio)
{
    fol_onset o = analytic(mu_ratio);
    const double s[] = {-0.1, 0.0, 0.1};
    double y[3], x[3];
    for (int i = 0; i < 3; i++) {
        fol_tissue_params p = params(mu_ratio, FOL_TISSUE_COMPRESSION);
        p.kh = o.kh * (1.0 + s[i]);
        p.tol = 1e-6;
        fol_tissue_result r = onset(&p);
        cr_assert_float_eq(r.kh, p.kh, 1e-12 * p.kh, "the mode's kh is the cell's");
        x[i] = log(p.kh);
        y[i] = r.eps_xx;
    }
    /* vertex of the parabola through (x_i, y_i) */
    double d1 = (y[1] - y[0]) / (x[1] - x[0]), d2 = (y[2] - y[1]) / (x[2] - x[1]);
    double a = (d2 - d1) / (x[2] - x[0]), b = d1 - a * (x[0] + x[1]);
    cr_assert_gt(a, 0.0, "eps_c(kh) has a minimum");
    double kh = exp(-b / (2 * a));
    cr_assert_lt(fabs(kh / o.kh - 1.0), 0.02, "mu_f/mu_s = %g: kh %.5f vs analytical %.5f", mu_ratio, kh, o.kh);
}

Test(tissue, critical_kh_mu10, .init = init, .fini = fini) { check_kh(10.0); }
Test(tissue, critical_kh_mu100, .init = init, .fini = fini) { check_kh(100.0); }

Test(tissue, two_wavelengths_give_the_same_onset_with_m_2, .init = init, .fini = fini)
{
    fol_tissue_params p = params(10.0, FOL_TISSUE_COMPRESSION);
    p.tol = 1e-6;
    fol_tissue_result one = onset(&p);
    p.waves = 2;
    fol_tissue_result two = onset(&p);
    cr_assert_eq(two.wave_m, 2, "the mode has %d waves across a two-wavelength cell", two.wave_m);
    cr_assert_float_eq(two.kh, one.kh, 1e-12);
    cr_assert_float_eq(two.eps_xx, one.eps_xx, 3e-6 * one.eps_xx, "%.8f vs %.8f", two.eps_xx, one.eps_xx);
}

/* ---- SRI against locking ------------------------------------------------------------------ */

Test(tissue, full_integration_locks_sri_does_not, .init = init, .fini = fini)
{
    fol_onset o = analytic(10.0);
    fol_tissue_params p = params(10.0, FOL_TISSUE_COMPRESSION);
    p.nx = 16;
    p.nf = 2;
    p.ns = 16;
    double err[2];
    for (int i = 0; i < 2; i++) {
        p.integration = i == 0 ? FOL_TISSUE_SRI : FOL_TISSUE_FULL;
        fol_tissue_result r = onset(&p);
        err[i] = (r.eps_xx - o.eps_xx) / o.eps_xx;
    }
    cr_assert_lt(fabs(err[0]), 0.01, "SRI at 16/2: %+.3f %%", 100 * err[0]);
    cr_assert_gt(err[1], 2.0 * fabs(err[0]), "full integration %+.3f %% vs SRI %+.3f %%", 100 * err[1], 100 * err[0]);
}

/* ---- growth ---------------------------------------------------------------------------------- */

Test(tissue, bilayer_growth_on_a_preshrunk_cell_is_compression, .init = init, .fini = fini)
{
    /* both layers grown by g = 1/(1 - t) on a cell (1 - eps_c) as wide: at t = eps_c the
     * grown cell is the compression cell at its onset, so the onset is eps_c again */
    fol_tissue_params p = params(10.0, FOL_TISSUE_COMPRESSION);
    p.tol = 1e-7;
    fol_tissue_result c = onset(&p);
    fol_tissue_params g = params(10.0, FOL_TISSUE_BILAYER_GROWTH);
    g.tol = 1e-7;
    g.shrink = c.eps_xx;
    fol_tissue_result r = onset(&g);
    cr_assert_float_eq(r.eps_xx, c.eps_xx, 3e-7 * c.eps_xx, "growth %.9f vs compression %.9f", r.eps_xx, c.eps_xx);
    cr_assert_float_eq(r.g[0], 1.0 / (1.0 - r.eps_xx), 1e-12);
    cr_assert_eq(r.g[2], 1.0);
    cr_assert_float_eq(r.kh, c.kh, 1e-5 * c.kh, "the mode in the grown configuration: kh %.6f vs %.6f", r.kh, c.kh);
    cr_assert_eq(r.mode, FOL_MODE_UNIAXIAL_X1);
}

Test(tissue, isotropic_bilayer_growth_is_compression, .init = init, .fini = fini)
{
    /* eps_yy = eps_xx with e3 growth: g1 = g2 = g3, the grown cell is the reference cell
     * scaled by g, film and mesh included, so its elastic problem is the compressed
     * cell's and the onset the same (no pre-shrinking needed) */
    fol_tissue_params p = params(10.0, FOL_TISSUE_COMPRESSION);
    p.path = FOL_PATH_RATIO;
    p.path_value = 1.0;
    p.tol = 1e-7;
    fol_tissue_result c = onset(&p);
    p.loading = FOL_TISSUE_BILAYER_GROWTH;
    p.e3_growth = 1;
    fol_tissue_result g = onset(&p);
    cr_assert_float_eq(g.eps_xx, c.eps_xx, 3e-7 * c.eps_xx, "growth %.9f vs compression %.9f", g.eps_xx, c.eps_xx);
    cr_assert_float_eq(g.g[2], g.g[0], 1e-12);
    cr_assert_float_eq(g.kh, c.kh, 1e-6 * c.kh);
    /* without e3 growth the film is relatively thinner: another onset */
    p.e3_growth = 0;
    fol_tissue_result n = onset(&p);
    cr_assert_gt(fabs(n.eps_xx / c.eps_xx - 1.0), 1e-3, "%.6f vs %.6f", n.eps_xx, c.eps_xx);
}

Test(tissue, film_growth_is_another_problem, .init = init, .fini = fini)
{
    /* the paper's point: differential growth is not compression; the film grown on a
     * held substrate buckles later (the substrate is not pre-compressed) */
    fol_tissue_params p = params(10.0, FOL_TISSUE_FILM_GROWTH);
    fol_tissue_result r = onset(&p);
    fol_onset o = analytic(10.0);
    cr_assert_gt(r.eps_xx, 1.01 * o.eps_xx, "film growth %.6f vs compression %.6f", r.eps_xx, o.eps_xx);
    cr_assert_lt(r.eps_xx, 1.05 * o.eps_xx);
    cr_assert_eq(r.mode, FOL_MODE_UNIAXIAL_X1);
    cr_assert_float_eq(r.kh, o.kh * (1.0 - r.eps_xx), 1e-9, "kh in the grown film: the cell is 1/(1 - eps) wider");
}

/* ---- the 3-D cell --------------------------------------------------------------------------- */

static fol_tissue_params coarse3d(double mu_ratio, int path, double value)
{
    fol_tissue_params p = params(mu_ratio, FOL_TISSUE_COMPRESSION);
    p.dim = 3;
    p.nx = 6;
    p.nf = 2;
    p.ns = 6;
    p.path = path;
    p.path_value = value;
    p.tol = 1e-6;
    return p;
}

Test(tissue, three_d_plane_strain_is_the_2d_cell, .init = init, .fini = fini)
{
    /* a mode uniform along X2 on the tensor-product basis is the plane-strain mode: the
     * 3-D onset at eta = 1 is the 2-D one on the same mesh (no 3-D mode comes first) */
    fol_tissue_params p = coarse3d(10.0, FOL_PATH_ETA, 1.0);
    fol_tissue_result r3 = onset(&p);
    p.dim = 2;
    fol_tissue_result r2 = onset(&p);
    cr_assert_float_eq(r3.eps_xx, r2.eps_xx, 2e-6 * r2.eps_xx, "3-D %.9f vs 2-D %.9f", r3.eps_xx, r2.eps_xx);
    cr_assert_eq(r3.mode, FOL_MODE_UNIAXIAL_X1, "mode %s", fol_mode_name(r3.mode));
    cr_assert_eq(r3.wave_m, 1);
    cr_assert_eq(r3.wave_m2, 0);
    cr_assert_gt(r3.mode_fraction, 0.99);
    cr_assert_eq(r3.el_x, r3.el_y);
}

Test(tissue, three_d_equibiaxial_tie_is_a_checkerboard, .init = init, .fini = fini)
{
    /* eps_yy = eps_xx is isotropic in-plane: the analytical onset is a checkerboard
     * (k = rho) tied with the uniaxial modes; on its square cell the (1, 1) and (1, -1)
     * waves cross together: a tie of two cos/sin pairs */
    fol_tissue_params p = coarse3d(10.0, FOL_PATH_RATIO, 1.0);
    p.tol = 1e-4;
    fol_tissue_result r = onset(&p);
    cr_assert_eq(r.mode, FOL_MODE_CHECKERBOARD, "mode %s", fol_mode_name(r.mode));
    cr_assert_float_eq(r.kh, r.rho_h, 1e-9 * r.kh);
    cr_assert_eq(r.mode_analytic, FOL_MODE_CHECKERBOARD);
    cr_assert(r.tie, "%d negative eigenvalues", r.n_neg);
    cr_assert_eq(r.n_neg, 4);
    cr_assert_float_eq(r.eps_yy, r.eps_xx, 1e-12);
}

Test(tissue, three_d_x1_x2_mirror, .init = init, .fini = fini)
{
    /* eps_yy = c eps_xx and eps_yy = eps_xx / c on the same square cell are mirror
     * images: the strains swap, the mode turns from uniaxial-x1 to uniaxial-x2 */
    fol_tissue_params p = coarse3d(10.0, FOL_PATH_RATIO, 0.5);
    p.kh = analytic(10.0).kh;
    fol_tissue_result a = onset(&p);
    p.path_value = 2.0;
    fol_tissue_result b = onset(&p);
    cr_assert_float_eq(a.eps_xx, b.eps_yy, 3e-6 * a.eps_xx, "%.9f vs %.9f", a.eps_xx, b.eps_yy);
    cr_assert_float_eq(a.eps_yy, b.eps_xx, 3e-6 * a.eps_yy, "%.9f vs %.9f", a.eps_yy, b.eps_xx);
    cr_assert_float_eq(a.eps_yy, 0.5 * a.eps_xx, 1e-12);
    cr_assert_eq(a.mode, FOL_MODE_UNIAXIAL_X1, "ratio 0.5: %s", fol_mode_name(a.mode));
    cr_assert_eq(b.mode, FOL_MODE_UNIAXIAL_X2, "ratio 2: %s", fol_mode_name(b.mode));
    cr_assert_float_eq(a.kh, b.rho_h, 1e-12 * a.kh);
    cr_assert_eq(a.rho_h, 0.0);
    cr_assert_eq(b.kh, 0.0);
}

/* ---- input, libraries ------------------------------------------------------------------------- */

Test(tissue, bad_input_is_rejected_with_a_message)
{
    fol_tissue_params p = params(0.5, FOL_TISSUE_COMPRESSION);
    fol_error e;
    cr_assert_eq(fol_tissue_check(&p, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "mu_ratio = 0.5 is outside [1, 1e4]"), "%s", e.msg);
    p = params(10.0, FOL_TISSUE_COMPRESSION);
    cr_assert_eq(fol_tissue_set(&p, "nx", "2", &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "[tissue] nx = '2': out of range; expected an integer in [4, 1024]"), "%s", e.msg);
    cr_assert_eq(fol_tissue_set(&p, "nx", "16.5", &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "not an integer"), "%s", e.msg);
    cr_assert_eq(fol_tissue_set(&p, "mesh", "16", &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "unknown key 'mesh'") && strstr(e.msg, "nx"), "%s", e.msg);
    cr_assert_eq(fol_tissue_set(&p, "integration", "reduced", &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "one of sri, full"), "%s", e.msg);
    p.e3_growth = 1;
    cr_assert_eq(fol_tissue_check(&p, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "--e3-growth needs a growth loading"), "%s", e.msg);
    p = params(10.0, FOL_TISSUE_COMPRESSION);
    p.path = FOL_PATH_RATIO;
    p.path_value = 2e3;
    cr_assert_eq(fol_tissue_check(&p, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "eps_ratio = 2000 is outside [0, 1e3]"), "%s", e.msg);
    fol_tissue_result r;
    cr_assert_eq(fol_tissue_onset(&p, &r, &e), FOL_EINPUT);
    /* the reduced model cannot continue past the onset, nor take the cylinder */
    p.path_value = 0.5;
    p.model = FOL_TISSUE_MODEL_REDUCED;
    cr_assert_lt(fol_tissue_model_for(&p, 1, &e), 0);
    cr_assert(strstr(e.msg, "post-buckling needs the cell"), "%s", e.msg);
    p.model = FOL_TISSUE_MODEL_AUTO;
    cr_assert_eq(fol_tissue_model_for(&p, 1, &e), FOL_TISSUE_MODEL_CELL);
    cr_assert_eq(fol_tissue_model_for(&p, 0, &e), FOL_TISSUE_MODEL_REDUCED);
    p.geometry = FOL_TISSUE_CYLINDER; /* the cross-section and the 3-D segment have reduced models */
    cr_assert_eq(fol_tissue_model_for(&p, 0, &e), FOL_TISSUE_MODEL_REDUCED);
    p.dim = 3;
    cr_assert_eq(fol_tissue_model_for(&p, 0, &e), FOL_TISSUE_MODEL_REDUCED);
    cr_assert_eq(fol_tissue_model_for(&p, 1, &e), FOL_TISSUE_MODEL_CELL);
}

/* ---- the cell against the reduced model (one Fourier mode at a time, the same X3 mesh) ---- */

static fol_tissue_result reduced_of(const fol_tissue_params *p)
{
    fol_tissue_result r;
    fol_error e;
    cr_assert_eq(fol_tissue_reduced_onset(p, &r, &e), FOL_OK, "%s", e.msg);
    return r;
}

/* The plane-strain cell of the fixed wave kh converges to the reduced model's onset of that
 * wave as its in-plane mesh is refined: the reduced model is its limit (the in-plane
 * direction exact), on the same X3 mesh (kh fixes the cell's depth and grading; the film-side
 * substrate element min(1/nf, L/nx) is 1/nf for nx <= 34 here).  Measured: +1.0e-1, +1.6e-3,
 * +2.7e-5 at nx = 8, 16, 32. */
Test(tissue, plane_strain_cell_converges_to_the_reduced_model, .init = init, .fini = fini)
{
    fol_tissue_params p = params(10.0, FOL_TISSUE_COMPRESSION);
    p.kh = 0.55;
    double ex, ey, prev = INFINITY;
    fol_error e;
    cr_assert_eq(fol_tissue_reduced_critical(&p, p.kh, 0.0, &ex, &ey, &e), FOL_OK, "%s", e.msg);
    const int nx[3] = {8, 16, 32};
    for (int k = 0; k < 3; k++) {
        p.nx = nx[k];
        p.tol = 1e-7;
        fol_tissue_result r = onset(&p);
        double rel = r.eps_xx / ex - 1.0;
        cr_assert(fabs(rel) < 0.5 * prev || fabs(rel) < 2e-6, "nx %d: cell %.9f reduced %.9f (%+.3e, before %+.3e)", nx[k],
                  r.eps_xx, ex, rel, prev);
        prev = fabs(rel);
    }
    cr_assert(prev < 1e-4, "nx 32: %+.3e", prev);
}

/* The 3-D cell converges to the reduced model the same way (coarse meshes: 2 x 4 elements
 * through the thickness, the same for both; a square cell of the wave kh = 0.55): a
 * uniaxial load (eps_yy = 0.5 eps_xx: the X1 wave, no tie) and the equi-biaxial one (the X1
 * and X2 waves of the cell tie: two cos/sin pairs).  Measured: +7.5e-2, +1.9e-2 at nx = 8,
 * 10 (c = 0.5); +7.3e-2, +1.8e-2 (c = 1); about 17 s. */
Test(tissue, three_d_cell_converges_to_the_reduced_model, .init = init, .fini = fini)
{
    const double c[2] = {0.5, 1.0};
    for (int i = 0; i < 2; i++) {
        fol_tissue_params p = params(10.0, FOL_TISSUE_COMPRESSION);
        p.dim = 3;
        p.kh = 0.55;
        p.nf = 2;
        p.ns = 4;
        p.tol = 1e-6;
        p.path = FOL_PATH_RATIO;
        p.path_value = c[i];
        double ex, ey, rel[2];
        fol_error e;
        cr_assert_eq(fol_tissue_reduced_critical(&p, p.kh, 0.0, &ex, &ey, &e), FOL_OK, "%s", e.msg);
        for (int k = 0; k < 2; k++) {
            p.nx = 8 + 2 * k;
            fol_tissue_result r = onset(&p);
            rel[k] = r.eps_xx / ex - 1.0;
            cr_assert_eq(r.tie, i == 1, "c %g nx %d: tie %d (n_neg %d)", c[i], p.nx, r.tie, r.n_neg);
            if (i == 0)
                cr_assert_eq(r.mode, FOL_MODE_UNIAXIAL_X1, "c 0.5 nx %d: %s", p.nx, fol_mode_name(r.mode));
        }
        cr_assert(rel[0] > 0 && rel[1] > 0 && rel[1] < 0.35 * rel[0], "c %g: %+.3e, %+.3e", c[i], rel[0], rel[1]);
    }
}

/* A given growth F^g = diag(g1, g2, g3) on its log-linear path (the fit's, tissue.g1): the
 * reduced model searches along the path parameter.  Film growth prefers a shorter wave
 * than compression, so the cell of the analytical (compression) wave buckles later (+1 %);
 * the cell of the reduced model's critical wave, on the same X3 mesh, within its in-plane
 * error of the reduced model's onset of that wave, the same mode and eps_yy. */
Test(tissue, given_growth_reduced_model_is_the_cell, .init = init, .fini = fini)
{
    fol_tissue_params p = params(10.0, FOL_TISSUE_FILM_GROWTH);
    p.g1 = 1.15;
    p.g2 = 1.05;
    p.g3 = 1.0;
    fol_error e;
    cr_assert_eq(fol_tissue_model_for(&p, 0, &e), FOL_TISSUE_MODEL_REDUCED);
    fol_tissue_result q = reduced_of(&p), a = onset(&p);
    cr_assert_eq(q.mode, FOL_MODE_UNIAXIAL_X1, "%s", fol_mode_name(q.mode));
    cr_assert(q.eig_lo > 0.0 && q.eig_hi < 0.0);
    cr_assert(a.eps_xx > q.eps_xx && a.eps_xx < 1.02 * q.eps_xx, "cell %.9f reduced %.9f", a.eps_xx, q.eps_xx);
    /* the reduced model's wave in the reference (kh is the grown film's: k_ref g3 / g1) */
    p.kh = q.kh * q.g[0] / q.g[2];
    double ex, ey;
    cr_assert_eq(fol_tissue_reduced_critical(&p, p.kh, 0.0, &ex, &ey, &e), FOL_OK, "%s", e.msg);
    fol_tissue_result r = onset(&p);
    cr_assert_eq(r.mode, FOL_MODE_UNIAXIAL_X1);
    cr_assert(fabs(r.eps_xx / ex - 1.0) < 5e-4, "cell %.9f reduced %.9f", r.eps_xx, ex);
    cr_assert_float_eq(r.eps_yy, ey, 5e-4 * ey, "eps_yy cell %.9f reduced %.9f", r.eps_yy, ey);
    /* (p.kh moves the X3 mesh's depth and grading a little: 6e-6 here) */
    cr_assert(fabs(ex / q.eps_xx - 1.0) < 1e-4, "the onset of its own wave: %.9f, %.9f", ex, q.eps_xx);
}

/* eps_yy = c eps_xx with c = 2, 4: the plane-strain cell runs its mirror image and reports
 * the wave along X2, as the reduced model on the same X3 mesh does */
static void check_cell_mirror(double c)
{
    fol_tissue_params p = params(10.0, FOL_TISSUE_COMPRESSION);
    p.path = FOL_PATH_RATIO;
    p.path_value = c;
    fol_tissue_result r = onset(&p), q = reduced_of(&p);
    cr_assert_eq(r.model, FOL_TISSUE_MODEL_CELL);
    cr_assert_eq(r.mirrored, 1);
    cr_assert_eq(r.unresolved, 0);
    cr_assert_eq(r.mode, FOL_MODE_UNIAXIAL_X2, "c %g: %s", c, fol_mode_name(r.mode));
    cr_assert_eq(q.mode, FOL_MODE_UNIAXIAL_X2);
    cr_assert_float_eq(r.eps_yy / r.eps_xx, c, 1e-9 * c);
    cr_assert(fabs(r.eps_yy / q.eps_yy - 1.0) < 1e-3, "c %g: cell %.9f reduced %.9f", c, r.eps_yy, q.eps_yy);
    cr_assert(r.kh == 0.0 && fabs(r.rho_h / q.rho_h - 1.0) < 0.02, "c %g: cell (%g, %g), reduced (%g, %g)", c, r.kh,
              r.rho_h, q.kh, q.rho_h);
    cr_assert(fabs(r.eps_xx / r.eps_analytic - 1.0) < 3e-3, "c %g: eps_xx %g analytic %g", c, r.eps_xx, r.eps_analytic);
}

Test(tissue, plane_strain_mirror_eps_ratio_2, .init = init, .fini = fini) { check_cell_mirror(2.0); }
Test(tissue, plane_strain_mirror_eps_ratio_4, .init = init, .fini = fini) { check_cell_mirror(4.0); }

/* Equi-biaxial: every direction ties (the reduced model: checkerboard, tie); the plane-strain
 * cell finds the same onset load but names no mode, as it cannot compare them */
Test(tissue, plane_strain_tie_names_no_mode, .init = init, .fini = fini)
{
    fol_tissue_params p = params(10.0, FOL_TISSUE_COMPRESSION);
    p.path = FOL_PATH_RATIO;
    p.path_value = 1.0;
    fol_tissue_result r = onset(&p), q = reduced_of(&p);
    cr_assert_eq(q.mode, FOL_MODE_CHECKERBOARD);
    cr_assert_eq(q.tie, 1);
    cr_assert_eq(r.unresolved, 1);
    cr_assert_eq(r.mode, -1, "mode %d", r.mode);
    cr_assert(fabs(r.eps_xx / q.eps_xx - 1.0) < 1e-3, "cell %.9f reduced %.9f", r.eps_xx, q.eps_xx);
    /* off the tie the cell names its mode again */
    p.path_value = 0.5;
    r = onset(&p);
    cr_assert_eq(r.unresolved, 0);
    cr_assert_eq(r.mode, FOL_MODE_UNIAXIAL_X1);
}

static int folia(const char *args, char *out, size_t n)
{
    const char *exe = getenv("FOLIA_EXE");
    cr_assert_not_null(exe, "FOLIA_EXE is not set (run through meson test)");
    char cmd[2048];
    snprintf(cmd, sizeof cmd, "%s %s 2>&1", exe, args);
    FILE *p = popen(cmd, "r");
    size_t k = fread(out, 1, n - 1, p);
    out[k] = '\0';
    int st = pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

Test(tissue, command_rejects_bad_input)
{
    char out[8192];
    cr_assert_eq(folia("tissue --mu-ratio 10", out, sizeof out), 2, "%s", out);
    cr_assert(strstr(out, "give exactly one of --eta and --eps-ratio"), "%s", out);
    cr_assert_eq(folia("tissue --mu-ratio 10 --eta 1 --set tissue.nf=0", out, sizeof out), 2, "%s", out);
    cr_assert(strstr(out, "[tissue] nf = '0': out of range; expected an integer in [1, 64]"), "%s", out);
    cr_assert_eq(folia("tissue --mu-ratio 10 --eta 1 --loading swelling", out, sizeof out), 2, "%s", out);
    cr_assert(strstr(out, "'swelling' is not compression, film-growth or bilayer-growth"), "%s", out);
    cr_assert_eq(folia("tissue --mu-ratio 10 --eta 1.5", out, sizeof out), 2, "%s", out);
    cr_assert(strstr(out, "eta = 1.5 is outside (0, 1]"), "%s", out);
}

/* A growth loading's gap to the analytical (compression) onset is labelled the difference
 * between loadings, a compression's the error; the help explains kh, n_neg and the mesh. */
Test(tissue, command_labels_the_gap_to_the_analytical_onset_and_help_explains)
{
    char out[8192];
    const char *mesh = "--set tissue.model=cell --set tissue.nx=8 --set tissue.nf=1 --set tissue.ns=8";
    char args[512];
    snprintf(args, sizeof args, "tissue --mu-ratio 10 --eta 1 --loading film-growth %s", mesh);
    cr_assert_eq(folia(args, out, sizeof out), 0, "%s", out);
    cr_assert(strstr(out, "note: the analytical onset is compression's; under film-growth the ") &&
                  strstr(out, "difference between the loadings, not an error"), "%s", out);
    cr_assert(strstr(out, "n_neg = ") && strstr(out, "mode uniaxial-x1: wave vector along X1"), "%s", out);
    snprintf(args, sizeof args, "tissue --mu-ratio 10 --eta 1 %s", mesh);
    cr_assert_eq(folia(args, out, sizeof out), 0, "%s", out);
    cr_assert(!strstr(out, "between the loadings"), "%s", out);
    cr_assert_eq(folia("help tissue", out, sizeof out), 0, "%s", out);
    cr_assert(strstr(out, "Two kh: the cell's (kh_cell)") && strstr(out, "n_neg: the cell's tangent's negative eigenvalues") &&
                  strstr(out, "The cell's mesh: tissue.nx elements per wavelength") && !strstr(out, "%%"),
              "%s", out);
}

/* A cell's point reports each load step on stderr; once the bracket is found, the steps it
 * says are left are the steps that follow (the bisection halves the bracket to tissue.tol). */
Test(tissue, command_reports_each_load_step_and_the_steps_left)
{
    static char out[32768];
    cr_assert_eq(folia("tissue --mu-ratio 10 --eta 1 --set tissue.model=cell --set tissue.nx=8 --set tissue.nf=1 "
                       "--set tissue.ns=8", out, sizeof out), 0, "%s", out);
    int steps = 0, first_left = -1, after = 0, last_left = -1;
    for (const char *q = out; (q = strstr(q, "folia tissue: load step ")); q++) {
        int k, left;
        const char *on = strstr(q, "onset in t = ["), *eol = strchr(q, '\n');
        cr_assert_eq(sscanf(q, "folia tissue: load step %d:", &k), 1);
        cr_assert_eq(k, ++steps, "load steps reported in order: %s", out);
        if (on && eol && on < eol) {
            const char *a = strstr(on, "about ");
            cr_assert(a && sscanf(a, "about %d steps left", &left) == 1, "%s", out);
            if (first_left < 0)
                first_left = left;
            else
                after++;
            last_left = left;
        }
    }
    cr_assert_gt(steps, 5, "%s", out);
    cr_assert_gt(first_left, 0, "the walk met the onset, then bisected: %s", out);
    cr_assert_eq(last_left, 0, "%s", out);
    cr_assert_eq(after, first_left, "%d steps followed where %d were announced: %s", after, first_left, out);
    cr_assert(strstr(out, "load steps"), "%s", out);
}

/* SIGINT stops a point at once with a message and exit status 130 (one point keeps no
 * checkpoint; a 3-D point takes seconds to minutes, so a user does stop one). */
Test(tissue, command_stops_on_sigint_with_a_message)
{
    char cmd[2048], dir[] = "/tmp/folia_tissue_sig_XXXXXX", path[512];
    cr_assert_not_null(mkdtemp(dir));
    snprintf(cmd, sizeof cmd,
             "cd %s && (%s tissue --mu-ratio 10 --eta 1 --set tissue.model=cell --set tissue.dim=3 --set tissue.nx=8 --set tissue.nf=2 "
             "--set tissue.ns=8 > /dev/null 2> sig.err & pid=$!; sleep 1.5; kill -INT $pid; wait $pid; echo $? > sig.rc)",
             dir, getenv("FOLIA_EXE"));
    cr_assert_eq(system(cmd), 0);
    snprintf(path, sizeof path, "%s/sig.rc", dir);
    FILE *f = fopen(path, "r");
    int rc = -1;
    cr_assert(f && fscanf(f, "%d", &rc) == 1);
    fclose(f);
    char err[1024] = "";
    snprintf(path, sizeof path, "%s/sig.err", dir);
    f = fopen(path, "r");
    size_t n = f ? fread(err, 1, sizeof err - 1, f) : 0;
    err[n] = '\0';
    if (f)
        fclose(f);
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    cr_assert_eq(system(cmd), 0);
    cr_assert_eq(rc, 130, "exit %d: %s", rc, err);
    cr_assert(strstr(err, "folia tissue: interrupted; nothing was saved"), "%s", err);
}

Test(tissue, a_failing_newton_step_says_where_and_writes_no_result)
{
    /* one Newton iteration allowed (a PETSc option through PETSC_OPTIONS): the first
     * load step cannot converge, after four step halvings */
    char out[8192];
    setenv("PETSC_OPTIONS", "-tissue_snes_max_it 1 -tissue_snes_rtol 1e-30 -tissue_snes_atol 1e-300", 1);
    int rc = folia("tissue --mu-ratio 10 --eta 1 --set tissue.model=cell --set tissue.nx=8 --set tissue.ns=8 "
                   "--set tissue.nf=1 --json", out, sizeof out);
    unsetenv("PETSC_OPTIONS");
    cr_assert_eq(rc, 1, "%s", out);
    cr_assert(strstr(out, "Newton did not converge at load step 1") && strstr(out, "after 4 step halvings") &&
                  strstr(out, "SNES DIVERGED_MAX_IT"),
              "%s", out);
    cr_assert(!strstr(out, "eps_xx"), "a failed point printed a result:\n%s", out);
}

Test(tissue, command_json_and_two_ranks_agree)
{
    /* the onset is found by integer (inertia) decisions only: 2 MPI ranks give the
     * same bracket, so the same eps to all printed digits */
    char one[8192], two[8192], cmd[1024];
    const char *args = "tissue --mu-ratio 10 --eta 1 --set tissue.model=cell --set tissue.nx=16 --set tissue.nf=2 "
                       "--set tissue.ns=16 --json";
    cr_assert_eq(folia(args, one, sizeof one), 0, "%s", one);
    const char *exe = getenv("FOLIA_EXE");
    snprintf(cmd, sizeof cmd, "mpirun --oversubscribe -np 2 %s %s 2>&1", exe, args); /* one core is enough */
    FILE *p = popen(cmd, "r");
    size_t k = fread(two, 1, sizeof two - 1, p);
    two[k] = '\0';
    cr_assert_eq(pclose(p), 0, "%s", two);
    const char *keys[] = {"\"eps_xx\"", "\"mode\"", "\"kh\"", "\"dofs\""};
    for (int i = 0; i < 4; i++) {
        const char *a = strstr(one, keys[i]), *b = strstr(two, keys[i]);
        cr_assert(a && b, "%s missing:\n%s\n%s", keys[i], one, two);
        size_t la = strcspn(a, ",}"), lb = strcspn(b, ",}");
        cr_assert(la == lb && !strncmp(a, b, la), "1 rank %.*s, 2 ranks %.*s", (int)la, a, (int)lb, b);
    }
    cr_assert(strstr(two, "\"ranks\": 2"), "%s", two);
    cr_assert(strstr(one, "\"mode\": \"uniaxial-x1\""), "%s", one);
    cr_assert(strstr(one, "\"model\": \"cell\""), "%s", one);
}

Test(tissue, command_takes_the_reduced_model_by_default)
{
    /* the issue's refused point: eps_yy = 2 eps_xx, uniaxial-x2 in milliseconds, and the
     * equi-biaxial tie as the stability stage reports it */
    char out[8192];
    cr_assert_eq(folia("tissue --mu-ratio 10 --eps-ratio 2 --json", out, sizeof out), 0, "%s", out);
    cr_assert(strstr(out, "\"model\": \"reduced\"") && strstr(out, "\"mode\": \"uniaxial-x2\"") &&
                  strstr(out, "\"kh\": 0,"),
              "%s", out);
    cr_assert_eq(folia("tissue --mu-ratio 10 --eps-ratio 1", out, sizeof out), 0, "%s", out);
    cr_assert(strstr(out, "by the reduced model") && strstr(out, "mode = checkerboard (tie"), "%s", out);
    cr_assert_eq(folia("tissue --mu-ratio 10 --eps-ratio 1 --set tissue.model=cell", out, sizeof out), 0, "%s", out);
    cr_assert(strstr(out, "by the cell") && strstr(out, "mode = not named") && strstr(out, "cannot compare"), "%s", out);
    /* under mpirun (no MPI in the reduced model) one rank prints */
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "mpirun --oversubscribe -np 2 %s tissue --mu-ratio 10 --eps-ratio 2 --json 2>&1",
             getenv("FOLIA_EXE"));
    FILE *p = popen(cmd, "r");
    size_t k = fread(out, 1, sizeof out - 1, p);
    out[k] = '\0';
    cr_assert_eq(pclose(p), 0, "%s", out);
    const char *first = strstr(out, "\"model\"");
    cr_assert(first && !strstr(first + 1, "\"model\""), "not one result:\n%s", out);
}

Test(tissue, hdf5_calls_bind_to_the_serial_library)
{
    /* libpetsc needs libhdf5_openmpi; folia's own H5 calls must reach the serial one */
    Dl_info info;
    cr_assert_neq(dladdr((void *)H5Fcreate, &info), 0);
    cr_assert(strstr(info.dli_fname, "serial") && !strstr(info.dli_fname, "openmpi"), "H5Fcreate from %s",
              info.dli_fname);
    /* and the folia executable names the serial library itself, ahead of PETSc's */
    char out[8192], cmd[1024];
    snprintf(cmd, sizeof cmd, "readelf -d %s | grep NEEDED", getenv("FOLIA_EXE"));
    FILE *p = popen(cmd, "r");
    size_t k = fread(out, 1, sizeof out - 1, p);
    out[k] = '\0';
    pclose(p);
    const char *ser = strstr(out, "libhdf5_serial.so"), *pet = strstr(out, "libpetsc");
    cr_assert(ser, "folia does not link libhdf5_serial directly:\n%s", out);
    cr_assert(!strstr(out, "libhdf5_openmpi"), "folia links libhdf5_openmpi directly:\n%s", out);
    cr_assert(!pet || ser < pet, "libhdf5_serial must come before libpetsc:\n%s", out);
}
