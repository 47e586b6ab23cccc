/* folia: the curved tissue domain's map, quadrature and element (see
 * src/tissue_curved.h). */
#include <math.h>
#include <string.h>

#include "src/tissue_curved.h"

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

void fol_tissue_curved_rule(const fol_tissue_arc *g, const fol_spline *sx, const fol_spline *sz, int ez, int n,
                            fol_tissue_cqp *q)
{
    double gx[8], gw[8], Nx[8][FOL_SPLINE_MAX_P + 1], dNx[8][FOL_SPLINE_MAX_P + 1];
    double Nz[FOL_SPLINE_MAX_P + 1], dNz[FOL_SPLINE_MAX_P + 1];
    fol_gauss_legendre(n, gx, gw);
    const int p1 = sx->p + 1;
    const double x0 = fol_spline_el_lo(sx, 0), hx = fol_spline_el_hi(sx, 0) - x0;
    const double z0 = fol_spline_el_lo(sz, ez), hz = fol_spline_el_hi(sz, ez) - z0;
    for (int i = 0; i < n; i++)
        fol_spline_eval(sx, 0, x0 + gx[i] * hx, Nx[i], dNx[i]);
    for (int k = 0; k < n; k++) {
        const double z = z0 + gx[k] * hz, r = g->R - 1.0 + z;
        fol_spline_eval(sz, ez, z, Nz, dNz);
        for (int i = 0; i < n; i++) {
            fol_tissue_cqp *Q = &q[k * n + i];
            /* dA = r dr dtheta = (r / R_m) dz dxi; d/dtheta = R_m d/dxi */
            Q->w = gw[i] * gw[k] * hx * hz * r / g->Rm;
            Q->inv_r = 1.0 / r;
            for (int az = 0; az < p1; az++)
                for (int ax = 0; ax < p1; ax++) {
                    const int a = az * p1 + ax;
                    Q->N[a] = Nx[i][ax] * Nz[az];
                    Q->ds[a] = g->Rm / r * dNx[i][ax] * Nz[az];
                    Q->dr[a] = Nx[i][ax] * dNz[az];
                }
        }
    }
}

/* B[(a*2 + c)*4 + iJ] = dF_iJ / du_(a c) of the local-frame F (F00 = F_tt, F01 = F_tr,
 * F10 = F_rt, F11 = F_rr; see the header) */
static void strain_matrix(int nb, const fol_tissue_cqp *q, double *B)
{
    for (int a = 0; a < nb; a++) {
        double *bt = &B[(a * 2) * 4], *br = &B[(a * 2 + 1) * 4];
        const double Nr = q->N[a] * q->inv_r;
        bt[0] = q->ds[a];
        bt[1] = q->dr[a];
        bt[2] = -Nr;
        bt[3] = 0.0;
        br[0] = Nr;
        br[1] = 0.0;
        br[2] = q->ds[a];
        br[3] = q->dr[a];
    }
}

/* one rule of one part: W, R += w B^T P, K += w B^T A B */
static int integrate(int nb, const double *u, const fol_tissue_mat *m, int part, const fol_tissue_cqp *q, int nq,
                     double *W, double *R, double *K)
{
    const int n = 2 * nb;
    double B[FOL_TISSUE_CURVED_MAX_NB * 2 * 4], AB[4 * FOL_TISSUE_CURVED_MAX_NB * 2];
    for (int g = 0; g < nq; g++) {
        double F[4] = {1.0, 0.0, 0.0, 1.0}, w = 0.0, P[4], A[16];
        strain_matrix(nb, &q[g], B);
        for (int r = 0; r < n; r++)
            for (int iJ = 0; iJ < 4; iJ++)
                F[iJ] += B[r * 4 + iJ] * u[r];
        if (fol_tissue_point(2, F, m, part, &w, R ? P : NULL, K ? A : NULL))
            return -1;
        if (W)
            *W += q[g].w * w;
        if (R)
            for (int r = 0; r < n; r++)
                R[r] += q[g].w * (P[0] * B[r * 4] + P[1] * B[r * 4 + 1] + P[2] * B[r * 4 + 2] + P[3] * B[r * 4 + 3]);
        if (!K)
            continue;
        for (int iJ = 0; iJ < 4; iJ++)
            for (int s = 0; s < n; s++) {
                double v = 0.0;
                for (int kL = 0; kL < 4; kL++)
                    v += A[iJ * 4 + kL] * B[s * 4 + kL];
                AB[iJ * n + s] = q[g].w * v;
            }
        for (int r = 0; r < n; r++)
            for (int s = 0; s < n; s++)
                K[r * n + s] += B[r * 4] * AB[s] + B[r * 4 + 1] * AB[n + s] + B[r * 4 + 2] * AB[2 * n + s] +
                                B[r * 4 + 3] * AB[3 * n + s];
    }
    return 0;
}

int fol_tissue_curved_element(int nb, const double *u, const fol_tissue_mat *m, const fol_tissue_cqp *qs, int ns,
                              const fol_tissue_cqp *qb, int nbq, double *W, double *R, double *K)
{
    if (qs == qb && ns == nbq)
        return integrate(nb, u, m, FOL_TISSUE_BOTH, qs, ns, W, R, K);
    if (integrate(nb, u, m, FOL_TISSUE_SHEAR, qs, ns, W, R, K) || integrate(nb, u, m, FOL_TISSUE_BULK, qb, nbq, W, R, K))
        return -1;
    return 0;
}
