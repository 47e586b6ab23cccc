/* folia: neo-Hookean growth at a point and on an element (see src/tissue_elem.h). */
#include <math.h>
#include <string.h>

#include "src/tissue_elem.h"

static double det_inv(int d, const double *F, double *Fi)
{
    double det;
    if (d == 2) {
        det = F[0] * F[3] - F[1] * F[2];
        if (!(det > 0))
            return det;
        Fi[0] = F[3] / det;
        Fi[1] = -F[1] / det;
        Fi[2] = -F[2] / det;
        Fi[3] = F[0] / det;
        return det;
    }
    double c00 = F[4] * F[8] - F[5] * F[7], c01 = F[5] * F[6] - F[3] * F[8], c02 = F[3] * F[7] - F[4] * F[6];
    det = F[0] * c00 + F[1] * c01 + F[2] * c02;
    if (!(det > 0))
        return det;
    Fi[0] = c00 / det;
    Fi[1] = (F[2] * F[7] - F[1] * F[8]) / det;
    Fi[2] = (F[1] * F[5] - F[2] * F[4]) / det;
    Fi[3] = c01 / det;
    Fi[4] = (F[0] * F[8] - F[2] * F[6]) / det;
    Fi[5] = (F[2] * F[3] - F[0] * F[5]) / det;
    Fi[6] = c02 / det;
    Fi[7] = (F[1] * F[6] - F[0] * F[7]) / det;
    Fi[8] = (F[0] * F[4] - F[1] * F[3]) / det;
    return det;
}

int fol_tissue_point(int d, const double *F, const fol_tissue_mat *m, int part, double *W, double *P,
                     double *A)
{
    double Fe[9], Fi[9];
    double Jg = 1.0;
    for (int J = 0; J < d; J++)
        Jg *= m->g[J];
    for (int i = 0; i < d; i++)
        for (int J = 0; J < d; J++)
            Fe[i * d + J] = F[i * d + J] / m->g[J];
    double fo = 1.0; /* elastic out-of-plane stretch (d = 2) */
    if (d == 2) {
        Jg *= m->g_out;
        fo = m->f_out / m->g_out;
    }
    double Je = det_inv(d, Fe, Fi);
    if (!(Je > 0) || !(fo > 0))
        return -1;
    Je *= fo;
    double lnJ = log(Je), I1 = (d == 2) ? fo * fo : 0.0;
    for (int a = 0; a < d * d; a++)
        I1 += Fe[a] * Fe[a];
    const int sh = part & FOL_TISSUE_SHEAR, bu = part & FOL_TISSUE_BULK;
    const double mu = sh ? m->mu : 0.0, lam = bu ? m->lam : 0.0;
    if (W)
        *W += Jg * ((sh ? 0.5 * mu * (I1 - 3.0 - 2.0 * lnJ) : 0.0) + (bu ? 0.5 * lam * lnJ * lnJ : 0.0));
    if (P)
        for (int i = 0; i < d; i++)
            for (int J = 0; J < d; J++) {
                double Pe = mu * (Fe[i * d + J] - Fi[J * d + i]) + lam * lnJ * Fi[J * d + i];
                P[i * d + J] = Jg * Pe / m->g[J];
            }
    if (A) {
        const double c = mu - lam * lnJ;
        for (int i = 0; i < d; i++)
            for (int J = 0; J < d; J++)
                for (int k = 0; k < d; k++)
                    for (int L = 0; L < d; L++) {
                        double Ae = c * Fi[J * d + k] * Fi[L * d + i] + lam * Fi[J * d + i] * Fi[L * d + k];
                        if (i == k && J == L)
                            Ae += mu;
                        A[((i * d + J) * d + k) * d + L] = Jg * Ae / (m->g[J] * m->g[L]);
                    }
    }
    return 0;
}

/* one rule of one part: F at each point from u, then W, R, K */
static int integrate(int d, int nb, const double *u, const double *Fbar, const fol_tissue_mat *m, int part,
                     const fol_tissue_qp *q, int nq, double *W, double *R, double *K)
{
    double F[9], P[9], A[81];
    const int n = nb * d;
    for (int g = 0; g < nq; g++) {
        const double *dN = q[g].dN;
        memcpy(F, Fbar, (size_t)(d * d) * sizeof *F);
        for (int a = 0; a < nb; a++)
            for (int i = 0; i < d; i++)
                for (int J = 0; J < d; J++)
                    F[i * d + J] += u[a * d + i] * dN[a * d + J];
        double w = 0.0;
        if (fol_tissue_point(d, F, m, part, &w, R ? P : NULL, K ? A : NULL))
            return -1;
        if (W)
            *W += q[g].w * w;
        if (R)
            for (int a = 0; a < nb; a++)
                for (int i = 0; i < d; i++) {
                    double s = 0.0;
                    for (int J = 0; J < d; J++)
                        s += P[i * d + J] * dN[a * d + J];
                    R[a * d + i] += q[g].w * s;
                }
        if (K) /* row (a, i), column (b, k): w dN_aJ A_iJkL dN_bL */
            for (int i = 0; i < d; i++)
                for (int J = 0; J < d; J++)
                    for (int b = 0; b < nb; b++)
                        for (int k = 0; k < d; k++) {
                            double s = 0.0;
                            for (int L = 0; L < d; L++)
                                s += A[((i * d + J) * d + k) * d + L] * dN[b * d + L];
                            s *= q[g].w;
                            for (int a = 0; a < nb; a++)
                                K[(a * d + i) * n + b * d + k] += dN[a * d + J] * s;
                        }
    }
    return 0;
}

int fol_tissue_element(int d, int nb, const double *u, const double *Fbar, const fol_tissue_mat *m,
                       const fol_tissue_qp *qs, int ns, const fol_tissue_qp *qb, int nb_, double *W,
                       double *R, double *K)
{
    if (qs == qb && ns == nb_)
        return integrate(d, nb, u, Fbar, m, FOL_TISSUE_BOTH, qs, ns, W, R, K);
    if (integrate(d, nb, u, Fbar, m, FOL_TISSUE_SHEAR, qs, ns, W, R, K))
        return -1;
    return integrate(d, nb, u, Fbar, m, FOL_TISSUE_BULK, qb, nb_, W, R, K);
}
