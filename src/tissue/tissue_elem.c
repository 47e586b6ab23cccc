/* folia: neo-Hookean growth at a point and on an element (see src/tissue/tissue_elem.h). */
#include <math.h>
#include <string.h>

#include "tissue/tissue_elem.h"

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

/* one rule of one part: F at each point from u, then W, R and the upper blocks (b >= a)
 * of K in Ku.  With b_a = G^-1 grad N_a and h_a = F^e^-T b_a, the neo-Hookean tangent is
 *   K_(a i)(b k) = w J^g [mu' delta_ik b_a . b_b + (mu' - lam' ln J) h_a,k h_b,i + lam' h_a,i h_b,k]
 * (mu' = mu, lam' = lam for the parts included), P A-free and a third of the work of the
 * general A_iJkL contraction. */
static inline __attribute__((always_inline)) int integrate_d(const int d, int nb, const double *u, const double *Fbar,
                                                             const fol_tissue_mat *m, int part, const fol_tissue_qp *q,
                                                             int nq, double *W, double *R, double *Ku)
{
    double F[9];
    const int n = nb * d;
    const double mu = (part & FOL_TISSUE_SHEAR) ? m->mu : 0.0, lam = (part & FOL_TISSUE_BULK) ? m->lam : 0.0;
    double bg[FOL_TISSUE_MAX_NB * 3], hg[FOL_TISSUE_MAX_NB * 3];
    for (int g = 0; g < nq; g++) {
        const double *dN = q[g].dN;
        memcpy(F, Fbar, (size_t)(d * d) * sizeof *F);
        for (int a = 0; a < nb; a++)
            for (int i = 0; i < d; i++)
                for (int J = 0; J < d; J++)
                    F[i * d + J] += u[a * d + i] * dN[a * d + J];
        if (W) {
            double w = 0.0;
            if (fol_tissue_point(d, F, m, part, &w, NULL, NULL))
                return -1;
            *W += q[g].w * w;
        }
        if (!R && !Ku)
            continue;
        double Fe[9], Fi[9] = {0}, Jg = 1.0, fo = 1.0;
        for (int J = 0; J < d; J++)
            Jg *= m->g[J];
        if (d == 2) {
            Jg *= m->g_out;
            fo = m->f_out / m->g_out;
        }
        for (int i = 0; i < d; i++)
            for (int J = 0; J < d; J++)
                Fe[i * d + J] = F[i * d + J] / m->g[J];
        double Je = det_inv(d, Fe, Fi) * fo;
        if (!(Je > 0) || !(fo > 0))
            return -1;
        const double lnJ = log(Je), wJ = q[g].w * Jg;
        for (int a = 0; a < nb; a++)
            for (int J = 0; J < d; J++)
                bg[a * d + J] = dN[a * d + J] / m->g[J];
        for (int a = 0; a < nb; a++)
            for (int i = 0; i < d; i++) {
                double h = 0.0;
                for (int J = 0; J < d; J++)
                    h += Fi[J * d + i] * bg[a * d + J];
                hg[a * d + i] = h;
            }
        if (R) /* P_iJ dN_aJ = J^g [mu (F^e b_a - h_a) + lam ln J h_a]_i */
            for (int a = 0; a < nb; a++)
                for (int i = 0; i < d; i++) {
                    double fb = 0.0;
                    for (int J = 0; J < d; J++)
                        fb += Fe[i * d + J] * bg[a * d + J];
                    R[a * d + i] += wJ * (mu * (fb - hg[a * d + i]) + lam * lnJ * hg[a * d + i]);
                }
        if (!Ku)
            continue;
        const double al = wJ * mu, be = wJ * (mu - lam * lnJ), ga = wJ * lam;
        for (int a = 0; a < nb; a++) {
            double ba[3], hbe[3], hga[3];
            for (int J = 0; J < d; J++) {
                ba[J] = al * bg[a * d + J];
                hbe[J] = be * hg[a * d + J];
                hga[J] = ga * hg[a * d + J];
            }
            for (int b = a; b < nb; b++) {
                const double *bb = &bg[b * d], *hb = &hg[b * d];
                double s = 0.0;
                for (int J = 0; J < d; J++)
                    s += ba[J] * bb[J];
                for (int i = 0; i < d; i++) {
                    double *row = &Ku[(a * d + i) * n + b * d];
                    for (int k = 0; k < d; k++)
                        row[k] += hbe[k] * hb[i] + hga[i] * hb[k] + (i == k ? s : 0.0);
                }
            }
        }
    }
    return 0;
}

static int integrate(int d, int nb, const double *u, const double *Fbar, const fol_tissue_mat *m, int part,
                     const fol_tissue_qp *q, int nq, double *W, double *R, double *Ku)
{
    /* the loops over d unrolled for each dimension */
    if (d == 2)
        return integrate_d(2, nb, u, Fbar, m, part, q, nq, W, R, Ku);
    return integrate_d(3, nb, u, Fbar, m, part, q, nq, W, R, Ku);
}

int fol_tissue_element(int d, int nb, const double *u, const double *Fbar, const fol_tissue_mat *m,
                       const fol_tissue_qp *qs, int ns, const fol_tissue_qp *qb, int nb_, double *W,
                       double *R, double *K)
{
    const int n = nb * d;
    double Ku[(FOL_TISSUE_MAX_NB * 3) * (FOL_TISSUE_MAX_NB * 3)];
    if (K)
        for (int a = 0; a < nb; a++) /* the upper blocks only: integrate adds to those */
            for (int i = 0; i < d; i++)
                memset(&Ku[(a * d + i) * n + a * d], 0, (size_t)((nb - a) * d) * sizeof *Ku);
    int rc;
    if (qs == qb && ns == nb_)
        rc = integrate(d, nb, u, Fbar, m, FOL_TISSUE_BOTH, qs, ns, W, R, K ? Ku : NULL);
    else
        rc = integrate(d, nb, u, Fbar, m, FOL_TISSUE_SHEAR, qs, ns, W, R, K ? Ku : NULL) ||
             integrate(d, nb, u, Fbar, m, FOL_TISSUE_BULK, qb, nb_, W, R, K ? Ku : NULL);
    if (rc)
        return -1;
    if (K) /* K += Ku on the upper blocks and their mirror images */
        for (int a = 0; a < nb; a++)
            for (int b = a; b < nb; b++)
                for (int i = 0; i < d; i++)
                    for (int k = 0; k < d; k++) {
                        double v = Ku[(a * d + i) * n + b * d + k];
                        K[(a * d + i) * n + b * d + k] += v;
                        if (b > a)
                            K[(b * d + k) * n + a * d + i] += v;
                    }
    return 0;
}
