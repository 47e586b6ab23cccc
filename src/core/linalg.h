/* folia: the one dense linear-algebra layer (fit and stability use nothing else).
 *
 * Inline kernels for hot paths: 3x3 (row-major double[9]) and small n x n determinants;
 * LAPACKE wrappers for dense problems (least squares, solves, condition numbers); and
 * fol_batch_run, which spreads independent problems over OpenMP threads, so callers
 * that loop over many small problems hold no threading of their own. */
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

/* Largest order fol_det_small takes. */
#define FOL_DET_SMALL_MAX 8

/* Determinant of the n x n row-major matrix a (n <= FOL_DET_SMALL_MAX; a is destroyed) by
 * Gaussian elimination with partial pivoting.  The row swaps enter the sign, so the result
 * is the continuous determinant, not its modulus; an exactly zero pivot column gives 0.
 * For small matrices in hot loops (the stability stage's 6x6 block of det Q): no
 * allocation and no LAPACK call. */
static inline double fol_det_small(int n, double *a)
{
    double d = 1.0;
    for (int k = 0; k < n; k++) {
        int p = k;
        for (int i = k + 1; i < n; i++)
            if (fabs(a[i * n + k]) > fabs(a[p * n + k]))
                p = i;
        if (a[p * n + k] == 0.0)
            return 0.0;
        if (p != k) {
            for (int j = k; j < n; j++) {
                double t = a[k * n + j]; a[k * n + j] = a[p * n + j]; a[p * n + j] = t;
            }
            d = -d;
        }
        double piv = a[k * n + k];
        d *= piv;
        for (int i = k + 1; i < n; i++) {
            double f = a[i * n + k] / piv;
            if (f != 0.0)
                for (int j = k + 1; j < n; j++)
                    a[i * n + j] -= f * a[k * n + j];
        }
    }
    return d;
}

/* --- LAPACKE/BLAS wrappers (src/core/linalg.c) ------------------------------------------ */
/* Dense matrices are row-major (like the kernels above) unless a name says _colmajor:
 * element (i, j) of a matrix with leading dimension ld is a[i * ld + j], ld >= number of
 * columns.  Sizes are int because
 * LAPACK's are.  Every wrapper returns FOL_OK or a status with a message in err:
 * FOL_EINPUT for bad sizes, FOL_ENOMEM when LAPACKE cannot allocate its workspace,
 * FOL_ENUMERIC for singular or non-convergent problems.  LAPACK runs single-threaded
 * inside the wrappers (small problems: threads cost more than they give, and results stay
 * independent of the thread count); parallelise over problems instead (fol_batch_run). */

/* Dense least squares min ||A X - B||_2 by SVD (LAPACKE_dgelsd), column-major (LAPACK's
 * own layout, so no transposed copy is made: 5x faster for the tall m x 3 systems of the
 * fit than a row-major call, whose transposition costs more than the solve).  A is m x n
 * with lda >= m (destroyed), B is max(m, n) x nrhs with ldb >= max(m, n); on return its
 * first n rows hold X.  Singular values below rcond * s_max count as zero (rcond < 0:
 * machine precision).  s (may be NULL) receives the min(m, n) singular values of A in
 * decreasing order, *rank (may be NULL) the effective rank, *cond (may be NULL) the 2-norm
 * condition s_max / s_min (INFINITY when s_min == 0).  Rank deficiency is not an error
 * here: the caller judges *cond; X is then the minimum-norm solution. */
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

/* Symmetric band matrices (the tissue model's through-thickness problems) in LAPACK's
 * upper band storage, column-major: A(i, j) for max(0, j - kd) <= i <= j at
 * ab[kd + i - j + j * ldab], ldab >= kd + 1 (kd: the superdiagonals).  ab is not modified. */

/* The smallest eigenvalue of the n x n symmetric band matrix (LAPACKE_dsbevx, range 'I',
 * abstol 2 dlamch('S'): the eigenvalue to full accuracy) into *lam. */
int fol_sym_band_eigmin_colmajor(int n, int kd, const double *ab, int ldab, double *lam, fol_error *err);

/* The determinant of the n x n symmetric band matrix scaled by its diagonal,
 * det A / prod_i |A(i, i)| (Hadamard: in [-1, 1]), as *sign (-1, 0, 1) and *logabs =
 * log|.| (-INFINITY when singular), by LU with partial pivoting of its general band copy
 * (LAPACKE_dgbtrf, O(n kd^2)).  Its sign changes where an eigenvalue crosses zero
 * (Sylvester), an order of magnitude cheaper than the eigenvalue itself.  A zero diagonal
 * entry is FOL_EINPUT. */
int fol_sym_band_det_colmajor(int n, int kd, const double *ab, int ldab, int *sign, double *logabs,
                              fol_error *err);

/* --- batches ------------------------------------------------------------------------ */

/* One item of a batch: solve problem i of ctx, writing only item i's outputs; FOL_OK or a
 * status with a message in err. */
typedef int (*fol_batch_item)(size_t i, void *ctx, fol_error *err);

/* The number of threads fol_batch_run gives a batch of count items when asked for
 * `threads` (<= 0: the OpenMP default, omp_get_max_threads()): 1 inside a parallel region
 * (a caller's team is not nested into), never more than count. */
int fol_batch_threads(int threads, size_t count);

/* Run item(i, ctx, .) for every i in [0, count) on fol_batch_threads(threads, count)
 * threads, dynamically scheduled (items may differ in cost).  Every item runs, even after
 * another has failed.  Items that write only their own outputs give the same bits for any
 * thread count.  Returns FOL_OK, or the status of the lowest-numbered failing item with its
 * message in err (whichever thread ran it). */
int fol_batch_run(size_t count, int threads, fol_batch_item item, void *ctx, fol_error *err);

#endif
