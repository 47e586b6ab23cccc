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

#endif
