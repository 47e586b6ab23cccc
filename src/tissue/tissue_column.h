/* folia: what the tissue cell (src/tissue/tissue_mesh.c) and the reduced model
 * (src/tissue/tissue_reduced.c) share, pure C: the wave vector the cell is built for (the
 * analytical onset's, or tissue.kh), the cell's wavelength and substrate depth from it,
 * the through-thickness B-spline space (graded substrate, film, the C0 knot at the
 * interface) and the load state of a path parameter. */
#ifndef FOLIA_TISSUE_COLUMN_H
#define FOLIA_TISSUE_COLUMN_H

#include "folia/tissue.h"
#include "tissue/spline.h"
#include "tissue/tissue_elem.h"

enum { TISSUE_FILM = 0, TISSUE_SUBSTRATE = 1 };

/* The cell's wave vector (*kh, *rho: reference, times h): tissue.kh, or the analytical
 * onset along p's path (its onset, wave vector and mode into out's *_analytic fields):
 * in plane strain its |k| along X1 (0.25 in the Biot limit, where every kh is critical),
 * in 3-D (kh, rho) with a component < 0.01 set to 0 (a square cell). */
int tissue_cell_wave(const fol_tissue_params *p, fol_tissue_result *out, double *kh, double *rho, fol_error *err);

/* The cell's shorter wavelength *L (it sets the film-side element size) and substrate
 * depth *D (depth wavelengths of the longer wave, at least 10 h) for the wave vector
 * (kx, ky) of tissue_cell_wave (a zero component: the other's wavelength); d = 2, 3. */
void tissue_cell_size(const fol_tissue_params *p, int d, double kx, double ky, double *L, double *D);

/* The X3 space on [-D, 1]: ns substrate elements graded from the film's element size
 * min(1/nf, L/nx), nf film elements, the interface knot of multiplicity p (c0) or 1, and
 * *layer (malloc'd, per element: TISSUE_FILM or TISSUE_SUBSTRATE). */
int tissue_x3_space(const fol_tissue_params *p, double L, double D, fol_spline *sz, int **layer, fol_error *err);

/* The homogeneous part of the load at path parameter t (tissue.h: eps_xx = t, eps_yy by
 * the path; a given growth g1 on its log-linear path) in dimension d: Fbar (d x d), the
 * two layers' moduli and growth, the growth g of the growing layers, eps_yy. */
typedef struct tissue_load {
    double Fbar[9];
    fol_tissue_mat mat[2];
    double g[3];
    double eps_yy;
} tissue_load;
void tissue_load_at(const fol_tissue_params *p, int d, double t, tissue_load *L);

/* The same at the strains (eps_xx, eps_yy) (compression: 1 - stretch; growth: the
 * equivalent strains 1 - 1/g), whatever p's path; not for a given growth (g1 > 0). */
void tissue_load_strains(const fol_tissue_params *p, int d, double eps_xx, double eps_yy, tissue_load *L);

/* Plane strain follows waves along the cell's X1, so a point with eps_yy > eps_xx (path
 * ratio c > 1) runs the mirror image: *q = p with the path eps_yy = (1/c) eps_xx in the
 * cell's axes.  Returns 1 when it does (else 0, q = p). */
int tissue_mirror_params(const fol_tissue_params *p, fol_tissue_params *q);

/* A result of the cell's axes in the point's: X1 <-> X2 (strains, the analytical eps_xx,
 * growth, wave numbers, Fourier indices, the uniaxial modes), mirrored = 1; t_lo, t_hi,
 * history stay the cell's.  For the ratio path (the onset's eps_yy / eps_xx is the path's). */
void tissue_result_mirror(fol_tissue_result *r);

/* A plane-strain cell sees only waves along its X1: when the analytical onset is not one
 * (checkerboard, oblique, or a tie of directions: near equi-biaxial) the cell cannot compare
 * the competing modes, so its mode is not named (mode -1, unresolved = 1). */
void tissue_plane_strain_unresolved(const fol_tissue_params *p, fol_tissue_result *r);

#endif
