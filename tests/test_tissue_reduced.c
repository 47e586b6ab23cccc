/* Tests of the reduced tissue model (src/tissue/tissue_reduced.c) and of its banded
 * linear algebra.  References independent of the code under test: the analytical onset of
 * the stability stage (appendix A.2: the incompressible half-space determinant, no mesh),
 * the closed-form spectrum of the 1-D Laplacian, the symmetry X1 <-> X2 of the problem,
 * and the isotropy of an equi-biaxial prestate.  The plane-strain cell's convergence to
 * the reduced model is in tests/test_tissue.c (it needs PETSc). */
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "core/linalg.h"
#include "folia/params.h"
#include "folia/stability.h"
#include "folia/tissue.h"

/* tridiag(-1, 2, -1) of order n, upper band storage kd = 1 (padded to kd = 3) */
static void laplacian(int n, int kd, double *ab)
{
    memset(ab, 0, (size_t)(kd + 1) * n * sizeof *ab);
    for (int j = 0; j < n; j++) {
        ab[kd + j * (kd + 1)] = 2.0;
        if (j > 0)
            ab[kd - 1 + j * (kd + 1)] = -1.0;
    }
}

Test(tissue_reduced, band_eigmin_and_det_match_the_laplacian)
{
    const int n = 40, kd = 3;
    double ab[4 * 40], lam, logabs;
    int sign;
    fol_error e;
    laplacian(n, kd, ab);
    cr_assert_eq(fol_sym_band_eigmin_colmajor(n, kd, ab, kd + 1, &lam, &e), FOL_OK, "%s", e.msg);
    cr_assert_float_eq(lam, 2.0 - 2.0 * cos(M_PI / (n + 1)), 1e-13);
    /* det = n + 1, the diagonal's product 2^n */
    cr_assert_eq(fol_sym_band_det_colmajor(n, kd, ab, kd + 1, &sign, &logabs, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(sign, 1);
    cr_assert_float_eq(logabs, log(n + 1.0) - n * log(2.0), 1e-11);
    /* shifted past its two smallest eigenvalues: two negative ones, det > 0; past one: < 0 */
    double l2 = 2.0 - 2.0 * cos(2.0 * M_PI / (n + 1));
    for (int j = 0; j < n; j++)
        ab[kd + j * (kd + 1)] -= 0.5 * (lam + l2);
    cr_assert_eq(fol_sym_band_det_colmajor(n, kd, ab, kd + 1, &sign, &logabs, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(sign, -1);
    cr_assert_eq(fol_sym_band_eigmin_colmajor(n, kd, ab, kd + 1, &lam, &e), FOL_OK, "%s", e.msg);
    cr_assert_float_eq(lam, 0.5 * (2.0 - 2.0 * cos(M_PI / (n + 1)) - l2), 1e-13);
    cr_assert_eq(fol_sym_band_det_colmajor(n, n, ab, kd + 1, &sign, &logabs, &e), FOL_EINPUT);
}

static fol_tissue_params params(double mu_ratio, double eps_ratio)
{
    fol_tissue_params p;
    fol_tissue_defaults(&p);
    p.mu_ratio = mu_ratio;
    p.path = FOL_PATH_RATIO;
    p.path_value = eps_ratio;
    return p;
}

static fol_tissue_result reduced(const fol_tissue_params *p)
{
    fol_tissue_result r;
    fol_error e;
    cr_assert_eq(fol_tissue_reduced_onset(p, &r, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(r.model, FOL_TISSUE_MODEL_REDUCED);
    /* the bracket: the determinant's sign change is an eigenvalue crossing zero */
    cr_assert(r.eig_lo > 0.0 && r.eig_hi < 0.0, "eig %g .. %g", r.eig_lo, r.eig_hi);
    return r;
}

/* Against the analytical stage (incompressible, half-space) at the default X3 mesh: the
 * FE onset is a little late (a conforming discretisation is stiff), within 0.25 %, with
 * the analytical wave number within 1 %; and it converges as X3 is refined, down to the
 * nu = 0.4999 floor (doc/tissue.md). */
static void check_analytic(double mu, double tol)
{
    fol_tissue_params p = params(mu, 0.0);
    fol_tissue_result r = reduced(&p);
    double rel = r.eps_xx / r.eps_analytic - 1.0;
    cr_assert(rel > -2e-4 && rel < tol, "mu %g: eps %.8f analytic %.8f (%+.3e)", mu, r.eps_xx, r.eps_analytic, rel);
    cr_assert_eq(r.mode, FOL_MODE_UNIAXIAL_X1, "mu %g: mode %s", mu, fol_mode_name(r.mode));
    cr_assert_eq(r.tie, 0);
    if (mu > 1.0) /* Biot's limit: every kh is critical */
        cr_assert(fabs(r.kh / r.kh_analytic - 1.0) < 0.01, "mu %g: kh %g analytic %g", mu, r.kh, r.kh_analytic);
    p.nf *= 2;
    p.ns *= 2;
    fol_tissue_result f = reduced(&p);
    double relf = f.eps_xx / f.eps_analytic - 1.0;
    cr_assert(fabs(relf) < fabs(rel) || fabs(relf) < 2e-4, "mu %g: refined %+.3e, default %+.3e", mu, relf, rel);
}

Test(tissue_reduced, analytic_mu1) { check_analytic(1.0, 2.5e-3); }
Test(tissue_reduced, analytic_mu10) { check_analytic(10.0, 2.5e-3); }
Test(tissue_reduced, analytic_mu100) { check_analytic(100.0, 2.5e-3); }
Test(tissue_reduced, analytic_mu1000) { check_analytic(1000.0, 2.5e-3); }

/* eps_yy = c eps_xx with c = 2, 4 is the mirror of c = 1/2, 1/4: the same onset with the
 * axes swapped, along X2 (uniaxial-x2), and the analytical one */
static void check_mirror(double c)
{
    fol_tissue_params p = params(10.0, c), q = params(10.0, 1.0 / c);
    fol_tissue_result r = reduced(&p), m = reduced(&q);
    cr_assert_eq(r.mode, FOL_MODE_UNIAXIAL_X2, "c %g: mode %s", c, fol_mode_name(r.mode));
    cr_assert_eq(m.mode, FOL_MODE_UNIAXIAL_X1, "1/c: mode %s", fol_mode_name(m.mode));
    cr_assert_float_eq(r.eps_yy, m.eps_xx, 1e-6 * m.eps_xx, "c %g: %.9f vs %.9f", c, r.eps_yy, m.eps_xx);
    cr_assert_float_eq(r.eps_xx, m.eps_yy, 1e-6 * m.eps_xx);
    cr_assert_float_eq(r.rho_h, m.kh, 1e-3 * m.kh);
    cr_assert_eq(r.kh, 0.0);
    cr_assert(fabs(r.eps_yy / r.eps_analytic / c - 1.0) < 2.5e-3, "c %g: eps_yy %g, analytic eps_xx %g", c, r.eps_yy,
              r.eps_analytic);
}

Test(tissue_reduced, mirror_eps_ratio_2) { check_mirror(2.0); }
Test(tissue_reduced, mirror_eps_ratio_4) { check_mirror(4.0); }

/* Equi-biaxial: every direction of one |k| is critical at the same load (the prestate is
 * isotropic in the plane), so the search reports the tie as a checkerboard, as the
 * stability stage does; the fixed-wave onsets along X1, X2 and the diagonal agree. */
Test(tissue_reduced, equibiaxial_tie_is_a_checkerboard)
{
    fol_tissue_params p = params(10.0, 1.0);
    fol_tissue_result r = reduced(&p);
    cr_assert_eq(r.mode, FOL_MODE_CHECKERBOARD, "mode %s", fol_mode_name(r.mode));
    cr_assert_eq(r.tie, 1);
    cr_assert_float_eq(r.kh, r.rho_h, 1e-12);
    cr_assert_eq(r.mode_analytic, FOL_MODE_CHECKERBOARD);
    double k = hypot(r.kh, r.rho_h), e1, e2, ed, y;
    fol_error e;
    cr_assert_eq(fol_tissue_reduced_critical(&p, k, 0.0, &e1, &y, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(fol_tissue_reduced_critical(&p, 0.0, k, &e2, &y, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(fol_tissue_reduced_critical(&p, k * M_SQRT1_2, k * M_SQRT1_2, &ed, &y, &e), FOL_OK, "%s", e.msg);
    cr_assert_float_eq(e1, ed, 1e-7 * ed, "X1 %.10f diagonal %.10f", e1, ed);
    cr_assert_float_eq(e2, ed, 1e-7 * ed, "X2 %.10f diagonal %.10f", e2, ed);
    cr_assert_float_eq(r.eps_xx, ed, 1e-6 * ed);
    /* off the diagonal the tie breaks: a uniaxial mode, no tie */
    p.path_value = 0.9;
    fol_tissue_result u = reduced(&p);
    cr_assert_eq(u.mode, FOL_MODE_UNIAXIAL_X1, "c 0.9: mode %s", fol_mode_name(u.mode));
    cr_assert_eq(u.tie, 0);
}

/* Film-and-substrate growth without growth along X3 is compression of the grown bilayer:
 * both layers carry the elastic stretch 1/g, the film is still h thick, so the onset's
 * equivalent strains and its wave number in the grown film are compression's. */
Test(tissue_reduced, bilayer_growth_is_compression)
{
    fol_tissue_params p = params(10.0, 0.5), q = p;
    q.loading = FOL_TISSUE_BILAYER_GROWTH;
    fol_tissue_result c = reduced(&p), g = reduced(&q);
    cr_assert_float_eq(g.eps_xx, c.eps_xx, 1e-6 * c.eps_xx, "growth %.9f compression %.9f", g.eps_xx, c.eps_xx);
    cr_assert_float_eq(g.kh, c.kh, 1e-3 * c.kh, "growth kh %g, compression kh %g", g.kh, c.kh);
    q.loading = FOL_TISSUE_FILM_GROWTH;
    q.e3_growth = 1;
    fol_tissue_result f = reduced(&q);
    cr_assert(f.eps_xx > 0.0 && f.eps_xx < 0.5 && f.mode == FOL_MODE_UNIAXIAL_X1, "film growth %g %s", f.eps_xx,
              fol_mode_name(f.mode));
}

/* The cylinder's 3-D segment, one (arc, axial) wave at a time: under a growth along the
 * axis larger than around (F^g = (1.05, 1.3, 1) on its path) the axisymmetric axial waves
 * come first (uniaxial-x2, no arc wave), and as the radius grows the onset tends to the
 * flat box's under the same growth (an independent path: the flat model's Fourier
 * stiffness, no curvature terms): measured +2.3 %, +0.28 %, +0.014 % at R = 30, 100, 1000 h,
 * the axial wave within 0.03 % at 1000 h.  (The cross-section against the ring cell:
 * tests/test_tissue_curved.c.) */
Test(tissue_reduced, segment_tends_to_the_flat_box)
{
    fol_tissue_params p;
    fol_tissue_defaults(&p);
    p.mu_ratio = 10.0;
    p.loading = FOL_TISSUE_FILM_GROWTH;
    p.g1 = 1.05;
    p.g2 = 1.3;
    p.g3 = 1.0;
    p.dim = 3;
    p.nf = 2;
    p.ns = 4;
    fol_tissue_result flat = reduced(&p);
    cr_assert_eq(flat.mode, FOL_MODE_UNIAXIAL_X2, "%s", fol_mode_name(flat.mode));
    p.geometry = FOL_TISSUE_CYLINDER;
    const double R[3] = {30.0, 100.0, 1000.0};
    double prev = INFINITY;
    for (int k = 0; k < 3; k++) {
        p.radius = R[k];
        fol_tissue_result s = reduced(&p);
        cr_assert_eq(s.mode, FOL_MODE_UNIAXIAL_X2, "R %g: %s", R[k], fol_mode_name(s.mode));
        cr_assert_eq(s.wave_m, 0);
        double rel = s.eps_yy / flat.eps_yy - 1.0;
        cr_assert(rel > 0 && rel < 0.3 * prev, "R %g: segment %.9f flat %.9f (%+.3e, before %+.3e)", R[k], s.eps_yy,
                  flat.eps_yy, rel, prev);
        prev = rel;
        if (k == 2)
            cr_assert(fabs(s.rho_h / flat.rho_h - 1.0) < 2e-3, "rho_h %g flat %g", s.rho_h, flat.rho_h);
    }
    cr_assert(prev < 3e-4, "R 1000: %+.3e", prev);
}

/* (the cross-section's reduced model against the ring cell: tests/test_tissue_curved.c) */
Test(tissue_reduced, rejects_what_it_cannot_answer)
{
    fol_tissue_params p = params(10.0, 0.5);
    fol_tissue_result r;
    fol_error e;
    p.dim = 2;
    p.loading = FOL_TISSUE_COMPRESSION; /* the cylinder takes a growth loading */
    p.geometry = FOL_TISSUE_CYLINDER;
    cr_assert_eq(fol_tissue_reduced_onset(&p, &r, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "cylinder"), "%s", e.msg);
}
