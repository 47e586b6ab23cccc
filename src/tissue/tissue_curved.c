/* folia: the curved tissue domain's map, quadrature and element (see
 * src/tissue/tissue_curved.h). */
#include <math.h>
#include <string.h>

#include "tissue/tissue_curved.h"

void fol_tissue_curved_map(const fol_tissue_arc *g, double xi, double z, double X[2], double Q[4])
{
    const double th = xi / g->Rm, r = g->R - 1.0 + z, s = sin(th), c = cos(th);
    X[0] = r * s;
    X[1] = r * c;
    if (Q) { /* columns e_theta = (cos, -sin), e_r = (sin, cos) */
        Q[0] = c;
        Q[1] = s;
        Q[2] = -s;
        Q[3] = c;
    }
}

void fol_tissue_curved_rule(const fol_tissue_arc *g, const fol_spline *sx, const fol_spline *sy, const fol_spline *sz,
                            int ez, int n, fol_tissue_cqp *q)
{
    double gx[8], gw[8], Nx[8][FOL_SPLINE_MAX_P + 1], dNx[8][FOL_SPLINE_MAX_P + 1];
    double Ny[8][FOL_SPLINE_MAX_P + 1] = {{1.0}}, dNy[8][FOL_SPLINE_MAX_P + 1] = {{0.0}};
    double Nz[FOL_SPLINE_MAX_P + 1], dNz[FOL_SPLINE_MAX_P + 1];
    fol_gauss_legendre(n, gx, gw);
    const int p1 = sx->p + 1, py = sy ? p1 : 1, ny = sy ? n : 1;
    const double x0 = fol_spline_el_lo(sx, 0), hx = fol_spline_el_hi(sx, 0) - x0;
    const double z0 = fol_spline_el_lo(sz, ez), hz = fol_spline_el_hi(sz, ez) - z0;
    double hy = 1.0;
    for (int i = 0; i < n; i++)
        fol_spline_eval(sx, 0, x0 + gx[i] * hx, Nx[i], dNx[i]);
    if (sy) {
        const double y0 = fol_spline_el_lo(sy, 0);
        hy = fol_spline_el_hi(sy, 0) - y0;
        for (int j = 0; j < n; j++)
            fol_spline_eval(sy, 0, y0 + gx[j] * hy, Ny[j], dNy[j]);
    }
    for (int k = 0; k < n; k++) {
        const double z = z0 + gx[k] * hz, r = g->R - 1.0 + z;
        fol_spline_eval(sz, ez, z, Nz, dNz);
        for (int j = 0; j < ny; j++)
            for (int i = 0; i < n; i++) {
                fol_tissue_cqp *Q = &q[(k * ny + j) * n + i];
                /* dA = r dr dtheta = (r / R_m) dz dxi; d/dtheta = R_m d/dxi */
                Q->w = gw[i] * gw[k] * hx * hz * r / g->Rm * (sy ? gw[j] * hy : 1.0);
                Q->inv_r = 1.0 / r;
                for (int az = 0; az < p1; az++)
                    for (int ay = 0; ay < py; ay++)
                        for (int ax = 0; ax < p1; ax++) {
                            const int a = (az * py + ay) * p1 + ax;
                            Q->N[a] = Nx[i][ax] * Ny[j][ay] * Nz[az];
                            Q->ds[a] = g->Rm / r * dNx[i][ax] * Ny[j][ay] * Nz[az];
                            Q->dy[a] = Nx[i][ax] * dNy[j][ay] * Nz[az];
                            Q->dr[a] = Nx[i][ax] * Ny[j][ay] * dNz[az];
                        }
            }
    }
}

/* B[(a*d + c)*d*d + i*d + J] = dF_iJ / du_(a c) of the local-frame F (components and
 * directions theta, (axis,) r; see the header): the gradient of each polar component,
 * and the frame's turning, u_r / r into F_tt and -u_t / r into F_rt */
static void strain_matrix(int d, int nb, const fol_tissue_cqp *q, double *B)
{
    const int dd = d * d;
    memset(B, 0, (size_t)(nb * d * dd) * sizeof *B);
    for (int a = 0; a < nb; a++) {
        const double D[3] = {q->ds[a], d == 3 ? q->dy[a] : q->dr[a], q->dr[a]}, Nr = q->N[a] * q->inv_r;
        for (int c = 0; c < d; c++) {
            double *b = &B[(a * d + c) * dd];
            for (int J = 0; J < d; J++)
                b[c * d + J] = D[J];
        }
        B[(a * d) * dd + (d - 1) * d] -= Nr; /* u_t: F_rt */
        B[(a * d + d - 1) * dd] += Nr;       /* u_r: F_tt */
    }
}

/* one rule of one part: W, R += w B^T P, K += w B^T A B */
static int integrate(int d, int nb, const double *u, const fol_tissue_mat *m, int part, const fol_tissue_cqp *q,
                     int nq, double *W, double *R, double *K)
{
    const int n = d * nb, dd = d * d;
    double B[FOL_TISSUE_CURVED_MAX_NB * 3 * 9], AB[9 * FOL_TISSUE_CURVED_MAX_NB * 3];
    for (int g = 0; g < nq; g++) {
        double F[9] = {0}, w = 0.0, P[9], A[81];
        for (int i = 0; i < d; i++)
            F[i * d + i] = 1.0;
        strain_matrix(d, nb, &q[g], B);
        for (int r = 0; r < n; r++)
            for (int iJ = 0; iJ < dd; iJ++)
                F[iJ] += B[r * dd + iJ] * u[r];
        if (fol_tissue_point(d, F, m, part, &w, R ? P : NULL, K ? A : NULL))
            return -1;
        if (W)
            *W += q[g].w * w;
        if (R)
            for (int r = 0; r < n; r++) {
                double v = 0.0;
                for (int iJ = 0; iJ < dd; iJ++)
                    v += P[iJ] * B[r * dd + iJ];
                R[r] += q[g].w * v;
            }
        if (!K)
            continue;
        for (int iJ = 0; iJ < dd; iJ++)
            for (int s = 0; s < n; s++) {
                double v = 0.0;
                for (int kL = 0; kL < dd; kL++)
                    v += A[iJ * dd + kL] * B[s * dd + kL];
                AB[iJ * n + s] = q[g].w * v;
            }
        /* the upper triangle (s >= r; B has d + 1 non-zeros of d^2 per row), mirrored
         * by the caller */
        for (int r = 0; r < n; r++)
            for (int iJ = 0; iJ < dd; iJ++) {
                const double b = B[r * dd + iJ];
                if (b != 0.0)
                    for (int s = r; s < n; s++)
                        K[r * n + s] += b * AB[iJ * n + s];
            }
    }
    return 0;
}

/* K's lower triangle from its upper one (A has the major symmetry) */
static void mirror(int n, double *K)
{
    for (int r = 0; r < n; r++)
        for (int s = r + 1; s < n; s++)
            K[s * n + r] = K[r * n + s];
}

int fol_tissue_curved_element(int d, int nb, const double *u, const fol_tissue_mat *m, const fol_tissue_cqp *qs,
                              int ns, const fol_tissue_cqp *qb, int nbq, double *W, double *R, double *K)
{
    int rc;
    if (qs == qb && ns == nbq)
        rc = integrate(d, nb, u, m, FOL_TISSUE_BOTH, qs, ns, W, R, K);
    else
        rc = integrate(d, nb, u, m, FOL_TISSUE_SHEAR, qs, ns, W, R, K) ||
             integrate(d, nb, u, m, FOL_TISSUE_BULK, qb, nbq, W, R, K);
    if (rc)
        return -1;
    if (K)
        mirror(d * nb, K);
    return 0;
}
