/* folia: the one linear-algebra layer.
 *
 * Inline 3x3 kernels for hot paths (row-major double[9]), plus LAPACKE/BLAS wrappers
 * for dense problems (declared below the kernels). */
#ifndef FOLIA_LINALG_H
#define FOLIA_LINALG_H

#include <math.h>
#include <stddef.h>

#include "folia/error.h"

static inline double fol_det3(const double a[9])
{
    return a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) +
           a[2] * (a[3] * a[7] - a[4] * a[6]);
}

/* c = a b */
static inline void fol_mul3(const double a[9], const double b[9], double c[9])
{
    double t[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            t[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
    for (int i = 0; i < 9; i++)
        c[i] = t[i];
}

/* y = a x */
static inline void fol_mulv3(const double a[9], const double x[3], double y[3])
{
    double t0 = a[0] * x[0] + a[1] * x[1] + a[2] * x[2];
    double t1 = a[3] * x[0] + a[4] * x[1] + a[5] * x[2];
    double t2 = a[6] * x[0] + a[7] * x[1] + a[8] * x[2];
    y[0] = t0; y[1] = t1; y[2] = t2;
}

static inline void fol_transpose3(const double a[9], double t[9])
{
    double s[9] = {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]};
    for (int i = 0; i < 9; i++)
        t[i] = s[i];
}

/* inv = a^-1 by the adjugate; returns the determinant (inv untouched if it is 0). */
static inline double fol_inv3(const double a[9], double inv[9])
{
    double c[9] = {
        a[4] * a[8] - a[5] * a[7], a[2] * a[7] - a[1] * a[8], a[1] * a[5] - a[2] * a[4],
        a[5] * a[6] - a[3] * a[8], a[0] * a[8] - a[2] * a[6], a[2] * a[3] - a[0] * a[5],
        a[3] * a[7] - a[4] * a[6], a[1] * a[6] - a[0] * a[7], a[0] * a[4] - a[1] * a[3]};
    double det = a[0] * c[0] + a[1] * c[3] + a[2] * c[6];
    if (det != 0.0)
        for (int i = 0; i < 9; i++)
            inv[i] = c[i] / det;
    return det;
}

/* Solve a x = b by Gaussian elimination with partial pivoting; returns 0 or -1 if singular. */
static inline int fol_solve3(const double a[9], const double b[3], double x[3])
{
    double m[3][4] = {{a[0], a[1], a[2], b[0]}, {a[3], a[4], a[5], b[1]}, {a[6], a[7], a[8], b[2]}};
    for (int k = 0; k < 3; k++) {
        int p = k;
        for (int i = k + 1; i < 3; i++)
            if (fabs(m[i][k]) > fabs(m[p][k]))
                p = i;
        if (m[p][k] == 0.0)
            return -1;
        if (p != k)
            for (int j = 0; j < 4; j++) {
                double t = m[k][j]; m[k][j] = m[p][j]; m[p][j] = t;
            }
        for (int i = k + 1; i < 3; i++) {
            double f = m[i][k] / m[k][k];
            for (int j = k; j < 4; j++)
                m[i][j] -= f * m[k][j];
        }
    }
    for (int i = 2; i >= 0; i--) {
        double s = m[i][3];
        for (int j = i + 1; j < 3; j++)
            s -= m[i][j] * x[j];
        x[i] = s / m[i][i];
    }
    return 0;
}

/* --- LAPACKE/BLAS wrappers (src/linalg.c) ------------------------------------------ */
/* Dense matrices are row-major (like the kernels above): element (i, j) of a matrix with
 * leading dimension ld is a[i * ld + j], ld >= number of columns.  Sizes are int because
 * LAPACK's are.  Every wrapper returns FOL_OK or a status with a message in err:
 * FOL_EINPUT for bad sizes, FOL_ENOMEM when LAPACKE cannot allocate its workspace,
 * FOL_ENUMERIC for singular or non-convergent problems.  LAPACK runs single-threaded
 * inside the wrappers (small problems: threads cost more than they give, and results stay
 * independent of the thread count); parallelise over problems instead (batches, clones). */

/* Dense least squares min ||A X - B||_2 by SVD (LAPACKE_dgelsd).  A is m x n (destroyed),
 * B is max(m, n) x nrhs with ldb >= nrhs; on return its first n rows hold X.  Singular
 * values below rcond * s_max count as zero (rcond < 0: machine precision).  s (may be
 * NULL) receives the min(m, n) singular values of A in decreasing order, *rank (may be
 * NULL) the effective rank, *cond (may be NULL) the 2-norm condition s_max / s_min
 * (INFINITY when s_min == 0).  Rank deficiency is not an error here: the caller judges
 * *cond; X is then the minimum-norm solution. */
int fol_lstsq(int m, int n, int nrhs, double *a, int lda, double *b, int ldb, double rcond,
              double *s, int *rank, double *cond, fol_error *err);

/* fol_lstsq for column-major A (lda >= m) and B (ldb >= max(m, n)): LAPACK's own layout,
 * so no transposed copy is made (5x faster for tall m x 3 systems, where LAPACKE's
 * row-major transposition costs more than the solve). */
int fol_lstsq_colmajor(int m, int n, int nrhs, double *a, int lda, double *b, int ldb,
                       double rcond, double *s, int *rank, double *cond, fol_error *err);

/* Solve A X = B for square A (n x n, destroyed: holds its LU factors) and B n x nrhs
 * (overwritten by X) with LAPACKE_dgesv; *rcond (may be NULL) receives LAPACKE_dgecon's
 * estimate of the reciprocal 1-norm condition number.  Exactly singular A, or
 * rcond < DBL_EPSILON (X would carry no correct digit), is FOL_ENUMERIC. */
int fol_solve(int n, int nrhs, double *a, int lda, double *b, int ldb, double *rcond,
              fol_error *err);

/* 2-norm condition number s_max / s_min of an m x n matrix by SVD (LAPACKE_dgesvd, A is
 * not modified); INFINITY when s_min == 0.  s (may be NULL) receives the min(m, n)
 * singular values in decreasing order. */
int fol_cond2(int m, int n, const double *a, int lda, double *s, double *cond, fol_error *err);

/* Determinant of a square matrix by LU (LAPACKE_dgetrf); A is not modified.  A singular
 * matrix gives *det = 0 and FOL_OK. */
int fol_det(int n, const double *a, int lda, double *det, fol_error *err);

/* Complex determinant by LU (LAPACKE_zgetrf), for the stability stage's det Q = 0 search.
 * To survive entries of very different magnitude it returns det = mant * 2^exp2 with
 * 1 <= |mant| < 2 (mant = 0 and exp2 = 0 for a singular matrix). */
int fol_zdet(int n, const double _Complex *a, int lda, double _Complex *mant, int *exp2,
             fol_error *err);

/* Batch of independent 3x3 solves a_i x_i = b_i (a: 9 count doubles, b and x: 3 count),
 * spread over OpenMP threads when called outside a parallel region (each item is
 * computed alone, so results do not depend on the thread count).  status (may be NULL)
 * receives 0 or -1 (singular, x_i set to NaN) per item; returns the number of singular
 * items. */
size_t fol_solve3_batch(size_t count, const double *a, const double *b, double *x, int *status);


#endif
