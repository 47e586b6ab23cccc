/* folia: the tissue model's physics at a point and on one element (pure C, no PETSc).
 *
 * Compressible neo-Hookean at the elastic part of F = F^e F^g (Section 2.3), split in a
 * shear part and a bulk part so that the bulk part can be integrated with a reduced
 * rule (selective reduced integration, SRI, against volumetric locking):
 *
 *   psi(F^e) = mu/2 (I1 - 3 - 2 ln J) + lam/2 (ln J)^2,   I1 = tr F^eT F^e, J = det F^e
 *   P^e = mu (F^e - F^e^-T) + lam ln J F^e^-T
 *
 * per unit volume of the grown (intermediate) configuration.  F^g = diag(g) is
 * constant on an element; per unit reference volume the energy is J^g psi(F G^-1), so
 * P = J^g P^e G^-T and A_iJkL = J^g A^e_iJkL / (g_J g_L).
 *
 * Coordinates: d = 2 is plane strain in (X1, X3) (index 0 = X1, 1 = X3) with the
 * out-of-plane elastic stretch f_out = F22 / g2 given; d = 3 is (X1, X2, X3). */
#ifndef FOLIA_TISSUE_ELEM_H
#define FOLIA_TISSUE_ELEM_H

#define FOL_TISSUE_MAX_NB 27 /* (p + 1)^d basis functions per element: p = 2 in 3-D */

enum fol_tissue_part { FOL_TISSUE_SHEAR = 1, FOL_TISSUE_BULK = 2, FOL_TISSUE_BOTH = 3 };

typedef struct fol_tissue_mat {
    double mu, lam;  /* shear modulus, Lame's first parameter */
    double g[3];     /* growth stretches along the element's d axes (F^g = diag) */
    double g_out;    /* d = 2: growth along X2 */
    double f_out;    /* d = 2: total out-of-plane stretch F22 */
} fol_tissue_mat;

/* Energy W, stress P (d x d, row-major P[i*d+J]) and tangent A (A[((i*d+J)*d+k)*d+L]) per
 * reference volume of the part(s) `part` at total in-plane deformation gradient F.  P
 * and A may be NULL.  Returns 0, or -1 when det F^e <= 0 (nothing written). */
int fol_tissue_point(int d, const double *F, const fol_tissue_mat *m, int part, double *W, double *P,
                     double *A);

/* Quadrature points of one element: weight (times the element's reference measure) and
 * the reference gradients of its nb basis functions, dN[a*d + J]. */
typedef struct fol_tissue_qp {
    double w;
    double dN[FOL_TISSUE_MAX_NB * 3];
} fol_tissue_qp;

/* One element: displacement coefficients u[a*d + i] of its nb basis functions, the
 * homogeneous part Fbar (d x d) of F = Fbar + grad u, the shear part integrated on
 * qs[0..ns), the bulk part on qb[0..nb_) (SRI: a lower-order rule; the same rule:
 * full integration).  Adds to *W, R[a*d+i] and K[(a*d+i)*(nb*d) + b*d+k] (any may be
 * NULL).  Returns 0, or -1 when det F^e <= 0 at a point. */
int fol_tissue_element(int d, int nb, const double *u, const double *Fbar, const fol_tissue_mat *m,
                       const fol_tissue_qp *qs, int ns, const fol_tissue_qp *qb, int nb_, double *W,
                       double *R, double *K);

#endif
