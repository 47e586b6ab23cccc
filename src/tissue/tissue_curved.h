/* folia: the curved (cylindrical) tissue domain of Fig 9d in the cross-section (r,
 * theta), plane strain along the cylinder's axis X2 (pure C, no PETSc).
 *
 * Geometry: an exact analytic map of the patch's parameters (xi, z) to
 *   X(xi, z) = r(z) (sin theta, cos theta),  theta = xi / R_m,  r(z) = R - h + z
 * (X1, X3 global; z in [-D, h] as in the flat cell: the interface at z = 0, the outer
 * surface z = h = 1 at radius R; xi is the arc length along the film's mid-surface
 * R_m = R - h/2, so a sector of arc length L has the flat cell's wavelength there).
 *
 * Displacement: its polar components (u_theta, u_r) are the B-splines of the flat
 * patch, u(xi, z) = u_theta e_theta(theta) + u_r e_r(theta).  That space holds the
 * uniform scaling u_r = (g - 1) r exactly (r is linear in z) and rigid rotations, it is
 * invariant under rotations of the ring (so a sector of angle Phi with periodic
 * coefficients is the cyclically symmetric ring), and the top's normal displacement is
 * one component.  In the local frame (e_theta, e_r) of a point,
 *   F_tt = 1 + (du_t/dtheta + u_r) / r   F_tr = du_t/dr
 *   F_rt = (du_r/dtheta - u_t) / r       F_rr = 1 + du_r/dr
 * (rotated by the point's frame on both sides, which the isotropic energy ignores), so
 * the growth F^g = R diag(g) R^T of the layer's (e_theta, e_axis, e_r) frame is the
 * diagonal g of src/tissue/tissue_elem.h in it, and every element of one ring of elements is
 * the same: the points depend on the radial element only. */
#ifndef FOLIA_TISSUE_CURVED_H
#define FOLIA_TISSUE_CURVED_H

#include "tissue/spline.h"
#include "tissue/tissue_elem.h"

#define FOL_TISSUE_CURVED_MAX_NB 27 /* (p + 1)^2, p <= 3, in 2-D; (p + 1)^3, p = 2, in 3-D */

/* One quadrature point of a curved element: the weight times r dr dtheta (dy), 1/r, and
 * per basis function (a = (az py + ay) (p + 1) + ax, py = p + 1 in 3-D, 1 in 2-D) its
 * value and physical derivatives along the arc, (1/r) dN/dtheta, along the axis (3-D)
 * and along r. */
typedef struct fol_tissue_cqp {
    double w, inv_r;
    double N[FOL_TISSUE_CURVED_MAX_NB], ds[FOL_TISSUE_CURVED_MAX_NB], dy[FOL_TISSUE_CURVED_MAX_NB],
        dr[FOL_TISSUE_CURVED_MAX_NB];
} fol_tissue_cqp;

typedef struct fol_tissue_arc {
    double R;  /* outer radius (h = 1) */
    double Rm; /* film mid-surface radius R - 1/2: theta = xi / Rm */
} fol_tissue_arc;

/* The n x n (x n) Gauss rule on element (0, (0,) ez) of the patch sx (xi) (x sy (the
 * axis, 3-D; NULL in 2-D)) x sz (z) mapped onto the arc: q[(k ny + j) n + i], ny = n in
 * 3-D, 1 in 2-D (every element along xi and the axis is alike). */
void fol_tissue_curved_rule(const fol_tissue_arc *g, const fol_spline *sx, const fol_spline *sy, const fol_spline *sz,
                            int ez, int n, fol_tissue_cqp *q);

/* Reference position X (X1, X3) and the local frame Q = [e_theta e_r] (row-major, 2 x
 * 2) of the parameter point (xi, z). */
void fol_tissue_curved_map(const fol_tissue_arc *g, double xi, double z, double X[2], double Q[4]);

/* One curved element in d = 2 (the cross-section, plane strain along the axis) or 3
 * (the segment): polar coefficients u[a*d + c] (2-D c = 0: u_theta, 1: u_r; 3-D u_theta,
 * u_axis, u_r) of its nb basis functions, material m (2-D g = (g_theta, g_r), g_out =
 * g_axis; 3-D g = (g_theta, g_axis, g_r)), shear part on qs[0..ns), bulk part on
 * qb[0..nbq) (the same pointer and count: full integration).  Adds to *W, R[a*d+c] and
 * K[(a*d+c)*(d nb) + b*d+e] (any may be NULL).  Returns 0, or -1 when det F^e <= 0 at a
 * point. */
int fol_tissue_curved_element(int d, int nb, const double *u, const fol_tissue_mat *m, const fol_tissue_cqp *qs,
                              int ns, const fol_tissue_cqp *qb, int nbq, double *W, double *R, double *K);

#endif
