/* fit: the growth deformation gradient from fiducial markers (section 2.2, eqns 6-8). */
#include "folia/fit.h"

#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/linalg.h"

static int check_input(const double *ref, const double *cur, size_t m, const char *who,
                       fol_error *err)
{
    if (m < 4)
        return fol_error_set(err, FOL_ENUMERIC,
                             "%s: the growth fit needs at least 4 non-coplanar fiducial markers, "
                             "got %zu",
                             who, m);
    if (m > (size_t)INT_MAX)
        return fol_error_set(err, FOL_EINPUT, "%s: %zu markers exceed LAPACK's int sizes", who,
                             m);
    for (size_t i = 0; i < 3 * m; i++)
        if (!isfinite(ref[i]) || !isfinite(cur[i]))
            return fol_error_set(err, FOL_ENUMERIC,
                                 "%s: marker %zu has a non-finite %s position", who, i / 3,
                                 isfinite(ref[i]) ? "current" : "reference");
    return FOL_OK;
}

static int cond_check(double cond, size_t m, const char *who, fol_error *err)
{
    if (!(cond <= FOL_FIT_COND_MAX))
        return fol_error_set(err, FOL_ENUMERIC,
                             "%s: the %zu fiducial markers are (numerically) coplanar or "
                             "collinear: condition number %.3g of their centred reference "
                             "positions exceeds %.0e, so F is undetermined",
                             who, m, cond, FOL_FIT_COND_MAX);
    return FOL_OK;
}

/* Centroid of m points (3m interleaved) with one correction pass, so centring keeps the
 * digits of the spread even when the clone sits far from the origin. */
static void centroid(const double *p, size_t m, double c[3])
{
    double s[3] = {0, 0, 0};
    for (size_t j = 0; j < m; j++)
        for (int d = 0; d < 3; d++)
            s[d] += p[3 * j + d];
    for (int d = 0; d < 3; d++)
        s[d] /= (double)m;
    double r[3] = {0, 0, 0};
    for (size_t j = 0; j < m; j++)
        for (int d = 0; d < 3; d++)
            r[d] += p[3 * j + d] - s[d];
    for (int d = 0; d < 3; d++)
        c[d] = s[d] + r[d] / (double)m;
}

/* Eqn 8, F = Lambda_t Lambda_0^T (Lambda_0 Lambda_0^T)^-1, in O(m).  For any vectors u_j, v_j,
 *   sum_{j<k} (u_j - u_k)(v_j - v_k)^T = m sum_j (u_j - ubar)(v_j - vbar)^T,
 * so Lambda_t Lambda_0^T = m y_c^T Y_c and Lambda_0 Lambda_0^T = m Y_c^T Y_c with the centred
 * m x 3 matrices Y_c (rows Y_j - Ybar, reference) and y_c (rows y_j - ybar, current): F^T is
 * the least-squares solution of Y_c F^T = y_c, whose normal equations these are.  Solving
 * it by SVD (never forming Y_c^T Y_c or its inverse) keeps cond(Y_c), not its square. */
int fol_fit_points(const double *ref, const double *cur, size_t m, double F[9], double *cond,
                   fol_error *err)
{
    int st = check_input(ref, cur, m, "fol_fit_points", err);
    if (st)
        return st;
    double *a = malloc(6 * m * sizeof *a);
    if (!a)
        return fol_error_set(err, FOL_ENOMEM, "fol_fit_points: no memory for %zu markers", m);
    double *b = a + 3 * m;
    double c0[3], ct[3];
    centroid(ref, m, c0);
    centroid(cur, m, ct);
    /* Column-major (LAPACK's layout): column d of Y_c is a[d m .. d m + m). */
    for (size_t j = 0; j < m; j++)
        for (int d = 0; d < 3; d++) {
            a[(size_t)d * m + j] = ref[3 * j + d] - c0[d];
            b[(size_t)d * m + j] = cur[3 * j + d] - ct[d];
        }
    double k = INFINITY;
    int rank = 0;
    st = fol_lstsq_colmajor((int)m, 3, 3, a, (int)m, b, (int)m, -1.0, NULL, &rank, &k, err);
    if (st == FOL_OK) {
        if (cond)
            *cond = k;
        st = cond_check(k, m, "fol_fit_points", err);
    } else {
        fol_error_prefix(err, "fol_fit_points (%zu markers): ", m);
    }
    if (st == FOL_OK) {
        /* X = F^T sits in the first 3 rows of b, column-major: X[i][j] = b[j m + i] is
         * F[j][i], so F row j is column j of X. */
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                F[3 * j + i] = b[(size_t)j * m + i];
    }
    free(a);
    return st;
}

/* Eqns 6-8 literally: the pair-connecting vectors lambda_0 = Y_j - Y_k, lambda_t = y_j - y_k
 * of all n = m(m-1)/2 pairs are the columns of Lambda_0, Lambda_t (eqn 6); F Lambda_0 =
 * Lambda_t (eqn 7) in the least-squares sense is eqn 8.  The 3 x n arrays are never stored:
 * only the 3 x 3 products are accumulated. */
int fol_fit_points_pairs(const double *ref, const double *cur, size_t m, double F[9],
                         double *cond, fol_error *err)
{
    int st = check_input(ref, cur, m, "fol_fit_points_pairs", err);
    if (st)
        return st;
    double l00[9] = {0}, lt0[9] = {0};
    for (size_t j = 0; j < m; j++)
        for (size_t k = j + 1; k < m; k++) {
            double u[3], v[3];
            for (int d = 0; d < 3; d++) {
                u[d] = ref[3 * j + d] - ref[3 * k + d];
                v[d] = cur[3 * j + d] - cur[3 * k + d];
            }
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++) {
                    l00[3 * r + c] += u[r] * u[c];
                    lt0[3 * r + c] += v[r] * u[c];
                }
        }
    double k2;
    st = fol_cond2(3, 3, l00, 3, NULL, &k2, err);
    if (st)
        return fol_error_prefix(err, "fol_fit_points_pairs: ");
    double k = sqrt(k2);
    if (cond)
        *cond = k;
    if ((st = cond_check(k, m, "fol_fit_points_pairs", err)))
        return st;
    /* F L00 = Lt0 with L00 symmetric: L00 F^T = Lt0^T, the columns of F^T being the rows
     * of F. */
    double x[9];
    fol_transpose3(lt0, x);
    st = fol_solve(3, 3, l00, 3, x, 3, NULL, err);
    if (st)
        return fol_error_prefix(err, "fol_fit_points_pairs: ");
    fol_transpose3(x, F);
    return FOL_OK;
}

typedef struct {
    const double *const *ref, *const *cur;
    const size_t *m;
    double *F, *cond;
    int *status;
} fit_batch;

static int fit_item(size_t i, void *vp, fol_error *err)
{
    fit_batch *b = vp;
    double k = INFINITY;
    int st = fol_fit_points(b->ref[i], b->cur[i], b->m[i], b->F + 9 * i, &k, err);
    if (b->cond)
        b->cond[i] = k;
    if (b->status)
        b->status[i] = st;
    if (st)
        fol_error_prefix(err, "marker set %zu: ", i);
    return st;
}

int fol_fit_points_batch(size_t count, const double *const *ref, const double *const *cur,
                         const size_t *m, int threads, double *F, double *cond, int *status,
                         fol_error *err)
{
    fit_batch b = {ref, cur, m, F, cond, status};
    return fol_batch_run(count, threads, fit_item, &b, err);
}

int fol_fit_clone(const fol_clone *c, double F[9], double *cond, fol_error *err)
{
    size_t m = c->n_markers;
    if (m < 4)
        return fol_error_set(err, FOL_ENUMERIC,
                             "fol_fit_clone: the growth fit needs at least 4 non-coplanar "
                             "fiducial markers, the clone has %zu",
                             m);
    if (!c->marker_ref)
        return fol_error_set(err, FOL_EINPUT,
                             "fol_fit_clone: marker reference positions were never recorded");
    double *cur = malloc(3 * m * sizeof *cur);
    unsigned char *seen = calloc(m, 1);
    if (!cur || !seen) {
        free(cur);
        free(seen);
        return fol_error_set(err, FOL_ENOMEM, "fol_fit_clone: no memory for %zu markers", m);
    }
    int st = FOL_OK;
    size_t found = 0;
    for (size_t i = 0; i < c->n && st == FOL_OK; i++) {
        int32_t k = c->marker[i];
        if (k < 0)
            continue;
        if ((size_t)k >= m || seen[k]) {
            st = fol_error_set(err, FOL_EINPUT,
                               "fol_fit_clone: cell %zu carries marker %d, which is %s", i,
                               (int)k, (size_t)k >= m ? "out of range" : "already carried");
            break;
        }
        seen[k] = 1;
        found++;
        memcpy(cur + 3 * (size_t)k, c->pos + 3 * i, 3 * sizeof *cur);
    }
    if (st == FOL_OK && found != m)
        st = fol_error_set(err, FOL_EINPUT,
                           "fol_fit_clone: only %zu of %zu fiducial markers are carried by a cell",
                           found, m);
    if (st == FOL_OK)
        st = fol_fit_points(c->marker_ref, cur, m, F, cond, err);
    free(cur);
    free(seen);
    return st;
}
