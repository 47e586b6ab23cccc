/* Tests of the curved tissue domain (Fig 9d) and the post-buckling continuation.
 * References independent of the code under test: finite differences of the curved
 * element's energy and residual, the exact stress-free state of a uniformly grown ring
 * (a scaling), the flat cell's onset as the radius grows, and the pitchfork's amplitude
 * law past the onset.  Coarse meshes (16/2/16): these are limits and identities. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include "folia/params.h"
#include "tissue/spline.h"
#include "folia/stability.h"
#include "folia/tissue.h"
#include "tissue/tissue_cell.h"
#include "tissue/tissue_curved.h"

static void init(void)
{
    fol_error e;
    cr_assert_eq(fol_tissue_init(&e), FOL_OK, "%s", e.msg);
}

static void fini(void) { fol_tissue_finalize(); }

static fol_tissue_params coarse(int loading, int geometry, double radius)
{
    fol_tissue_params p;
    fol_tissue_defaults(&p);
    p.loading = loading;
    p.nx = 16;
    p.nf = 2;
    p.ns = 16;
    p.geometry = geometry;
    p.radius = radius;
    return p;
}

static fol_tissue_result onset(const fol_tissue_params *p)
{
    fol_tissue_result r;
    fol_error e;
    cr_assert_eq(fol_tissue_onset(p, &r, &e), FOL_OK, "%s", e.msg);
    return r;
}

/* ---- the curved element: tangent and residual against finite differences ------------- */

/* the 3 x 3 rule of element (0, ez) of a small curved patch (R = 6: strongly curved) */
static void curved_points(int ez, int n, fol_tissue_cqp *q)
{
    fol_spline sx, sz;
    fol_error e;
    const double z[] = {-2.0, -1.0, 0.0, 0.5, 1.0};
    const int mult[] = {1, 1, 2, 1, 1};
    cr_assert_eq(fol_spline_periodic(&sx, 2, 3.0, 6, &e), FOL_OK);
    cr_assert_eq(fol_spline_open(&sz, 2, z, mult, 5, &e), FOL_OK);
    fol_tissue_arc g = {.R = 6.0, .Rm = 5.5};
    fol_tissue_curved_rule(&g, &sx, NULL, &sz, ez, n, q);
    fol_spline_free(&sx);
    fol_spline_free(&sz);
}

Test(tissue_curved, element_residual_and_tangent_are_derivatives)
{
    const int nb = 9, n = 18;
    fol_tissue_cqp qs[9], qb[4];
    curved_points(2, 3, qs);
    curved_points(2, 2, qb);
    fol_tissue_mat m = {.mu = 3.0, .lam = 40.0, .g = {1.2, 1.1}, .g_out = 0.9, .f_out = 0.95};
    double u[18], R[18] = {0}, K[18 * 18] = {0};
    srand(7);
    for (int i = 0; i < n; i++)
        u[i] = 0.05 * ((double)rand() / RAND_MAX - 0.5);
    cr_assert_eq(fol_tissue_curved_element(2, nb, u, &m, qs, 9, qb, 4, NULL, R, K), 0);
    const double h = 1e-6;
    for (int j = 0; j < n; j++) {
        double up[18], um[18], Wp = 0, Wm = 0, Rp[18] = {0}, Rm[18] = {0};
        memcpy(up, u, sizeof up);
        memcpy(um, u, sizeof um);
        up[j] += h;
        um[j] -= h;
        cr_assert_eq(fol_tissue_curved_element(2, nb, up, &m, qs, 9, qb, 4, &Wp, Rp, NULL), 0);
        cr_assert_eq(fol_tissue_curved_element(2, nb, um, &m, qs, 9, qb, 4, &Wm, Rm, NULL), 0);
        double fd = (Wp - Wm) / (2 * h);
        cr_assert(fabs(fd - R[j]) < 1e-6 * (1.0 + fabs(R[j])), "R[%d] = %.10g, FD %.10g", j, R[j], fd);
        for (int i = 0; i < n; i++) {
            double kd = (Rp[i] - Rm[i]) / (2 * h);
            cr_assert(fabs(kd - K[i * n + j]) < 1e-5 * (1.0 + fabs(K[i * n + j])), "K[%d][%d] = %.10g, FD %.10g", i,
                      j, K[i * n + j], kd);
            cr_assert(fabs(K[i * n + j] - K[j * n + i]) < 1e-9 * (1.0 + fabs(K[i * n + j])), "K not symmetric");
        }
    }
}

/* the 3 x 3 x 3 rule of element (0, 0, 2) of a small 3-D segment, the axis periodic */
Test(tissue_curved, segment_element_residual_and_tangent_are_derivatives)
{
    enum { NB = 27, NE = 81 };
    fol_spline sx, sy, sz;
    fol_error e;
    const double z[] = {-2.0, -1.0, 0.0, 0.5, 1.0};
    const int mult[] = {1, 1, 2, 1, 1};
    cr_assert_eq(fol_spline_periodic(&sx, 2, 3.0, 6, &e), FOL_OK);
    cr_assert_eq(fol_spline_periodic(&sy, 2, 2.0, 4, &e), FOL_OK);
    cr_assert_eq(fol_spline_open(&sz, 2, z, mult, 5, &e), FOL_OK);
    fol_tissue_arc g = {.R = 6.0, .Rm = 5.5};
    static fol_tissue_cqp qs[27], qb[8];
    fol_tissue_curved_rule(&g, &sx, &sy, &sz, 2, 3, qs);
    fol_tissue_curved_rule(&g, &sx, &sy, &sz, 2, 2, qb);
    fol_spline_free(&sx);
    fol_spline_free(&sy);
    fol_spline_free(&sz);
    fol_tissue_mat m = {.mu = 3.0, .lam = 40.0, .g = {1.2, 1.05, 1.1}};
    static double u[NE], R[NE], K[NE * NE], up[NE], um[NE], Rp[NE], Rm[NE];
    memset(R, 0, sizeof R);
    memset(K, 0, sizeof K);
    srand(11);
    for (int i = 0; i < NE; i++)
        u[i] = 0.05 * ((double)rand() / RAND_MAX - 0.5);
    cr_assert_eq(fol_tissue_curved_element(3, NB, u, &m, qs, 27, qb, 8, NULL, R, K), 0);
    const double h = 1e-6;
    for (int j = 0; j < NE; j++) {
        double Wp = 0, Wm = 0;
        memcpy(up, u, sizeof up);
        memcpy(um, u, sizeof um);
        memset(Rp, 0, sizeof Rp);
        memset(Rm, 0, sizeof Rm);
        up[j] += h;
        um[j] -= h;
        cr_assert_eq(fol_tissue_curved_element(3, NB, up, &m, qs, 27, qb, 8, &Wp, Rp, NULL), 0);
        cr_assert_eq(fol_tissue_curved_element(3, NB, um, &m, qs, 27, qb, 8, &Wm, Rm, NULL), 0);
        double fd = (Wp - Wm) / (2 * h);
        cr_assert(fabs(fd - R[j]) < 1e-6 * (1.0 + fabs(R[j])), "R[%d] = %.10g, FD %.10g", j, R[j], fd);
        for (int i = 0; i < NE; i++) {
            double kd = (Rp[i] - Rm[i]) / (2 * h);
            cr_assert(fabs(kd - K[i * NE + j]) < 1e-5 * (1.0 + fabs(K[i * NE + j])), "K[%d][%d] = %.10g, FD %.10g",
                      i, j, K[i * NE + j], kd);
        }
    }
}

/* the rule integrates the annulus sector's area r dr dtheta exactly */
Test(tissue_curved, rule_measures_the_sector)
{
    fol_tissue_cqp q[9];
    double area = 0.0;
    for (int ez = 0; ez < 4; ez++) { /* the four z elements of [-2, 1] */
        curved_points(ez, 3, q);
        for (int g = 0; g < 9; g++)
            area += q[g].w;
    }
    /* one xi element of 6 spans 0.5 of arc length on R_m = 5.5; r from 3 to 6 */
    const double dth = 0.5 / 5.5, exact = 0.5 * dth * (36.0 - 9.0);
    cr_assert(fabs(area - exact) < 1e-12 * exact, "area %.15g, exact %.15g", area, exact);
}

/* ---- the uniformly grown ring is stress-free at its scaled state ----------------------- */

/* the residual's 2-norm at u_theta = ut_scale r, u_r = ur_scale r, r = R - 1 + z
 * (Greville abscissae z of the radial coefficients: the space holds r exactly), leaving
 * out the clamped bottom's rows (the ring is not scaled there) */
static double ring_residual(cell *c, double t, double ut_scale, double ur_scale)
{
    Vec X, F;
    PetscScalar ***x, ***f;
    PetscInt i0, j0, ni, nj;
    cr_assert_eq(DMCreateGlobalVector(c->da, &X), 0);
    cr_assert_eq(VecDuplicate(X, &F), 0);
    cr_assert_eq(DMDAGetCorners(c->da, &i0, &j0, NULL, &ni, &nj, NULL), 0);
    cr_assert_eq(DMDAVecGetArrayDOF(c->da, X, &x), 0);
    for (PetscInt j = j0; j < j0 + nj; j++) {
        double zg = 0.0;
        for (int k = 1; k <= c->p; k++)
            zg += c->sz.U[j + k] / c->p;
        for (PetscInt i = i0; i < i0 + ni; i++) {
            x[j][i][0] = ut_scale * (c->arc.R - 1.0 + zg);
            x[j][i][1] = ur_scale * (c->arc.R - 1.0 + zg);
        }
    }
    cr_assert_eq(DMDAVecRestoreArrayDOF(c->da, X, &x), 0);
    tissue_set_load(c, t);
    cr_assert_eq(tissue_form(c, X, F, NULL), 0);
    cr_assert_eq(c->domain_error, 0);
    cr_assert_eq(DMDAVecGetArrayDOF(c->da, F, &f), 0);
    double r2 = 0.0;
    for (PetscInt j = j0; j < j0 + nj; j++)
        for (PetscInt i = i0; i < i0 + ni; i++)
            if (j > 0)
                r2 += f[j][i][0] * f[j][i][0] + f[j][i][1] * f[j][i][1];
    cr_assert_eq(DMDAVecRestoreArrayDOF(c->da, F, &f), 0);
    VecDestroy(&X);
    VecDestroy(&F);
    return sqrt(r2);
}

Test(tissue_curved, uniformly_grown_ring_is_stress_free_when_scaled_and_rotated, .init = init, .fini = fini)
{
    fol_tissue_params p = coarse(FOL_TISSUE_BILAYER_GROWTH, FOL_TISSUE_CYLINDER, 8.0);
    p.g1 = 1.2; /* in-plane isotropic growth of film and core: F^g = diag(g, 1, g) */
    p.g2 = 1.0;
    p.g3 = 1.2;
    p.angle = 1.0;
    cell c;
    search s = {0};
    fol_tissue_result out;
    fol_error e;
    cr_assert_eq(tissue_build(&p, &out, &c, &e), FOL_OK, "%s", e.msg);
    const double t = 0.1, g = 1.0 / (1.0 - t); /* g1(t) = g3(t) = 1/(1 - t) */
    const double r_exact = ring_residual(&c, t, 0.0, g - 1.0), r_zero = ring_residual(&c, t, 0.0, 0.0);
    const double r_near = ring_residual(&c, t, 0.0, 1.001 * (g - 1.0));
    /* film growth alone is not stress-free at any scaling */
    p.loading = FOL_TISSUE_FILM_GROWTH;
    const double r_film = ring_residual(&c, t, 0.0, g - 1.0);
    /* a rigid rotation by alpha: u = r (e_r(theta + alpha) - e_r(theta)), so u_theta =
     * r sin alpha, u_r = r (cos alpha - 1) (objectivity, and the frame of each point) */
    p.loading = FOL_TISSUE_BILAYER_GROWTH;
    const double al = 0.3, r_rot = ring_residual(&c, t, g * sin(al), g * cos(al) - 1.0);
    const double r_shear = ring_residual(&c, t, g * sin(al), g - 1.0);
    tissue_close(&c, &s);
    cr_log_info("ring residual: rotated by 0.3 and scaled %.3g, sheared %.3g\n", r_rot, r_shear);
    cr_assert(r_rot < 1e-10 * r_zero && r_shear > 1e-2 * r_zero, "rotated %g, sheared %g", r_rot, r_shear);
    cr_log_info("ring residual: scaled %.3g, unscaled %.3g, 0.1 %% off %.3g, film only %.3g\n", r_exact, r_zero, r_near,
                r_film);
    cr_assert(r_zero > 1.0, "the grown, unscaled ring carries stress: %g", r_zero);
    cr_assert(r_exact < 1e-10 * r_zero, "the scaled ring is stress-free: |r| = %g (unscaled %g)", r_exact, r_zero);
    cr_assert(r_near > 1e-4 * r_zero && r_film > 1e-2 * r_zero, "the check can fail: %g, %g", r_near, r_film);
}

/* ---- the curved onset tends to the flat cell's as R / h grows -------------------------- */

Test(tissue_curved, onset_tends_to_the_flat_cell, .init = init, .fini = fini)
{
    fol_tissue_params flat = coarse(FOL_TISSUE_FILM_GROWTH, FOL_TISSUE_BOX, 50.0);
    const double e_flat = onset(&flat).eps_xx;
    const double R[] = {50.0, 200.0, 1000.0};
    double d[3];
    for (int i = 0; i < 3; i++) {
        fol_tissue_params p = coarse(FOL_TISSUE_FILM_GROWTH, FOL_TISSUE_CYLINDER, R[i]);
        fol_tissue_result r = onset(&p);
        d[i] = r.eps_xx / e_flat - 1.0;
        cr_log_info("R = %g h: eps_xx %.7f (flat %.7f, %+.3f %%), m = %d\n", R[i], r.eps_xx, e_flat, 100 * d[i],
                    r.wave_m);
        cr_assert_eq(r.wave_m, 1);
        cr_assert_eq(r.mode, FOL_MODE_UNIAXIAL_X1);
    }
    /* the curvature's effect falls like h / R (the core's depth over its radius) */
    cr_assert(fabs(d[1]) < 0.4 * fabs(d[0]) && fabs(d[2]) < 0.4 * fabs(d[1]), "%g %g %g", d[0], d[1], d[2]);
    cr_assert(fabs(d[2]) < 2e-3, "R = 1000 h within 0.2 %% of the flat onset: %g", d[2]);
}

/* ---- post-buckling: a supercritical pitchfork in the flat cell -------------------------- */

typedef struct frames {
    int n;
    double top_amp[32];
} frames;

/* the frame's deformed top row: (max - min) / 2 of x3 (the box's fundamental top is flat) */
static int count_frame(void *ctx, const fol_tissue_post_step *st, const fol_tissue_frame *fr, fol_error *err)
{
    (void)st;
    (void)err;
    frames *f = ctx;
    const double *top = &fr->x[(fr->s3 - 1) * fr->s1 * 2];
    double lo = INFINITY, hi = -INFINITY;
    for (int i = 0; i < fr->s1; i++) {
        lo = fmin(lo, top[2 * i + 1]);
        hi = fmax(hi, top[2 * i + 1]);
    }
    if (f->n < 32)
        f->top_amp[f->n] = 0.5 * (hi - lo);
    f->n++;
    return 0;
}

Test(tissue_curved, flat_postbuckling_is_a_supercritical_pitchfork, .init = init, .fini = fini)
{
    fol_tissue_params p = coarse(FOL_TISSUE_COMPRESSION, FOL_TISSUE_BOX, 50.0);
    enum { N = 13 };
    fol_tissue_post_step st[N];
    fol_tissue_result r;
    fol_error e;
    frames f = {0};
    cr_assert_eq(fol_tissue_postbuckle(&p, 0.9, 1.2, N, 5e-3, &r, st, count_frame, &f, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(f.n, N, "a frame per step");
    for (int k = 0; k < N; k++) {
        cr_log_info("t/t_c %.4f  A %.5f  A^2 %.6f  newton %d  n_neg %d  frame A %.5f\n", st[k].factor,
                    st[k].amplitude, st[k].amplitude * st[k].amplitude, st[k].newton_its, st[k].n_neg, f.top_amp[k]);
        cr_assert(st[k].newton_its >= 1 && st[k].newton_its <= 30, "step %d: %d Newton iterations", k,
                  st[k].newton_its);
        /* the frame's deformed top, sampled elsewhere, has the same amplitude */
        cr_assert(fabs(f.top_amp[k] / st[k].amplitude - 1.0) < 0.02, "step %d: frame %g, step %g", k, f.top_amp[k],
                  st[k].amplitude);
        if (k > 0)
            cr_assert(st[k].amplitude > st[k - 1].amplitude, "the amplitude grows monotonically (step %d)", k);
        /* supercritical: the path stays stable through the onset (the fundamental branch
         * past t_c has a cos/sin pair of negative eigenvalues) */
        cr_assert_eq(st[k].n_neg, 0, "step %d (t/t_c %g): %d negative eigenvalues", k, st[k].factor, st[k].n_neg);
    }
    /* the imperfection deflects the first state by about its amplitude */
    cr_assert(fabs(st[0].amplitude / 5e-3 - 1.0) < 0.2, "A(0.9 t_c) = %g", st[0].amplitude);
    /* past the onset A^2 is linear in the load (A ~ sqrt(t - t_c)): equal increments from
     * 1.05 t_c on, and the line through them meets A = 0 near t_c */
    int k0 = 0;
    while (st[k0].factor < 1.05 - 1e-9)
        k0++;
    const double d0 = st[k0 + 1].amplitude * st[k0 + 1].amplitude - st[k0].amplitude * st[k0].amplitude;
    for (int k = k0 + 1; k < N - 1; k++) {
        double dk = st[k + 1].amplitude * st[k + 1].amplitude - st[k].amplitude * st[k].amplitude;
        cr_assert(fabs(dk / d0 - 1.0) < 0.1, "A^2 increments %g against %g at step %d", dk, d0, k);
    }
    const double slope = (st[N - 1].amplitude * st[N - 1].amplitude - st[k0].amplitude * st[k0].amplitude) /
                         (st[N - 1].factor - st[k0].factor);
    const double t0 = st[N - 1].factor - st[N - 1].amplitude * st[N - 1].amplitude / slope;
    cr_log_info("A^2 = %.4f (t/t_c - %.4f)\n", slope, t0);
    cr_assert(fabs(t0 - 1.0) < 0.03, "A^2 extrapolates to zero at %g t_c", t0);
}

/* ---- amplitude control (tissue.post_control = amplitude) -------------------------------- */

/* the last step's amplitude of a load-controlled run from 0.9 t_c to `to` t_c in n steps */
static double load_path_end(fol_tissue_params p, double to, int n)
{
    fol_tissue_post_step st[16];
    fol_tissue_result r;
    fol_error e;
    p.post_control = FOL_TISSUE_POST_LOAD;
    cr_assert_eq(fol_tissue_postbuckle(&p, 0.9, to, n, 5e-3, &r, st, NULL, NULL, &e), FOL_OK, "to %g: %s", to, e.msg);
    return st[n - 1].amplitude;
}

/* cubic Lagrange interpolation of y(x) through the four of n points nearest x */
static double cubic(const double *x, const double *y, int n, double at)
{
    int i = 0;
    while (i < n - 1 && x[i + 1] < at)
        i++;
    i = i < 1 ? 0 : i > n - 3 ? n - 4 : i - 1;
    double s = 0.0;
    for (int j = i; j < i + 4; j++) {
        double l = 1.0;
        for (int m = i; m < i + 4; m++)
            l *= m == j ? 1.0 : (at - x[m]) / (x[j] - x[m]);
        s += l * y[j];
    }
    return s;
}

Test(tissue_curved, amplitude_control_passes_through_the_load_controlled_path, .init = init, .fini = fini)
{
    /* the same equilibria (same imperfection force), parametrised differently: where the
     * amplitude-controlled path lands on a load, a load-controlled run to that load has
     * the same state, to Newton's tolerance */
    fol_tissue_params p = coarse(FOL_TISSUE_COMPRESSION, FOL_TISSUE_BOX, 50.0);
    enum { N = 13 };
    fol_tissue_post_step la[N], am[N];
    fol_tissue_result r;
    fol_error e;
    cr_assert_eq(fol_tissue_postbuckle(&p, 0.9, 1.2, N, 5e-3, &r, la, NULL, NULL, &e), FOL_OK, "%s", e.msg);
    p.post_control = FOL_TISSUE_POST_AMPLITUDE;
    cr_assert_eq(fol_tissue_postbuckle(&p, 0.9, 1.2, N, 5e-3, &r, am, NULL, NULL, &e), FOL_OK, "%s", e.msg);
    double lt[N], lA[N];
    for (int k = 0; k < N; k++) {
        lt[k] = la[k].factor, lA[k] = la[k].amplitude;
        cr_log_info("load t/t_c %.5f A %.6f (%d its) | amplitude t/t_c %.5f A %.6f (%d its) n_neg %d\n", la[k].factor,
                    la[k].amplitude, la[k].newton_its, am[k].factor, am[k].amplitude, am[k].newton_its, am[k].n_neg);
        cr_assert(isfinite(am[k].t) && am[k].n_neg == 0, "step %d", k);
        if (k > 0)
            cr_assert(am[k].amplitude > am[k - 1].amplitude, "amplitude grows (step %d)", k);
    }
    /* the first state is the same start, the last lands on post_to t_c */
    cr_assert_eq(am[0].amplitude, la[0].amplitude);
    cr_assert(fabs(am[N - 1].factor - 1.2) < 1e-8, "last load %.10g t_c", am[N - 1].factor);
    cr_assert(fabs(am[N - 1].amplitude / la[N - 1].amplitude - 1.0) < 1e-6, "A(1.2 t_c) %.8g against %.8g",
              am[N - 1].amplitude, la[N - 1].amplitude);
    /* two steps next to the onset, each against a load-controlled run to its load */
    for (int k = 3; k <= 4; k++) {
        const double a = load_path_end(p, am[k].factor, 5);
        cr_assert(fabs(a / am[k].amplitude - 1.0) < 1e-6, "t/t_c %.6f: A %.8g (amplitude) against %.8g (load)",
                  am[k].factor, am[k].amplitude, a);
    }
    /* past 1.03 t_c the load path's cubic interpolation is good to 1e-4 (measured 2e-5 .. 1e-4) */
    for (int k = 1; k < N - 1; k++)
        if (am[k].factor > 1.03) {
            const double a = cubic(lt, lA, N, am[k].factor);
            cr_assert(fabs(a / am[k].amplitude - 1.0) < 3e-4, "t/t_c %.5f: %.6f against %.6f", am[k].factor,
                      am[k].amplitude, a);
        }
}

Test(tissue_curved, amplitude_control_stays_on_the_buckled_branch, .init = init, .fini = fini)
{
    /* plain film growth on the sector at R = 30 h: load steps of 0.15 t_c land on the
     * near-fundamental state at 1.05 t_c (A = 0.015 h where the branch has 0.29 h) and
     * fail at 1.2 t_c after 4 halvings; prescribing the amplitude, they cannot */
    fol_tissue_params p = coarse(FOL_TISSUE_FILM_GROWTH, FOL_TISSUE_CYLINDER, 30.0);
    enum { N = 3 };
    fol_tissue_post_step st[N];
    fol_tissue_result r;
    fol_error e;
    cr_assert_eq(fol_tissue_postbuckle(&p, 0.9, 1.2, N, 5e-3, &r, st, NULL, NULL, &e), FOL_ENUMERIC,
                 "load control in 0.15 t_c steps: %s", e.msg);
    cr_assert(strstr(e.msg, "fell back"), "%s", e.msg);
    p.post_control = FOL_TISSUE_POST_AMPLITUDE;
    cr_assert_eq(fol_tissue_postbuckle(&p, 0.9, 1.2, N, 5e-3, &r, st, NULL, NULL, &e), FOL_OK, "%s", e.msg);
    for (int k = 0; k < N; k++) {
        cr_log_info("cylinder R 30, amplitude control: t/t_c %.5f A %.6f newton %d n_neg %d\n", st[k].factor,
                    st[k].amplitude, st[k].newton_its, st[k].n_neg);
        cr_assert(isfinite(st[k].t) && st[k].t > 0, "step %d: t = %g", k, st[k].t);
        if (k > 0)
            cr_assert(st[k].amplitude > st[k - 1].amplitude, "step %d", k);
    }
    cr_assert(st[1].amplitude > 0.1, "on the buckled branch: A = %g at %g t_c", st[1].amplitude, st[1].factor);
    /* the end is the buckled state load control reaches in 0.05 t_c steps (with halvings) */
    cr_assert(fabs(st[N - 1].factor - 1.2) < 1e-8, "%.10g", st[N - 1].factor);
    const double a = load_path_end(coarse(FOL_TISSUE_FILM_GROWTH, FOL_TISSUE_CYLINDER, 30.0), 1.2, 7);
    cr_assert(fabs(st[N - 1].amplitude / a - 1.0) < 1e-6, "A(1.2 t_c) %.8g against %.8g", st[N - 1].amplitude, a);
}

Test(tissue_curved, amplitude_control_passes_a_load_minimum, .init = init, .fini = fini)
{
    /* near the Biot limit (mu_f/mu_s = 1.2) with A_imp = 5e-3 h from 0.9 t_c the start is
     * an unstable state (n_neg 2) and along the path from it the load first falls (to
     * 0.892 t_c), then rises: load control fails at its first step; with the amplitude
     * prescribed the minimum is passed (doc/tissue.md: not the stable branch, which
     * A_imp = 1e-3 from 0.8 t_c follows with a rising load) */
    fol_tissue_params p = coarse(FOL_TISSUE_COMPRESSION, FOL_TISSUE_BOX, 50.0);
    p.mu_ratio = 1.2;
    enum { N = 9 };
    fol_tissue_post_step st[N];
    fol_tissue_result r;
    fol_error e;
    cr_assert_eq(fol_tissue_postbuckle(&p, 0.9, 1.1, N, 5e-3, &r, st, NULL, NULL, &e), FOL_ENUMERIC, "load control");
    cr_assert(strstr(e.msg, "step 1 "), "%s", e.msg);
    p.post_control = FOL_TISSUE_POST_AMPLITUDE;
    cr_assert_eq(fol_tissue_postbuckle(&p, 0.9, 1.1, N, 5e-3, &r, st, NULL, NULL, &e), FOL_OK, "%s", e.msg);
    for (int k = 0; k < N; k++) {
        cr_log_info("mu 1.2, amplitude control: t/t_c %.5f A %.6f newton %d n_neg %d\n", st[k].factor, st[k].amplitude,
                    st[k].newton_its, st[k].n_neg);
        cr_assert(isfinite(st[k].t), "step %d", k);
        if (k > 0)
            cr_assert(st[k].amplitude > st[k - 1].amplitude, "step %d", k);
        if (k > 1)
            cr_assert(st[k].t > st[k - 1].t, "the load rises again (step %d)", k);
    }
    cr_assert(st[1].t < st[0].t, "the load falls past the start: %.6f t_c", st[1].factor);
    cr_assert(fabs(st[N - 1].factor - 1.1) < 1e-8, "%.10g", st[N - 1].factor);
}

/* ---- the 3-D segment at eta = 1 is the cross-section ------------------------------------ */

Test(tissue_curved, segment_in_plane_strain_is_the_cross_section, .init = init, .fini = fini)
{
    /* no strain and no growth along the axis: the critical wave of the periodic 3-D
     * segment runs along the arc and is the 2-D cross-section's, to the bracket */
    fol_tissue_params p2 = coarse(FOL_TISSUE_FILM_GROWTH, FOL_TISSUE_CYLINDER, 20.0);
    p2.nx = 6;
    p2.ns = 6;
    p2.tol = 1e-3;
    fol_tissue_params p3 = p2;
    p3.dim = 3;
    fol_tissue_result a = onset(&p2), b = onset(&p3);
    cr_log_info("segment %.9f (m %d, %d; %ld dofs, %.1f s), cross-section %.9f\n", b.eps_xx, b.wave_m, b.wave_m2,
                b.dofs, b.seconds, a.eps_xx);
    cr_assert(a.t_lo == b.t_lo && a.t_hi == b.t_hi, "[%.12g, %.12g] against [%.12g, %.12g]", b.t_lo, b.t_hi, a.t_lo,
              a.t_hi);
    cr_assert_eq(b.mode, FOL_MODE_UNIAXIAL_X1);
    cr_assert(b.wave_m == 1 && b.wave_m2 == 0 && b.n_neg == 2, "m = (%d, %d), %d negative", b.wave_m, b.wave_m2,
              b.n_neg);
}

/* ---- a given growth F^g (the fit's) follows the path through it ----------------------- */

Test(tissue_curved, given_growth_is_the_log_linear_path, .init = init, .fini = fini)
{
    /* F^g = diag(G, 1, sqrt G) scaled along g_i(t) = g_i^s is film growth with e3 growth
     * g3 = sqrt(g1 g2) at every load: the same onset bracket */
    fol_tissue_params e3 = coarse(FOL_TISSUE_FILM_GROWTH, FOL_TISSUE_CYLINDER, 50.0);
    e3.e3_growth = 1;
    fol_tissue_params given = coarse(FOL_TISSUE_FILM_GROWTH, FOL_TISSUE_CYLINDER, 50.0);
    given.g1 = 1.3;
    given.g2 = 1.0;
    given.g3 = sqrt(1.3);
    fol_tissue_result a = onset(&e3), b = onset(&given);
    cr_log_info("e3 growth %.9f, given %.9f (g %.6f %.6f %.6f)\n", a.eps_xx, b.eps_xx, b.g[0], b.g[1], b.g[2]);
    cr_assert(fabs(a.t_lo - b.t_lo) < 1e-12 && fabs(a.t_hi - b.t_hi) < 1e-12, "%.12g %.12g", a.t_lo, b.t_lo);
    cr_assert(fabs(b.g[2] - sqrt(b.g[0])) < 1e-12 && b.g[1] == 1.0, "g = (%g, %g, %g)", b.g[0], b.g[1], b.g[2]);
    /* thickening the film (g3) shifts the onset: the given g3 is used */
    given.g3 = 1.3;
    fol_tissue_result c = onset(&given);
    cr_assert(fabs(c.eps_xx - b.eps_xx) > 1e-3 * b.eps_xx, "%g %g", c.eps_xx, b.eps_xx);
    fol_error e;
    given.g1 = 0.9;
    cr_assert_eq(fol_tissue_check(&given, &e), FOL_EINPUT, "g1 <= 1 rejected");
    given = coarse(FOL_TISSUE_COMPRESSION, FOL_TISSUE_CYLINDER, 50.0);
    cr_assert_eq(fol_tissue_check(&given, &e), FOL_EINPUT, "a compressed cylinder rejected");
    cr_assert(strstr(e.msg, "cylinder"), "%s", e.msg);
}

/* ---- Fig 9d: the given growth in the outer layer of the cylinder, through the onset --- */

/* the frame's deformed top row: (max - min) / 2 of the radius |x| */
static int radius_frame(void *ctx, const fol_tissue_post_step *st, const fol_tissue_frame *fr, fol_error *err)
{
    (void)st;
    (void)err;
    frames *f = ctx;
    const double *top = &fr->x[(fr->s3 - 1) * fr->s1 * 2];
    double lo = INFINITY, hi = -INFINITY;
    for (int i = 0; i < fr->s1; i++) {
        lo = fmin(lo, hypot(top[2 * i], top[2 * i + 1]));
        hi = fmax(hi, hypot(top[2 * i], top[2 * i + 1]));
    }
    if (f->n < 32)
        f->top_amp[f->n] = 0.5 * (hi - lo);
    f->n++;
    return 0;
}

Test(tissue_curved, cylinder_with_a_given_growth_buckles_and_wrinkles_grow, .init = init, .fini = fini)
{
    fol_tissue_params p = coarse(FOL_TISSUE_FILM_GROWTH, FOL_TISSUE_CYLINDER, 30.0);
    p.g1 = 1.25; /* an anisotropic F^g in the (e_theta, e_axis, e_r) frame of the outer layer */
    p.g2 = 1.1;
    p.g3 = 1.05;
    enum { N = 7 };
    fol_tissue_post_step st[N];
    fol_tissue_result r;
    fol_error e;
    frames f = {0};
    cr_assert_eq(fol_tissue_postbuckle(&p, 0.9, 1.2, N, 5e-3, &r, st, radius_frame, &f, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(f.n, N);
    for (int k = 0; k < N; k++) {
        cr_log_info("cylinder R 30: t/t_c %.3f  g %.5f %.5f %.5f  A %.5f  frame %.5f  newton %d  n_neg %d\n",
                    st[k].factor, st[k].g[0], st[k].g[1], st[k].g[2], st[k].amplitude, f.top_amp[k], st[k].newton_its,
                    st[k].n_neg);
        /* g_i = g_i(given)^s on one s */
        const double s = log(st[k].g[0]) / log(p.g1);
        cr_assert(fabs(st[k].g[1] - pow(p.g2, s)) < 1e-12 && fabs(st[k].g[2] - pow(p.g3, s)) < 1e-12);
        if (k > 0)
            cr_assert(st[k].amplitude > st[k - 1].amplitude, "step %d", k);
        /* the frame's top radius varies by the normal displacement (to second order) */
        cr_assert(fabs(f.top_amp[k] / st[k].amplitude - 1.0) < 0.05, "step %d: %g %g", k, f.top_amp[k],
                  st[k].amplitude);
    }
    cr_assert(st[0].amplitude < 0.02 && st[N - 1].amplitude > 0.3, "A from %g to %g", st[0].amplitude,
              st[N - 1].amplitude);
}

/* ---- post-buckling in 3-D ----------------------------------------------------------------- */

/* What a 3-D frame shows: the top's (max - min) / 2 of the normal coordinate (x3 on the
 * box, the radius |(x1, x3)| on the cylinder) over the whole top surface, the largest
 * departure of any axial row's (x1, x3) from row 0 and of x2 from X2 (both 0 for a
 * plane-strain state), the phase of the top row's first harmonic along X1. */
typedef struct frames3 {
    int n, d, s[3];
    double top_amp[32], row_dev[32], axial_dev[32], phase[32];
} frames3;

/* the top row's (X3 index s3 - 1, axial row 0) first Fourier harmonic's phase along X1 */
static double top_phase(const double *x, int s1, int d, size_t row0)
{
    double re = 0.0, im = 0.0;
    for (int i = 0; i < s1 - 1; i++) { /* the last sample repeats the first */
        const double v = x[(row0 + (size_t)i) * d + d - 1];
        re += v * cos(2.0 * M_PI * i / (s1 - 1));
        im -= v * sin(2.0 * M_PI * i / (s1 - 1));
    }
    return atan2(im, re);
}

static int frame3(void *ctx, const fol_tissue_post_step *st, const fol_tissue_frame *fr, fol_error *err)
{
    (void)st;
    (void)err;
    frames3 *f = ctx;
    const int d = fr->d, s1 = fr->s1, s2 = fr->s2, s3 = fr->s3, curved = fabs(fr->X[d - 1] - fr->X[(size_t)(s1 - 1) * d + d - 1]) > 1e-9;
    double lo = INFINITY, hi = -INFINITY, dev = 0.0, ax = 0.0;
    for (int k = 0; k < s3; k++)
        for (int j = 0; j < s2; j++)
            for (int i = 0; i < s1; i++) {
                const size_t at = ((size_t)(k * s2 + j) * s1 + i) * d, at0 = ((size_t)k * s2 * s1 + i) * d;
                const double *x = &fr->x[at];
                if (k == s3 - 1) {
                    const double nrm = curved ? hypot(x[0], x[d - 1]) : x[d - 1];
                    lo = fmin(lo, nrm);
                    hi = fmax(hi, nrm);
                }
                if (d == 3) {
                    dev = fmax(dev, fmax(fabs(x[0] - fr->x[at0]), fabs(x[2] - fr->x[at0 + 2])));
                    ax = fmax(ax, fabs(x[1] - fr->X[at + 1]));
                }
            }
    if (f->n < 32) {
        f->top_amp[f->n] = 0.5 * (hi - lo);
        f->row_dev[f->n] = dev;
        f->axial_dev[f->n] = ax;
        f->phase[f->n] = top_phase(fr->x, s1, d, (size_t)(s3 - 1) * s2 * s1);
    }
    f->d = d, f->s[0] = s1, f->s[1] = s2, f->s[2] = s3;
    f->n++;
    return 0;
}

/* A^2 past the onset (from 1.05 t_c on) grows by equal increments, within rel */
static void a2_linear_past_onset(const fol_tissue_post_step *st, int n, double rel)
{
    int k0 = 0;
    while (st[k0].factor < 1.05 - 1e-9)
        k0++;
    const double d0 = st[k0 + 1].amplitude * st[k0 + 1].amplitude - st[k0].amplitude * st[k0].amplitude;
    for (int k = k0 + 1; k < n - 1; k++) {
        const double dk = st[k + 1].amplitude * st[k + 1].amplitude - st[k].amplitude * st[k].amplitude;
        cr_assert(fabs(dk / d0 - 1.0) < rel, "A^2 increments %g against %g at step %d", dk, d0, k);
    }
}

Test(tissue_curved, flat_3d_cell_in_plane_strain_continues_as_the_2d_cell, .init = init, .fini = fini)
{
    /* eta = 1 holds eps_yy = 0: the 3-D cell's state stays uniform along X2 with u2 = 0,
     * the plane-strain cell's on the same mesh; its onset bracket is that cell's exactly
     * (the integer inertia decisions), its path that cell's up to the imperfection's phase
     * within the cos/sin pair (each eigen-solve returns its own combination, and the
     * discrete cell is invariant under whole-element shifts only) */
    fol_tissue_params p2 = coarse(FOL_TISSUE_COMPRESSION, FOL_TISSUE_BOX, 50.0);
    p2.nx = 6;
    p2.ns = 6;
    fol_tissue_params p3 = p2;
    p3.dim = 3;
    enum { N = 7 };
    fol_tissue_post_step a[N], b[N];
    fol_tissue_result ra, rb;
    fol_error e;
    frames3 fa = {0}, fb = {0};
    cr_assert_eq(fol_tissue_postbuckle(&p2, 0.9, 1.2, N, 5e-3, &ra, a, frame3, &fa, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(fol_tissue_postbuckle(&p3, 0.9, 1.2, N, 5e-3, &rb, b, frame3, &fb, &e), FOL_OK, "%s", e.msg);
    cr_assert(ra.t_lo == rb.t_lo && ra.t_hi == rb.t_hi, "the same onset bracket");
    cr_assert(fb.n == N && fb.d == 3 && fb.s[0] == 13 && fb.s[1] == 13 && fb.s[2] == 2 * rb.el_z + 1,
              "a 13 x 13 x %d sample grid: %d x %d x %d", 2 * rb.el_z + 1, fb.s[0], fb.s[1], fb.s[2]);
    for (int k = 0; k < N; k++) {
        cr_log_info("flat 3-D t/t_c %.3f  A %.6f (2-D %.6f, %+.2e)  newton %d (%d)  n_neg %d (%d)  phase %.4f (%.4f)  "
                    "rows %.1e  x2 %.1e\n",
                    b[k].factor, b[k].amplitude, a[k].amplitude, b[k].amplitude / a[k].amplitude - 1.0, b[k].newton_its,
                    a[k].newton_its, b[k].n_neg, a[k].n_neg, fb.phase[k], fa.phase[k], fb.row_dev[k], fb.axial_dev[k]);
        cr_assert(b[k].t == a[k].t && b[k].factor == a[k].factor, "the same loads");
        /* plane strain in the 3-D cell: every axial row alike, x2 = X2 */
        cr_assert(fb.row_dev[k] < 1e-7 && fb.axial_dev[k] < 1e-7, "step %d: rows differ by %g, u2 %g", k,
                  fb.row_dev[k], fb.axial_dev[k]);
        /* within 1 %, 2 % at t_c where the path is steepest (measured: 0.66 % there) */
        const double tol = fabs(b[k].factor - 1.0) < 1e-9 ? 2e-2 : 1e-2;
        cr_assert(fabs(b[k].amplitude / a[k].amplitude - 1.0) < tol, "step %d: 3-D %g, 2-D %g", k, b[k].amplitude,
                  a[k].amplitude);
        /* the frames sample 12 points a wavelength here: a peak missed by 1 - cos(pi / 12) = 3.4 % */
        cr_assert(fabs(fb.top_amp[k] / b[k].amplitude - 1.0) < 0.05, "step %d: frame %g, step %g", k, fb.top_amp[k],
                  b[k].amplitude);
        if (k > 0)
            cr_assert(b[k].amplitude > b[k - 1].amplitude, "step %d", k);
    }
    cr_assert(b[0].amplitude < 3 * 5e-3 && b[N - 1].amplitude > 50 * 5e-3, "A from %g to %g", b[0].amplitude,
              b[N - 1].amplitude);
    a2_linear_past_onset(b, N, 0.15);
}

Test(tissue_curved, segment_with_a_given_growth_buckles_and_wrinkles_grow, .init = init, .fini = fini)
{
    /* the 3-D segment (R = 30 h, one wavelength along the arc and the axis) under an
     * anisotropic F^g in its outer layer: the wave grows from the imperfection through the
     * onset, A^2 ~ linear past it, and the frames' top radius varies by the amplitude over
     * the whole top surface (on this coarse 6/2/4 mesh the mode is the oblique (1, 1)
     * wave; at 8/2/8 the arc's (1, 0), doc/tissue.md: the test does not depend on it) */
    fol_tissue_params p = coarse(FOL_TISSUE_FILM_GROWTH, FOL_TISSUE_CYLINDER, 30.0);
    p.dim = 3;
    p.nx = 6;
    p.ns = 4;
    p.g1 = 1.25;
    p.g2 = 1.1;
    p.g3 = 1.05;
    enum { N = 7 };
    fol_tissue_post_step st[N];
    fol_tissue_result r;
    fol_error e;
    frames3 f = {0};
    cr_assert_eq(fol_tissue_postbuckle(&p, 0.9, 1.2, N, 5e-3, &r, st, frame3, &f, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(f.n, N);
    cr_log_info("segment R 30: mode %d, m = (%d, %d), n_neg %d at t_hi\n", r.mode, r.wave_m, r.wave_m2, r.n_neg);
    for (int k = 0; k < N; k++) {
        cr_log_info("segment R 30: t/t_c %.3f  g %.5f %.5f %.5f  A %.5f  frame %.5f  newton %d  n_neg %d  (%ld dofs)\n",
                    st[k].factor, st[k].g[0], st[k].g[1], st[k].g[2], st[k].amplitude, f.top_amp[k], st[k].newton_its,
                    st[k].n_neg, r.dofs);
        const double s = log(st[k].g[0]) / log(p.g1);
        cr_assert(fabs(st[k].g[1] - pow(p.g2, s)) < 1e-12 && fabs(st[k].g[2] - pow(p.g3, s)) < 1e-12);
        if (k > 0)
            cr_assert(st[k].amplitude > st[k - 1].amplitude, "step %d", k);
        cr_assert(fabs(f.top_amp[k] / st[k].amplitude - 1.0) < 0.05, "step %d: %g %g", k, f.top_amp[k],
                  st[k].amplitude);
    }
    cr_assert(st[0].amplitude < 3 * 5e-3 && st[N - 1].amplitude > 50 * 5e-3, "A from %g to %g", st[0].amplitude,
              st[N - 1].amplitude);
    a2_linear_past_onset(st, N, 0.15);
}

/* ---- the curved sector on 1 and 2 MPI ranks ---------------------------------------------- */

static int run(const char *cmd, char *out, size_t n)
{
    FILE *p = popen(cmd, "r");
    cr_assert_not_null(p);
    size_t k = fread(out, 1, n - 1, p);
    out[k] = '\0';
    int st = pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

Test(tissue_curved, command_on_two_ranks_gives_the_same_curved_onset)
{
    /* the DMDA splits the arc between the ranks (ghosted across the periodic seam):
     * integer decisions only, so the same bracket */
    const char *exe = getenv("FOLIA_EXE");
    cr_assert_not_null(exe, "FOLIA_EXE is not set (run through meson test)");
    char one[8192], two[8192], cmd[2048];
    const char *args = "tissue --mu-ratio 10 --eta 1 --loading film-growth --set tissue.model=cell "
                       "--set tissue.geometry=cylinder --set tissue.radius=20 --set tissue.angle=1.5 --set tissue.nx=16 --set tissue.nf=2 "
                       "--set tissue.ns=16 --json";
    snprintf(cmd, sizeof cmd, "%s %s 2>&1", exe, args);
    cr_assert_eq(run(cmd, one, sizeof one), 0, "%s", one);
    snprintf(cmd, sizeof cmd, "mpirun --oversubscribe -np 2 %s %s 2>&1", exe, args);
    cr_assert_eq(run(cmd, two, sizeof two), 0, "%s", two);
    const char *keys[] = {"\"t_lo\"", "\"t_hi\"", "\"wave_m\"", "\"dofs\""};
    for (int i = 0; i < 4; i++) {
        const char *a = strstr(one, keys[i]), *b = strstr(two, keys[i]);
        cr_assert(a && b, "%s missing:\n%s\n%s", keys[i], one, two);
        size_t la = strcspn(a, ",}"), lb = strcspn(b, ",}");
        cr_assert(la == lb && !strncmp(a, b, la), "1 rank %.*s, 2 ranks %.*s", (int)la, a, (int)lb, b);
    }
    cr_assert(strstr(two, "\"ranks\": 2"), "%s", two);
    cr_assert(strstr(one, "\"mode\": \"uniaxial-x1\""), "%s", one);
}

/* ---- the reduced model of the cross-section (src/tissue/tissue_reduced_ring.c) ------------ */

static fol_tissue_result ring_reduced(const fol_tissue_params *p)
{
    fol_tissue_result r;
    fol_error e;
    cr_assert_eq(fol_tissue_reduced_onset(p, &r, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(r.model, FOL_TISSUE_MODEL_REDUCED);
    cr_assert(r.eig_lo > 0.0 && r.eig_hi < 0.0, "eig %g .. %g", r.eig_lo, r.eig_hi);
    return r;
}

/* The ring's prestate is axisymmetric, so its onset separates into arc waves: the cell of
 * one wavelength at R = 30 h converges to the reduced model's onset as its arc mesh is
 * refined on the same radial mesh (measured +1.2e-1, +1.9e-3, +3.1e-5 at nx = 8, 16, 32),
 * with the same wave; and on the full ring of R = 20 h under the given anisotropic F^g of
 * Fig 9d's kind (1.3, 1.1, 1.05) the cell's 16/2/16 onset is the reduced model's within its
 * arc discretisation (+4.1e-3; 24/3/24: +3.7e-4), with the same 12 waves around. */
Test(tissue_curved, the_ring_converges_to_the_reduced_model, .init = init, .fini = fini)
{
    fol_tissue_params p;
    fol_tissue_defaults(&p);
    p.mu_ratio = 10.0;
    p.loading = FOL_TISSUE_FILM_GROWTH;
    p.geometry = FOL_TISSUE_CYLINDER;
    p.radius = 30.0;
    p.tol = 1e-6;
    cr_assert_eq(fol_tissue_model_for(&p, 0, NULL), FOL_TISSUE_MODEL_REDUCED);
    cr_assert_eq(fol_tissue_model_for(&p, 1, NULL), FOL_TISSUE_MODEL_CELL);
    fol_tissue_result q = ring_reduced(&p);
    cr_assert_eq(q.wave_m, 1);
    double prev = INFINITY;
    const int nx[3] = {8, 16, 32};
    for (int k = 0; k < 3; k++) {
        p.nx = nx[k];
        fol_tissue_result r = onset(&p);
        double rel = r.eps_xx / q.eps_xx - 1.0;
        cr_assert(rel > 0 && rel < 0.3 * prev, "nx %d: cell %.9f reduced %.9f (%+.3e, before %+.3e)", nx[k], r.eps_xx,
                  q.eps_xx, rel, prev);
        cr_assert_eq(r.wave_m, 1);
        prev = rel;
    }
    cr_assert(prev < 1e-4, "nx 32: %+.3e", prev);
    cr_assert_float_eq(q.kh, 0.48833, 2e-4, "kh %g", q.kh);
    /* the full ring under a given growth */
    p.radius = 20.0;
    p.angle = 6.2832;
    p.g1 = 1.3;
    p.g2 = 1.1;
    p.g3 = 1.05;
    p.nx = 16;
    p.nf = 2;
    p.ns = 16;
    q = ring_reduced(&p);
    fol_tissue_result r = onset(&p);
    cr_assert_eq(q.wave_m, r.wave_m, "reduced %d waves, cell %d", q.wave_m, r.wave_m);
    cr_assert(r.eps_xx / q.eps_xx - 1.0 > 0 && r.eps_xx / q.eps_xx - 1.0 < 1e-2, "cell %.9f reduced %.9f", r.eps_xx,
              q.eps_xx);
    cr_assert_float_eq(r.kh, q.kh, 1e-3 * q.kh);
    /* the 3-D segment's reduced model at this growth (the arc compressed most): the
     * cross-section's arc wave, the axial wave 0 */
    p.dim = 3;
    fol_tissue_result s = ring_reduced(&p);
    cr_assert_eq(s.wave_m, q.wave_m);
    cr_assert_eq(s.rho_h, 0.0);
    cr_assert_float_eq(s.eps_xx, q.eps_xx, 1e-6 * q.eps_xx, "segment %.9f cross-section %.9f", s.eps_xx, q.eps_xx);
}
