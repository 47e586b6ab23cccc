/* linalg: the LAPACKE wrappers (least squares, solve, condition), the small determinant and
 * the batch. */
#include <criterion/criterion.h>
#include <float.h>
#include <math.h>
#include <omp.h>
#include <string.h>

#include "core/linalg.h"

/* fol_lstsq_colmajor on a row-major m x n A (n <= 4, m <= 8) and one right-hand side b
 * (max(m, n) long, X in its first n entries on return). */
static int lstsq_rows(int m, int n, const double *a, double *b, double rcond, double *s, int *rank,
                      double *cond, fol_error *err)
{
    double c[32];
    for (int i = 0; i < m; i++)
        for (int j = 0; j < n; j++)
            c[j * m + i] = a[i * n + j];
    return fol_lstsq_colmajor(m, n, 1, c, m, b, m > n ? m : n, rcond, s, rank, cond, err);
}

Test(linalg, lstsq_exact_overdetermined_system)
{
    /* 5 x 2 system with exact solution x = (2, -3): residual zero, X exact. */
    double a[10] = {1, 0, 0, 1, 1, 1, 2, -1, -1, 3};
    double b[5] = {2, -3, -1, 7, -11};
    double s[2], cond = 0;
    int rank = 0;
    fol_error err = {0};
    cr_assert_eq(lstsq_rows(5, 2, a, b, -1.0, s, &rank, &cond, &err), FOL_OK, "%s",
                 err.msg);
    cr_assert_float_eq(b[0], 2.0, 1e-14);
    cr_assert_float_eq(b[1], -3.0, 1e-14);
    cr_assert_eq(rank, 2);
    cr_assert(s[0] >= s[1] && s[1] > 0);
    cr_assert_float_eq(cond, s[0] / s[1], 1e-15 * cond);
}

Test(linalg, lstsq_matches_normal_equations)
{
    /* Inconsistent 4 x 2 fit of a line: compare with (A^T A) x = A^T b solved by hand. */
    double t[4] = {0, 1, 2, 3}, y[4] = {1, 3, 2, 5};
    double a[8], b[4];
    for (int i = 0; i < 4; i++) {
        a[2 * i] = 1;
        a[2 * i + 1] = t[i];
        b[i] = y[i];
    }
    cr_assert_eq(lstsq_rows(4, 2, a, b, -1.0, NULL, NULL, NULL, NULL), FOL_OK);
    /* slope = 1.1, intercept = 1.1 - 1.5 * 1.1 + ... exact: mean t 1.5, mean y 2.75. */
    double slope = ((0 - 1.5) * (1 - 2.75) + (1 - 1.5) * (3 - 2.75) + (2 - 1.5) * (2 - 2.75) +
                    (3 - 1.5) * (5 - 2.75)) / 5.0;
    cr_assert_float_eq(b[1], slope, 1e-14);
    cr_assert_float_eq(b[0], 2.75 - slope * 1.5, 1e-14);
}

Test(linalg, lstsq_reports_rank_deficiency)
{
    double a[6] = {1, 2, 2, 4, 3, 6}, b[3] = {1, 2, 3}, cond = 0;
    int rank = 9;
    cr_assert_eq(lstsq_rows(3, 2, a, b, 1e-12, NULL, &rank, &cond, NULL), FOL_OK);
    cr_assert_eq(rank, 1);
    cr_assert(cond > 1e12);
}

Test(linalg, lstsq_bad_sizes)
{
    double a[4] = {0}, b[2] = {0};
    fol_error err = {0};
    cr_assert_eq(fol_lstsq_colmajor(2, 2, 1, a, 1, b, 2, -1, NULL, NULL, NULL, &err), FOL_EINPUT);
    cr_assert(strstr(err.msg, "leading dimension") != NULL, "%s", err.msg);
    cr_assert_eq(fol_lstsq_colmajor(0, 2, 1, a, 2, b, 2, -1, NULL, NULL, NULL, &err), FOL_EINPUT);
}

Test(linalg, solve_and_condition)
{
    double a[9] = {4, -2, 1, 3, 6, -4, 2, 1, 8}, a0[9], b[3] = {1, -2, 3}, x[3], rc = 0;
    memcpy(a0, a, sizeof a);
    memcpy(x, b, sizeof b);
    fol_error err = {0};
    cr_assert_eq(fol_solve(3, 1, a, 3, x, 1, &rc, &err), FOL_OK, "%s", err.msg);
    double ax[3];
    fol_mulv3(a0, x, ax);
    for (int i = 0; i < 3; i++)
        cr_assert_float_eq(ax[i], b[i], 1e-14);
    /* dgecon estimates 1/(|A|_1 |A^-1|_1); for 3x3 it is exact up to a small factor. */
    double inv[9];
    fol_inv3(a0, inv);
    double n1 = 0, ni = 0;
    for (int j = 0; j < 3; j++) {
        double c1 = 0, ci = 0;
        for (int i = 0; i < 3; i++) {
            c1 += fabs(a0[3 * i + j]);
            ci += fabs(inv[3 * i + j]);
        }
        n1 = fmax(n1, c1);
        ni = fmax(ni, ci);
    }
    double exact = 1.0 / (n1 * ni);
    cr_assert(rc > 0.3 * exact && rc < 3.0 * exact, "rcond %.3g vs %.3g", rc, exact);
}

Test(linalg, solve_singular_is_error)
{
    double s[9] = {1, 2, 3, 2, 4, 6, 0, 0, 1}, b[3] = {1, 2, 3};
    fol_error err = {0};
    cr_assert_eq(fol_solve(3, 1, s, 3, b, 1, NULL, &err), FOL_ENUMERIC);
    cr_assert(strstr(err.msg, "singular") != NULL, "%s", err.msg);
    /* Numerically singular: rcond ~ eps / 4 */
    double t[4] = {1, 1, 1, 1 + 2e-16}, c[2] = {1, 2};
    cr_assert_eq(fol_solve(2, 1, t, 2, c, 1, NULL, &err), FOL_ENUMERIC);
}

Test(linalg, cond2_of_known_matrices)
{
    double d[9] = {3, 0, 0, 0, -2, 0, 0, 0, 0.5}, s[3], cond = 0;
    cr_assert_eq(fol_cond2(3, 3, d, 3, s, &cond, NULL), FOL_OK);
    cr_assert_float_eq(cond, 6.0, 1e-14);
    cr_assert_float_eq(s[0], 3.0, 1e-15);
    cr_assert_float_eq(s[2], 0.5, 1e-15);
    cr_assert_eq(d[4], -2.0, "input must not be modified");
    /* Rectangular with a leading dimension larger than the column count. */
    double r[8] = {1, 0, 99, 99, 0, 1, 99, 99};
    cr_assert_eq(fol_cond2(2, 2, r, 4, NULL, &cond, NULL), FOL_OK);
    cr_assert_float_eq(cond, 1.0, 1e-15);
    double z[4] = {1, 1, 1, 1};
    cr_assert_eq(fol_cond2(2, 2, z, 2, NULL, &cond, NULL), FOL_OK);
    cr_assert(cond > 1e15);
}

Test(linalg, small_determinants)
{
    double a[9] = {4, -2, 1, 3, 6, -4, 2, 1, 8}, c[9];
    memcpy(c, a, sizeof a);
    double d = fol_det_small(3, c); /* (the assertion macros evaluate twice; c is destroyed) */
    cr_assert_float_eq(d, fol_det3(a), 1e-12);
    double p[4] = {0, 1, 1, 0}; /* a swap: det -1, the sign kept */
    d = fol_det_small(2, p);
    cr_assert_eq(d, -1.0);
    double s[4] = {1, 2, 2, 4};
    d = fol_det_small(2, s);
    cr_assert_eq(d, 0.0);
    double z[4] = {0, 1, 0, 2}; /* a zero pivot column */
    d = fol_det_small(2, z);
    cr_assert_eq(d, 0.0);
    /* 6x6: a permuted diagonal diag(1..6) with rows 0 and 5 swapped has det -720 */
    double m[36] = {0};
    for (int i = 0; i < 6; i++)
        m[(i == 0 ? 5 : i == 5 ? 0 : i) * 6 + i] = i + 1;
    d = fol_det_small(6, m);
    cr_assert_float_eq(d, -720.0, 1e-12);
}

typedef struct {
    const double *a, *b;
    double *x;
} solves;

static int solve_item(size_t i, void *vp, fol_error *err)
{
    solves *s = vp;
    if (fol_solve3(s->a + 9 * i, s->b + 3 * i, s->x + 3 * i))
        return fol_error_set(err, FOL_ENUMERIC, "item %zu is singular", i);
    return FOL_OK;
}

Test(linalg, batch_is_bitwise_equal_on_1_and_2_threads_and_names_the_first_failure)
{
    enum { N = 1000 };
    static double a[9 * N], b[3 * N], x1[3 * N], x2[3 * N];
    for (int i = 0; i < N; i++) {
        for (int k = 0; k < 9; k++)
            a[9 * i + k] = sin(1.0 + i * 9 + k) + (k % 4 == 0 ? 3.0 : 0.0);
        for (int k = 0; k < 3; k++)
            b[3 * i + k] = cos(i + k);
    }
    for (int k = 0; k < 9; k++) /* items 7 and 900 singular */
        a[63 + k] = a[9 * 900 + k] = 1.0;
    solves s1 = {a, b, x1}, s2 = {a, b, x2};
    fol_error e1 = {0}, e2 = {0};
    cr_assert_eq(fol_batch_run(N, 1, solve_item, &s1, &e1), FOL_ENUMERIC);
    cr_assert_eq(fol_batch_run(N, 2, solve_item, &s2, &e2), FOL_ENUMERIC);
    cr_assert_str_eq(e1.msg, "item 7 is singular");
    cr_assert_str_eq(e2.msg, "item 7 is singular", "the lowest failing item, whichever thread");
    for (int i = 0; i < N; i++) {
        if (i == 7 || i == 900)
            continue;
        double y[3];
        cr_assert_eq(fol_solve3(a + 9 * i, b + 3 * i, y), 0);
        cr_assert(memcmp(y, x1 + 3 * i, sizeof y) == 0, "item %d differs", i);
        cr_assert(memcmp(y, x2 + 3 * i, sizeof y) == 0, "item %d differs on 2 threads", i);
    }
    cr_assert_eq(fol_batch_run(0, 2, solve_item, &s1, NULL), FOL_OK, "an empty batch");
}

Test(linalg, batch_threads_never_nest)
{
    cr_assert_eq(fol_batch_threads(2, 100), 2);
    cr_assert_eq(fol_batch_threads(4, 3), 3, "no more threads than items");
    cr_assert_eq(fol_batch_threads(2, 0), 1);
    cr_assert(fol_batch_threads(0, 100) >= 1);
    int inside[2] = {-1, -1}, team = 0;
#pragma omp parallel num_threads(2)
    {
        inside[omp_get_thread_num() & 1] = fol_batch_threads(2, 100);
        team = omp_get_num_threads();
    }
    cr_assert_eq(inside[0], 1, "inside a team the batch runs on the calling thread");
    if (team == 2)
        cr_assert_eq(inside[1], 1);
}

Test(linalg, lstsq_two_right_hand_sides)
{
    /* The 5 x 2 system of lstsq_exact_overdetermined_system with a second, inconsistent
     * right-hand side: each column of X is the fit of its own right-hand side. */
    double ar[10] = {1, 0, 0, 1, 1, 1, 2, -1, -1, 3}, ac[10];
    double br[10] = {2, 1, -3, 0, -1, 2, 7, 0, -11, 1}, bc[10], b1[5];
    for (int i = 0; i < 5; i++) {
        b1[i] = br[2 * i + 1];
        for (int j = 0; j < 2; j++) {
            ac[j * 5 + i] = ar[i * 2 + j];
            bc[j * 5 + i] = br[i * 2 + j];
        }
    }
    cr_assert_eq(fol_lstsq_colmajor(5, 2, 2, ac, 5, bc, 5, -1, NULL, NULL, NULL, NULL), FOL_OK);
    cr_assert_float_eq(bc[0], 2.0, 1e-14);
    cr_assert_float_eq(bc[1], -3.0, 1e-14);
    cr_assert_eq(lstsq_rows(5, 2, ar, b1, -1, NULL, NULL, NULL, NULL), FOL_OK);
    cr_assert_float_eq(bc[5], b1[0], 1e-14);
    cr_assert_float_eq(bc[6], b1[1], 1e-14);
    cr_assert_eq(fol_lstsq_colmajor(5, 2, 1, ac, 4, bc, 5, -1, NULL, NULL, NULL, NULL),
                 FOL_EINPUT, "lda < m");
}
