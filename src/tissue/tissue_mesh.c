/* folia: the tissue cell (see include/folia/tissue.h, doc/tissue.md): its size from the
 * wave vector (given, or the analytical onset's), the tensor-product B-spline patch
 * (periodic along X1, and X2 in 3-D; open along X3, graded into the substrate), its
 * quadrature rules and the load's deformation and moduli; the cell built but for its PETSc
 * objects (tissue_build in src/tissue/tissue_step.c), and freed. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <petscdmda.h>

#include "folia/params.h"
#include "folia/stability.h"
#include "folia/tissue.h"
#include "tissue/spline.h"
#include "tissue/tissue_cell.h"
#include "tissue/tissue_column.h"
#include "tissue/tissue_curved.h"

enum { FILM = TISSUE_FILM, SUBSTRATE = TISSUE_SUBSTRATE };

/* ---- mesh and quadrature (pure C) ---------------------------------------------- */

/* the cell: widths from the wave vector (kx, ky) (3-D: a zero component takes the
 * other's wavelength, a square cell), substrate, splines */
static int build_splines(cell *c, double kx, double ky, fol_error *err)
{
    const fol_tissue_params *p = c->par;
    tissue_cell_size(p, c->d, kx, ky, &c->L, &c->D);
    if (!(kx > 0))
        kx = ky;
    if (!(ky > 0))
        ky = kx;
    c->Lx = p->waves * (2.0 * M_PI / kx) * (1.0 - p->shrink);
    c->Ly = p->waves * (2.0 * M_PI / ky) * (1.0 - p->shrink);
    /* nx elements per wavelength of the shorter wave (the shrink scales the elements) */
    int nex = (int)lround(p->nx * (2.0 * M_PI / kx) / c->L) * p->waves;
    if (c->curved) {
        /* the arc length along the film's mid-surface; the core stops at a tenth of the
         * interface radius (1/r stays bounded), clamped there */
        c->arc = (fol_tissue_arc){.R = p->radius, .Rm = p->radius - 0.5};
        double arc = p->angle > 0 ? fmin(p->angle, 2.0 * M_PI) * c->arc.Rm : c->Lx / (1.0 - p->shrink);
        nex = (int)fmax(lround(p->nx * arc / c->L), c->p + 1);
        c->Lx = arc * (1.0 - p->shrink);
        c->D = fmin(c->D, 0.9 * (p->radius - 1.0));
    }
    int rc = fol_spline_periodic(&c->sx, c->p, c->Lx, nex, err);
    if (rc)
        return rc;
    if (c->d == 3) {
        int ney = (int)lround(p->nx * (2.0 * M_PI / ky) / c->L) * p->waves;
        if ((rc = fol_spline_periodic(&c->sy, c->p, c->Ly, ney, err)))
            return rc;
    }
    return tissue_x3_space(p, c->L, c->D, &c->sz, &c->layer, err);
}

/* the tensor-product rule of n points per direction on X3 element ez (the X1 and X2
 * elements are all alike): point (kz, jy, ix) at q[(kz ny + jy) n + ix], ny = n in 3-D
 * and 1 in 2-D; basis function (az, ay, ax) at a = (az py + ay) p1 + ax likewise */
static void rule(const cell *c, int ez, int n, fol_tissue_qp *q)
{
    double gx[8], gw[8], Nx[8][FOL_SPLINE_MAX_P + 1], dNx[8][FOL_SPLINE_MAX_P + 1];
    double Ny[8][FOL_SPLINE_MAX_P + 1], dNy[8][FOL_SPLINE_MAX_P + 1];
    double Nz[FOL_SPLINE_MAX_P + 1], dNz[FOL_SPLINE_MAX_P + 1];
    fol_gauss_legendre(n, gx, gw);
    const int d = c->d, p1 = c->p + 1, py = d == 3 ? p1 : 1, ny = d == 3 ? n : 1;
    double x0 = fol_spline_el_lo(&c->sx, 0), hx = fol_spline_el_hi(&c->sx, 0) - x0, hy = 1.0;
    double z0 = fol_spline_el_lo(&c->sz, ez), hz = fol_spline_el_hi(&c->sz, ez) - z0;
    for (int i = 0; i < n; i++)
        fol_spline_eval(&c->sx, 0, x0 + gx[i] * hx, Nx[i], dNx[i]);
    if (d == 3) {
        double y0 = fol_spline_el_lo(&c->sy, 0);
        hy = fol_spline_el_hi(&c->sy, 0) - y0;
        for (int j = 0; j < n; j++)
            fol_spline_eval(&c->sy, 0, y0 + gx[j] * hy, Ny[j], dNy[j]);
    } else {
        Ny[0][0] = 1.0;
        dNy[0][0] = 0.0;
    }
    for (int k = 0; k < n; k++) {
        fol_spline_eval(&c->sz, ez, z0 + gx[k] * hz, Nz, dNz);
        for (int j = 0; j < ny; j++)
            for (int i = 0; i < n; i++) {
                fol_tissue_qp *Q = &q[(k * ny + j) * n + i];
                Q->w = gw[i] * gw[k] * hx * hz * (d == 3 ? gw[j] * hy : 1.0);
                for (int az = 0; az < p1; az++)
                    for (int ay = 0; ay < py; ay++)
                        for (int ax = 0; ax < p1; ax++) {
                            int a = (az * py + ay) * p1 + ax;
                            double *g = &Q->dN[a * d];
                            g[0] = dNx[i][ax] * Ny[j][ay] * Nz[az];
                            if (d == 3)
                                g[1] = Nx[i][ax] * dNy[j][ay] * Nz[az];
                            g[d - 1] = Nx[i][ax] * Ny[j][ay] * dNz[az];
                        }
            }
    }
}

static int build_quadrature(cell *c, fol_error *err)
{
    const int nz = c->sz.n_el, ns = c->p + 1, nb = c->par->integration == FOL_TISSUE_SRI ? c->p : c->p + 1;
    c->nqs = c->d == 3 ? ns * ns * ns : ns * ns;
    c->nqb = c->d == 3 ? nb * nb * nb : nb * nb;
    c->qs = malloc((size_t)(nz * c->nqs) * sizeof *c->qs);
    c->qb = malloc((size_t)(nz * c->nqb) * sizeof *c->qb);
    if (!c->qs || !c->qb)
        return fol_error_set(err, FOL_ENOMEM, "tissue: out of memory");
    for (int e = 0; e < nz; e++) {
        rule(c, e, ns, c->qs + (size_t)e * c->nqs);
        rule(c, e, nb, c->qb + (size_t)e * c->nqb);
    }
    if (!c->curved)
        return FOL_OK;
    c->cqs = malloc((size_t)(nz * c->nqs) * sizeof *c->cqs);
    c->cqb = malloc((size_t)(nz * c->nqb) * sizeof *c->cqb);
    if (!c->cqs || !c->cqb)
        return fol_error_set(err, FOL_ENOMEM, "tissue: out of memory");
    for (int e = 0; e < nz; e++) {
        fol_tissue_curved_rule(&c->arc, &c->sx, c->d == 3 ? &c->sy : NULL, &c->sz, e, ns, c->cqs + (size_t)e * c->nqs);
        fol_tissue_curved_rule(&c->arc, &c->sx, c->d == 3 ? &c->sy : NULL, &c->sz, e, nb, c->cqb + (size_t)e * c->nqb);
    }
    return FOL_OK;
}

/* load parameter t: eps_xx = t (compression) or the growth 1/(1 - t) */
void tissue_set_load(cell *c, double t)
{
    tissue_load L;
    tissue_load_at(c->par, c->d, t, &L);
    memcpy(c->Fbar, L.Fbar, sizeof c->Fbar);
    memcpy(c->mat, L.mat, sizeof c->mat);
    memcpy(c->g, L.g, sizeof c->g);
    c->eps_yy = L.eps_yy;
}

/* ---- the cell built and freed ------------------------------------------------------ */

int tissue_mesh_build(const fol_tissue_params *p, fol_tissue_result *out, cell *c, fol_error *err)
{
    memset(c, 0, sizeof *c);
    int rc = fol_tissue_check(p, err);
    if (rc)
        return rc;
    if (!PetscInitializeCalled)
        return fol_error_set(err, FOL_EINPUT, "tissue: fol_tissue_init was not called");
    memset(out, 0, sizeof *out);
    double kh = 1.0, rho = 0.0;
    if ((rc = tissue_cell_wave(p, out, &kh, &rho, err)))
        return rc;
    c->par = p;
    c->d = p->dim;
    c->p = p->degree;
    c->nb = c->d == 3 ? (c->p + 1) * (c->p + 1) * (c->p + 1) : (c->p + 1) * (c->p + 1);
    c->curved = p->geometry == FOL_TISSUE_CYLINDER;
    if ((rc = build_splines(c, kh, rho, err)))
        return rc;
    return build_quadrature(c, err);
}

/* the cell's objects freed (tissue_build's inverse) */
void tissue_cell_free(cell *c)
{
    if (c->kin)
        KSPDestroy(&c->kin);
    if (c->snes)
        SNESDestroy(&c->snes);
    if (c->r)
        VecDestroy(&c->r);
    if (c->K)
        MatDestroy(&c->K);
    if (c->J)
        MatDestroy(&c->J);
    if (c->da)
        DMDestroy(&c->da);
    fol_spline_free(&c->sx);
    fol_spline_free(&c->sy);
    fol_spline_free(&c->sz);
    free(c->layer);
    free(c->qs);
    free(c->qb);
    free(c->cqs);
    free(c->cqb);
    if (c->f_imp)
        VecDestroy(&c->f_imp);
}
