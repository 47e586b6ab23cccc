/* linalg: LAPACKE wrappers with status codes, messages and condition estimates, and the
 * deterministic OpenMP batch. */
#include "core/linalg.h"

#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <lapacke.h>
#include <omp.h>

#include "core/par.h"

/* LAPACK runs single-threaded inside every wrapper.  folia's dense problems are small
 * (m x 3 fits, stability matrices of order ~10), where OpenBLAS threads cost far more
 * than they give: a 3x3 dgesvd took 30 us on one thread and 12 ms on two on a loaded
 * 2-core machine, the m = 1e5 fit 7 ms against 140 ms.  One thread also makes every
 * result independent of the thread count (fol_lib_threads_begin, src/core/par.h). */
#define SERIAL_BEGIN int fol_nt_saved_ = fol_lib_threads_begin(1)
#define SERIAL_END fol_lib_threads_end(fol_nt_saved_)

/* Translate a LAPACKE info code into a folia status with a message naming the routine. */
static int lapack_status(lapack_int info, const char *routine, fol_error *err)
{
    if (info == 0)
        return FOL_OK;
    if (info == LAPACK_WORK_MEMORY_ERROR || info == LAPACK_TRANSPOSE_MEMORY_ERROR)
        return fol_error_set(err, FOL_ENOMEM, "%s: LAPACKE could not allocate its workspace",
                             routine);
    if (info < 0)
        return fol_error_set(err, FOL_EINPUT, "%s: argument %d had an illegal value", routine,
                             (int)-info);
    return fol_error_set(err, FOL_ENUMERIC, "%s: failed with info = %d", routine, (int)info);
}

static int check_dims(int m, int n, int ld, const char *what, fol_error *err)
{
    if (m < 0 || n < 0)
        return fol_error_set(err, FOL_EINPUT, "%s: negative size %d x %d", what, m, n);
    if (ld < (n > 1 ? n : 1))
        return fol_error_set(err, FOL_EINPUT, "%s: leading dimension %d < %d columns", what, ld,
                             n);
    return FOL_OK;
}

int fol_lstsq_colmajor(int m, int n, int nrhs, double *a, int lda, double *b, int ldb,
                       double rcond, double *s, int *rank, double *cond, fol_error *err)
{
    int st, mb = m > n ? m : n;
    if ((st = check_dims(n, m, lda, "fol_lstsq_colmajor (A)", err)) ||
        (st = check_dims(nrhs, mb, ldb, "fol_lstsq_colmajor (B)", err)))
        return st;
    if (m == 0 || n == 0)
        return fol_error_set(err, FOL_EINPUT, "fol_lstsq: empty %d x %d system", m, n);
    int k = m < n ? m : n;
    double sbuf[16];
    double *sv = k <= 16 ? sbuf : malloc((size_t)k * sizeof *sv);
    if (!sv)
        return fol_error_set(err, FOL_ENOMEM, "fol_lstsq: no memory for %d singular values", k);
    lapack_int r = 0;
    SERIAL_BEGIN;
    lapack_int info = LAPACKE_dgelsd(LAPACK_COL_MAJOR, m, n, nrhs, a, lda, b, ldb, sv, rcond, &r);
    SERIAL_END;
    st = lapack_status(info, "LAPACKE_dgelsd", err);
    if (st == FOL_OK) {
        if (s)
            memcpy(s, sv, (size_t)k * sizeof *sv);
        if (rank)
            *rank = (int)r;
        if (cond)
            *cond = sv[k - 1] > 0.0 ? sv[0] / sv[k - 1] : INFINITY;
    }
    if (sv != sbuf)
        free(sv);
    return st;
}

int fol_solve(int n, int nrhs, double *a, int lda, double *b, int ldb, double *rcond,
              fol_error *err)
{
    int st;
    if ((st = check_dims(n, n, lda, "fol_solve (A)", err)) ||
        (st = check_dims(n, nrhs, ldb, "fol_solve (B)", err)))
        return st;
    if (n == 0)
        return fol_error_set(err, FOL_EINPUT, "fol_solve: empty system");
    lapack_int pbuf[16];
    lapack_int *piv = n <= 16 ? pbuf : malloc((size_t)n * sizeof *piv);
    if (!piv)
        return fol_error_set(err, FOL_ENOMEM, "fol_solve: no memory for %d pivots", n);
    /* dgecon needs the norm of A before dgesv overwrites it with its factors. */
    SERIAL_BEGIN;
    double anorm = LAPACKE_dlange(LAPACK_ROW_MAJOR, '1', n, n, a, lda);
    lapack_int info = LAPACKE_dgesv(LAPACK_ROW_MAJOR, n, nrhs, a, lda, piv, b, ldb);
    double rc = 0.0;
    if (info > 0) {
        st = fol_error_set(err, FOL_ENUMERIC,
                           "fol_solve: %d x %d matrix is singular (zero pivot U(%d,%d))", n, n,
                           (int)info, (int)info);
    } else if ((st = lapack_status(info, "LAPACKE_dgesv", err)) == FOL_OK) {
        info = LAPACKE_dgecon(LAPACK_ROW_MAJOR, '1', n, a, lda, anorm, &rc);
        st = lapack_status(info, "LAPACKE_dgecon", err);
        if (st == FOL_OK && !(rc >= DBL_EPSILON))
            st = fol_error_set(err, FOL_ENUMERIC,
                               "fol_solve: %d x %d matrix is numerically singular "
                               "(reciprocal condition %.3g < machine epsilon)",
                               n, n, rc);
    }
    SERIAL_END;
    if (rcond)
        *rcond = rc;
    if (piv != pbuf)
        free(piv);
    return st;
}

static int check_band(int n, int kd, int ldab, const char *what, fol_error *err)
{
    if (n < 1 || kd < 0 || kd >= n)
        return fol_error_set(err, FOL_EINPUT, "%s: bad band size n = %d, kd = %d", what, n, kd);
    if (ldab < kd + 1)
        return fol_error_set(err, FOL_EINPUT, "%s: ldab = %d < kd + 1 = %d", what, ldab, kd + 1);
    return FOL_OK;
}

int fol_sym_band_eigmin_colmajor(int n, int kd, const double *ab, int ldab, double *lam, fol_error *err)
{
    int st = check_band(n, kd, ldab, "fol_sym_band_eigmin", err);
    if (st)
        return st;
    /* dsbevx overwrites the band (its tridiagonal reduction): work on a copy */
    double *a = malloc((size_t)ldab * n * sizeof *a), *w = malloc((size_t)n * sizeof *w);
    lapack_int *ifail = malloc((size_t)n * sizeof *ifail);
    if (!a || !w || !ifail) {
        free(a), free(w), free(ifail);
        return fol_error_set(err, FOL_ENOMEM, "fol_sym_band_eigmin: no memory for n = %d", n);
    }
    memcpy(a, ab, (size_t)ldab * n * sizeof *a);
    lapack_int m = 0;
    double q = 0.0, z = 0.0;
    SERIAL_BEGIN;
    lapack_int info = LAPACKE_dsbevx(LAPACK_COL_MAJOR, 'N', 'I', 'U', n, kd, a, ldab, &q, 1, 0.0, 0.0, 1, 1,
                                     2.0 * LAPACKE_dlamch('S'), &m, w, &z, 1, ifail);
    SERIAL_END;
    st = lapack_status(info, "LAPACKE_dsbevx", err);
    if (!st && m != 1)
        st = fol_error_set(err, FOL_ENUMERIC, "LAPACKE_dsbevx: %d eigenvalues found, 1 asked", (int)m);
    if (!st)
        *lam = w[0];
    free(a), free(w), free(ifail);
    return st;
}

/* log|det| of the symmetric positive definite band matrix ab by Cholesky (LAPACK dpbtrf
 * on a copy in g; LAPACK's own interface: LAPACKE's NaN check of the band would cost a
 * fifth of the factorisation); 0 when it is not positive definite */
static int band_cholesky_logdet(int n, int kd, const double *ab, int ldab, double *g, double *logdet)
{
    for (int j = 0; j < n; j++)
        memcpy(g + (size_t)j * (kd + 1), ab + (size_t)j * ldab, (size_t)(kd + 1) * sizeof *g);
    lapack_int N = n, KD = kd, LD = kd + 1, info = 0;
    LAPACK_dpbtrf("U", &N, &KD, g, &LD, &info);
    if (info != 0)
        return 0;
    double l = 0.0;
    for (int j = 0; j < n; j++)
        l += log(g[kd + (size_t)j * (kd + 1)]);
    *logdet = 2.0 * l;
    return 1;
}

/* sign and log|det| of the symmetric band matrix ab by LU with partial pivoting of its
 * general band copy g (ld = 3 kd + 1 rows; LAPACK dgbtrf); sign 0 when singular */
static int band_lu_logdet(int n, int kd, const double *ab, int ldab, double *g, lapack_int *ipiv, int *sign,
                          double *logdet)
{
    const int ld = 3 * kd + 1;
    memset(g, 0, (size_t)ld * n * sizeof *g);
    for (int j = 0; j < n; j++)
        for (int i = j - kd > 0 ? j - kd : 0; i <= j; i++) {
            double v = ab[kd + i - j + (size_t)j * ldab];
            g[2 * kd + i - j + (size_t)j * ld] = v;  /* A(i, j), row kl + ku + i - j */
            g[2 * kd + j - i + (size_t)i * ld] = v;  /* A(j, i) */
        }
    lapack_int N = n, KL = kd, LD = ld, info = 0;
    LAPACK_dgbtrf(&N, &N, &KL, &KL, g, &LD, ipiv, &info);
    if (info < 0)
        return (int)info;
    /* info > 0: an exactly zero pivot, a singular matrix */
    int sg = info > 0 ? 0 : 1;
    double la = 0.0;
    for (int j = 0; j < n && sg; j++) {
        double u = g[2 * kd + (size_t)j * ld];
        la += log(fabs(u));
        if ((u < 0.0) != (ipiv[j] != j + 1)) /* a negative pivot or a row swap flips the sign */
            sg = -sg;
    }
    *sign = sg;
    *logdet = la;
    return 0;
}

int fol_sym_band_det_colmajor(int n, int kd, const double *ab, int ldab, int *sign, double *logabs,
                              fol_error *err)
{
    int st = check_band(n, kd, ldab, "fol_sym_band_det", err);
    if (st)
        return st;
    double log_diag = 0.0;
    for (int j = 0; j < n; j++) {
        double d = ab[kd + (size_t)j * ldab];
        if (d == 0.0)
            return fol_error_set(err, FOL_EINPUT, "fol_sym_band_det: zero diagonal entry %d", j);
        log_diag += log(fabs(d));
    }
    const size_t ng = (size_t)(3 * kd + 1) * n;
    double gbuf[4096];
    double *g = ng <= sizeof gbuf / sizeof *gbuf ? gbuf : malloc(ng * sizeof *g);
    lapack_int ibuf[512];
    lapack_int *ipiv = n <= 512 ? ibuf : malloc((size_t)n * sizeof *ipiv);
    if (!g || !ipiv) {
        if (g != gbuf) free(g);
        if (ipiv != ibuf) free(ipiv);
        return fol_error_set(err, FOL_ENOMEM, "fol_sym_band_det: no memory for n = %d", n);
    }
    /* positive definite (the stable side, most calls of an onset search): Cholesky, a
     * quarter of the LU's work; else the LU for the sign */
    double ld = 0.0;
    int sg = 1, info = 0;
    SERIAL_BEGIN;
    if (!band_cholesky_logdet(n, kd, ab, ldab, g, &ld))
        info = band_lu_logdet(n, kd, ab, ldab, g, ipiv, &sg, &ld);
    SERIAL_END;
    if (info < 0)
        st = lapack_status(info, "LAPACK dgbtrf", err);
    else {
        *sign = sg;
        *logabs = sg ? ld - log_diag : -INFINITY;
    }
    if (g != gbuf) free(g);
    if (ipiv != ibuf) free(ipiv);
    return st;
}

int fol_cond2(int m, int n, const double *a, int lda, double *s, double *cond, fol_error *err)
{
    int st = check_dims(m, n, lda, "fol_cond2", err);
    if (st)
        return st;
    if (m == 0 || n == 0)
        return fol_error_set(err, FOL_EINPUT, "fol_cond2: empty %d x %d matrix", m, n);
    int k = m < n ? m : n;
    size_t na = (size_t)m * (size_t)n;
    double *c = malloc((na + 2 * (size_t)k) * sizeof *c);
    if (!c)
        return fol_error_set(err, FOL_ENOMEM, "fol_cond2: no memory for a %d x %d copy", m, n);
    for (int i = 0; i < m; i++)
        memcpy(c + (size_t)i * n, a + (size_t)i * lda, (size_t)n * sizeof *c);
    double *sv = c + na, *superb = sv + k;
    SERIAL_BEGIN;
    lapack_int info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'N', m, n, c, n, sv, NULL, 1, NULL, 1,
                                     superb);
    SERIAL_END;
    if (info > 0)
        st = fol_error_set(err, FOL_ENUMERIC, "LAPACKE_dgesvd: %d superdiagonals did not converge",
                           (int)info);
    else
        st = lapack_status(info, "LAPACKE_dgesvd", err);
    if (st == FOL_OK) {
        if (s)
            memcpy(s, sv, (size_t)k * sizeof *sv);
        if (cond)
            *cond = sv[k - 1] > 0.0 ? sv[0] / sv[k - 1] : INFINITY;
    }
    free(c);
    return st;
}

int fol_batch_threads(int threads, size_t count)
{
    if (threads <= 0)
        threads = omp_get_max_threads();
    if (omp_in_parallel())
        threads = 1; /* the caller's team already holds the cores: no nested team */
    if ((size_t)threads > count)
        threads = count > 0 ? (int)count : 1;
    return threads;
}

int fol_batch_run(size_t count, int threads, fol_batch_item item, void *ctx, fol_error *err)
{
    int nt = fol_batch_threads(threads, count);
    size_t first = SIZE_MAX; /* lowest failing item, its status and message */
    int first_rc = FOL_OK;
    fol_error first_err = {0};
    if (nt == 1) {
        /* no parallel construct at all: even an inactive nested region costs libgomp a
         * team start (and the onset's grid runs inside the curve's team) */
        fol_error e = {0};
        for (size_t i = 0; i < count; i++) {
            int rc = item(i, ctx, &e);
            if (rc != FOL_OK && first == SIZE_MAX) {
                first = i;
                first_rc = rc;
                first_err = e;
            }
            if (rc != FOL_OK)
                fol_error_clear(&e);
        }
    } else {
#pragma omp parallel num_threads(nt)
        {
            fol_error e = {0};
#pragma omp for schedule(dynamic, 1)
            for (size_t i = 0; i < count; i++) {
                int rc = item(i, ctx, &e);
                if (rc != FOL_OK) {
#pragma omp critical(fol_batch_first)
                    if (i < first) {
                        first = i;
                        first_rc = rc;
                        first_err = e;
                    }
                    fol_error_clear(&e);
                }
            }
        }
    }
    if (first_rc != FOL_OK && err)
        *err = first_err;
    return first_rc;
}
