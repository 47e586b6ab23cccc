/* fit: eqn 8 in O(m) against known affine maps and the literal pair sums. */
#include <criterion/criterion.h>
#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "folia/clone.h"
#include "folia/fit.h"
#include "core/linalg.h"

#include "testutil.h"

static double nrand(uint64_t *s)
{
    double u = urand(s), v = urand(s);
    return sqrt(-2.0 * log(u + 1e-300)) * cos(6.283185307179586 * v);
}

/* Uniform random rotation from a random unit quaternion. */
static void random_rotation(uint64_t *s, double R[9])
{
    double q[4], n = 0;
    for (int i = 0; i < 4; i++) {
        q[i] = nrand(s);
        n += q[i] * q[i];
    }
    n = sqrt(n);
    double w = q[0] / n, x = q[1] / n, y = q[2] / n, z = q[3] / n;
    double r[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                   2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                   2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)};
    memcpy(R, r, sizeof r);
}

/* m points in a cube of side L around c (metres, like a clone). */
static void random_points(uint64_t *s, size_t m, double L, const double c[3], double *p)
{
    for (size_t j = 0; j < m; j++)
        for (int d = 0; d < 3; d++)
            p[3 * j + d] = c[d] + L * (urand(s) - 0.5);
}

static double norm9(const double a[9])
{
    double s = 0;
    for (int i = 0; i < 9; i++)
        s += a[i] * a[i];
    return sqrt(s);
}

static double rel_diff9(const double a[9], const double b[9])
{
    double d[9];
    for (int i = 0; i < 9; i++)
        d[i] = a[i] - b[i];
    return norm9(d) / norm9(b);
}

Test(fit, affine_map_recovered_for_any_rotation)
{
    uint64_t s = 42;
    size_t ms[] = {4, 5, 27, 200, 5000};
    for (int trial = 0; trial < 200; trial++) {
        size_t m = ms[trial % 5];
        double *ref = malloc(3 * m * sizeof *ref), *cur = malloc(3 * m * sizeof *cur);
        double c[3] = {1e-4 * nrand(&s), 1e-4 * nrand(&s), 1e-4 * nrand(&s)};
        random_points(&s, m, 6e-5, c, ref);
        /* F = R1 diag(stretch) R2: any rotation, stretches 0.3..3, shear through R1 != R2^T. */
        double R1[9], R2[9], D[9] = {0}, T[9], F[9], t[3], Fit[9], cond = 0;
        random_rotation(&s, R1);
        random_rotation(&s, R2);
        for (int i = 0; i < 3; i++)
            D[4 * i] = 0.3 + 2.7 * urand(&s);
        fol_mul3(R1, D, T);
        fol_mul3(T, R2, F);
        for (int d = 0; d < 3; d++)
            t[d] = 1e-4 * nrand(&s);
        for (size_t j = 0; j < m; j++) {
            fol_mulv3(F, ref + 3 * j, cur + 3 * j);
            for (int d = 0; d < 3; d++)
                cur[3 * j + d] += t[d];
        }
        fol_error err = {0};
        cr_assert_eq(fol_fit_points(ref, cur, m, Fit, &cond, &err), FOL_OK, "trial %d: %s", trial,
                     err.msg);
        /* Rounding error of a least-squares solve is ~ cond * eps: 1e-12 holds for the
         * well-shaped marker sets of a clone (cond < 100); a random 4-point set can be a
         * flat tetrahedron, and then the bound scales with its condition number. */
        double r = rel_diff9(Fit, F), tol = cond < 100 ? 1e-12 : 1e-14 * cond;
        cr_assert(r < tol, "trial %d (m = %zu): relative error %.3g cond %.3g", trial, m, r, cond);
        cr_assert(cond >= 1.0, "trial %d: cond %.3g", trial, cond);
        if (m > 100)
            cr_assert(cond < 10, "trial %d: cond %.3g for a cube of points", trial, cond);
        free(ref);
        free(cur);
    }
}

Test(fit, pure_rotation_and_identity)
{
    uint64_t s = 7;
    size_t m = 27;
    double ref[81], cur[81], R[9], Fit[9];
    double c[3] = {0, 0, 0};
    random_points(&s, m, 6e-5, c, ref);
    cr_assert_eq(fol_fit_points(ref, ref, m, Fit, NULL, NULL), FOL_OK);
    double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    cr_assert(rel_diff9(Fit, I) < 1e-14);
    random_rotation(&s, R);
    for (size_t j = 0; j < m; j++)
        fol_mulv3(R, ref + 3 * j, cur + 3 * j);
    cr_assert_eq(fol_fit_points(ref, cur, m, Fit, NULL, NULL), FOL_OK);
    cr_assert(rel_diff9(Fit, R) < 1e-13);
    cr_assert(fabs(fol_det3(Fit) - 1.0) < 1e-13);
}

Test(fit, linear_form_equals_literal_pair_sums)
{
    uint64_t s = 99;
    for (int trial = 0; trial < 60; trial++) {
        size_t m = 4 + (size_t)(urand(&s) * 197); /* 4..200 */
        double *ref = malloc(3 * m * sizeof *ref), *cur = malloc(3 * m * sizeof *cur);
        double c[3] = {3e-5, -2e-5, 1e-5};
        random_points(&s, m, 6e-5, c, ref);
        /* A non-affine motion (noise comparable to the spread), so the least-squares fit
         * has a real residual and the two forms must agree on more than exact data. */
        for (size_t j = 0; j < 3 * m; j++)
            cur[j] = 1.5 * ref[j] + 2e-5 * nrand(&s);
        double Fa[9], Fb[9], ka = 0, kb = 0;
        fol_error err = {0};
        cr_assert_eq(fol_fit_points(ref, cur, m, Fa, &ka, &err), FOL_OK, "%s", err.msg);
        cr_assert_eq(fol_fit_points_pairs(ref, cur, m, Fb, &kb, &err), FOL_OK, "%s", err.msg);
        double r = rel_diff9(Fa, Fb);
        cr_assert(r < 1e-12, "trial %d (m = %zu): O(m) vs pairs differ by %.3g", trial, m, r);
        cr_assert(fabs(ka - kb) < 1e-8 * ka, "cond %.17g vs %.17g", ka, kb);
        free(ref);
        free(cur);
    }
}

Test(fit, too_few_markers_is_an_error)
{
    double ref[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0}, F[9] = {7, 7, 7, 7, 7, 7, 7, 7, 7};
    for (size_t m = 0; m < 4; m++) {
        fol_error err = {0};
        cr_assert_eq(fol_fit_points(ref, ref, m, F, NULL, &err), FOL_ENUMERIC);
        cr_assert(strstr(err.msg, "at least 4") != NULL, "message: %s", err.msg);
        cr_assert_eq(fol_fit_points_pairs(ref, ref, m, F, NULL, &err), FOL_ENUMERIC);
        for (int i = 0; i < 9; i++)
            cr_assert_eq(F[i], 7.0, "F must stay untouched");
    }
}

Test(fit, coplanar_and_collinear_markers_are_errors)
{
    uint64_t s = 5;
    size_t m = 50;
    double ref[150], cur[150], R[9], F[9] = {0}, cond = 0;
    for (int trial = 0; trial < 20; trial++) {
        /* Points in the plane z = 0, then rotated and shifted: planar only up to rounding. */
        double c[3] = {0, 0, 0};
        random_points(&s, m, 6e-5, c, ref);
        random_rotation(&s, R);
        for (size_t j = 0; j < m; j++) {
            double p[3] = {ref[3 * j], ref[3 * j + 1], 0.0};
            if (trial % 2) /* collinear on odd trials */
                p[1] = 0.0;
            fol_mulv3(R, p, ref + 3 * j);
            for (int d = 0; d < 3; d++)
                ref[3 * j + d] += 1e-4;
        }
        for (size_t j = 0; j < 3 * m; j++)
            cur[j] = 1.2 * ref[j] + 1e-6 * nrand(&s);
        fol_error err = {0};
        memset(F, 0, sizeof F);
        cr_assert_eq(fol_fit_points(ref, cur, m, F, &cond, &err), FOL_ENUMERIC,
                     "trial %d: accepted with cond %.3g", trial, cond);
        cr_assert(strstr(err.msg, "coplanar") != NULL, "message: %s", err.msg);
        cr_assert(cond > FOL_FIT_COND_MAX);
        for (int i = 0; i < 9; i++)
            cr_assert_eq(F[i], 0.0);
    }
    /* Axis-aligned plane: exactly singular, so the pair form rejects it too. */
    double c0[3] = {0, 0, 0};
    random_points(&s, m, 6e-5, c0, ref);
    for (size_t j = 0; j < m; j++)
        ref[3 * j + 2] = 0.0;
    cr_assert_eq(fol_fit_points_pairs(ref, cur, m, F, NULL, NULL), FOL_ENUMERIC);
    /* A slightly thick slab is fine: the threshold only rejects the numerically planar. */
    for (size_t j = 0; j < m; j++)
        ref[3 * j + 2] = 1e-9 * (urand(&s) - 0.5);
    cr_assert_eq(fol_fit_points(ref, cur, m, F, &cond, NULL), FOL_OK, "cond %.3g", cond);
}

Test(fit, non_finite_positions_are_errors)
{
    uint64_t s = 3;
    double ref[30], cur[30], F[9], c[3] = {0, 0, 0};
    random_points(&s, 10, 1.0, c, ref);
    memcpy(cur, ref, sizeof cur);
    cur[17] = NAN;
    fol_error err = {0};
    cr_assert_eq(fol_fit_points(ref, cur, 10, F, NULL, &err), FOL_ENUMERIC);
    cr_assert(strstr(err.msg, "marker 5") != NULL, "message: %s", err.msg);
}

Test(fit, clone_markers_in_any_cell_order)
{
    fol_clone c = {0};
    cr_assert_eq(fol_clone_init(&c, 64, NULL), FOL_OK);
    /* A 3x3x3 block of markers (spacing 2 r0) plus some unmarked cells. */
    const double r0 = 1e-5;
    int k = 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            for (int l = 0; l < 3; l++) {
                double p[3] = {2 * r0 * i, 2 * r0 * j, 2 * r0 * l};
                cr_assert_eq(fol_clone_push(&c, p, 0, 0.01, r0, 0, k++, -1, 0, NULL, NULL), FOL_OK);
                double q[3] = {p[0] + r0, p[1], p[2]};
                cr_assert_eq(fol_clone_push(&c, q, 0, 0.01, r0, 0, -1, -1, 0, NULL, NULL), FOL_OK);
            }
    cr_assert_eq(fol_clone_set_marker_reference(&c, NULL), FOL_OK);
    cr_assert_eq(c.n_markers, 27);
    double F[9] = {1.3, 0.1, 0, 0, 1.05, 0.02, 0, 0, 0.97}, Fit[9];
    for (size_t i = 0; i < c.n; i++)
        fol_mulv3(F, c.pos + 3 * i, c.pos + 3 * i);
    /* Reverse the cell order: identity is in the marker index, not the cell index. */
    size_t perm[54];
    for (size_t i = 0; i < c.n; i++)
        perm[i] = c.n - 1 - i;
    cr_assert_eq(fol_clone_permute(&c, perm, NULL, NULL), FOL_OK);
    fol_error err = {0};
    cr_assert_eq(fol_fit_clone(&c, Fit, NULL, &err), FOL_OK, "%s", err.msg);
    cr_assert(rel_diff9(Fit, F) < 1e-12);
    /* A marker carried twice is an inconsistent clone. */
    c.marker[1] = c.marker[3];
    cr_assert_eq(fol_fit_clone(&c, Fit, NULL, &err), FOL_EINPUT);
    fol_clone_free(&c);
}

Test(fit, large_fit_independent_of_thread_count)
{
    /* LAPACK/OpenBLAS may thread inside; the fit must still not depend on thread count. */
    uint64_t s = 11;
    size_t m = 40000;
    double *ref = malloc(3 * m * sizeof *ref), *cur = malloc(3 * m * sizeof *cur);
    double c[3] = {1e-3, 0, 0};
    random_points(&s, m, 1e-3, c, ref);
    for (size_t j = 0; j < 3 * m; j++)
        cur[j] = 1.1 * ref[j] + 1e-5 * nrand(&s);
    double F1[9], F2[9], k1, k2;
    int nt = omp_get_max_threads();
    omp_set_num_threads(1);
    cr_assert_eq(fol_fit_points(ref, cur, m, F1, &k1, NULL), FOL_OK);
    omp_set_num_threads(2);
    cr_assert_eq(fol_fit_points(ref, cur, m, F2, &k2, NULL), FOL_OK);
    omp_set_num_threads(nt);
    cr_assert(memcmp(F1, F2, sizeof F1) == 0, "F differs between 1 and 2 threads");
    cr_assert(memcmp(&k1, &k2, sizeof k1) == 0);
    free(ref);
    free(cur);
}

Test(fit, batch_equals_single_fits_on_1_and_2_threads)
{
    enum { N = 300 };
    uint64_t s = 5;
    static double pts[N][2][3 * 64];
    const double *ref[N], *cur[N];
    size_t m[N];
    for (int i = 0; i < N; i++) {
        m[i] = 4 + (size_t)i % 61;
        double c[3] = {1e-4 * i, 0, 0};
        random_points(&s, m[i], 1e-4, c, pts[i][0]);
        for (size_t j = 0; j < 3 * m[i]; j++)
            pts[i][1][j] = (j % 3 == 0 ? 1.3 : 1.05) * pts[i][0][j] + 1e-6 * nrand(&s);
        ref[i] = pts[i][0];
        cur[i] = pts[i][1];
    }
    for (size_t j = 0; j < 3 * m[200]; j++) /* set 200 coplanar: z = 0 */
        if (j % 3 == 2)
            pts[200][0][j] = 0.0;
    static double F1[9 * N], F2[9 * N], k1[N], k2[N];
    int st1[N], st2[N];
    fol_error e1 = {0}, e2 = {0};
    cr_assert_eq(fol_fit_points_batch(N, ref, cur, m, 1, F1, k1, st1, &e1), FOL_ENUMERIC);
    cr_assert_eq(fol_fit_points_batch(N, ref, cur, m, 2, F2, k2, st2, &e2), FOL_ENUMERIC);
    cr_assert(strncmp(e1.msg, "marker set 200: ", 16) == 0, "%s", e1.msg);
    cr_assert_str_eq(e1.msg, e2.msg);
    for (int i = 0; i < N; i++) {
        cr_assert_eq(st1[i], i == 200 ? FOL_ENUMERIC : FOL_OK);
        cr_assert_eq(st2[i], st1[i]);
        if (i == 200)
            continue;
        double F[9], k;
        cr_assert_eq(fol_fit_points(ref[i], cur[i], m[i], F, &k, NULL), FOL_OK);
        cr_assert(memcmp(F, F1 + 9 * i, sizeof F) == 0, "set %d differs from its single fit", i);
        cr_assert(memcmp(F, F2 + 9 * i, sizeof F) == 0, "set %d differs on 2 threads", i);
        cr_assert(memcmp(&k, &k2[i], sizeof k) == 0 && memcmp(&k, &k1[i], sizeof k) == 0);
    }
}
