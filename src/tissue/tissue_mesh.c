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
#include "tissue/tissue_curved.h"

enum { FILM = TISSUE_FILM, SUBSTRATE = TISSUE_SUBSTRATE };

/* ---- mesh and quadrature (pure C) ---------------------------------------------- */

/* grading ratio r with a0 (r^n - 1)/(r - 1) = D (r = 1 when n a0 >= D: uniform) */
static double grading(double a0, int n, double D)
{
    if (n * a0 >= D)
        return 1.0;
    double lo = 1.0, hi = 10.0;
    for (int it = 0; it < 200; it++) {
        double r = 0.5 * (lo + hi), s = a0 * (pow(r, n) - 1.0) / (r - 1.0);
        if (s < D)
            lo = r;
        else
            hi = r;
    }
    return 0.5 * (lo + hi);
}

/* the cell: widths from the wave vector (kx, ky) (3-D: a zero component takes the
 * other's wavelength, a square cell), substrate, splines */
static int build_splines(cell *c, double kx, double ky, fol_error *err)
{
    const fol_tissue_params *p = c->par;
    if (!(kx > 0))
        kx = ky;
    if (!(ky > 0))
        ky = kx;
    c->L = 2.0 * M_PI / fmax(kx, ky); /* the shorter wavelength sets the mesh size */
    c->Lx = p->waves * (2.0 * M_PI / kx) * (1.0 - p->shrink);
    c->Ly = p->waves * (2.0 * M_PI / ky) * (1.0 - p->shrink);
    c->D = fmax(p->depth * 2.0 * M_PI / (c->d == 3 ? fmin(kx, ky) : kx), 10.0); /* the longest wave's */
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
    int nz = p->ns + p->nf + 1;
    double *z = malloc((size_t)nz * sizeof *z);
    int *mult = malloc((size_t)nz * sizeof *mult);
    if (!z || !mult) {
        free(z);
        free(mult);
        return fol_error_set(err, FOL_ENOMEM, "tissue: out of memory");
    }
    double a0 = fmin(1.0 / p->nf, c->L / p->nx), r = grading(a0, p->ns, c->D);
    if (r == 1.0)
        a0 = c->D / p->ns;
    z[p->ns] = 0.0;
    for (int k = 0; k < p->ns; k++)
        z[p->ns - k - 1] = z[p->ns - k] - a0 * pow(r, k);
    z[0] = -c->D; /* exact, whatever the rounding of the sum */
    for (int k = 1; k <= p->nf; k++)
        z[p->ns + k] = (double)k / p->nf;
    for (int i = 0; i < nz; i++)
        mult[i] = 1;
    mult[p->ns] = p->interface_c0 ? c->p : 1;
    rc = fol_spline_open(&c->sz, c->p, z, mult, nz, err);
    free(z);
    free(mult);
    if (rc)
        return rc;
    c->layer = malloc((size_t)c->sz.n_el * sizeof *c->layer);
    if (!c->layer)
        return fol_error_set(err, FOL_ENOMEM, "tissue: out of memory");
    for (int e = 0; e < c->sz.n_el; e++)
        c->layer[e] = fol_spline_el_lo(&c->sz, e) >= -1e-12 ? FILM : SUBSTRATE;
    return FOL_OK;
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
    const fol_tissue_params *p = c->par;
    c->eps_yy = p->path == FOL_PATH_ETA ? 1.0 - p->path_value : p->path_value * t;
    const int d = c->d;
    memset(c->Fbar, 0, sizeof c->Fbar);
    for (int i = 0; i < d; i++)
        c->Fbar[i * d + i] = 1.0;
    double g1 = 1.0, g2 = 1.0, g3 = 1.0, f_out = 1.0;
    if (p->loading == FOL_TISSUE_COMPRESSION) {
        c->Fbar[0] = 1.0 - t;
        if (d == 3)
            c->Fbar[4] = 1.0 - c->eps_yy;
        else
            f_out = 1.0 - c->eps_yy;
    } else if (p->g1 > 0) { /* the given F^g on the log-linear path through it */
        g1 = 1.0 / (1.0 - t);
        const double s = log(g1) / log(p->g1);
        g2 = pow(p->g2, s);
        g3 = pow(p->g3, s);
        c->eps_yy = 1.0 - 1.0 / g2;
    } else {
        g1 = 1.0 / (1.0 - t);
        g2 = 1.0 / (1.0 - c->eps_yy);
        g3 = p->e3_growth ? sqrt(g1 * g2) : 1.0;
    }
    c->g[0] = g1;
    c->g[1] = g2;
    c->g[2] = g3;
    for (int l = 0; l < 2; l++) {
        int grows = (l == FILM && p->loading != FOL_TISSUE_COMPRESSION) || p->loading == FOL_TISSUE_BILAYER_GROWTH;
        fol_tissue_mat *m = &c->mat[l];
        m->mu = l == FILM ? p->mu_ratio : 1.0; /* mu_s = 1 sets the unit of stress */
        m->lam = 2.0 * m->mu * p->nu / (1.0 - 2.0 * p->nu);
        m->g[0] = grows ? g1 : 1.0;
        m->g[1] = grows ? (d == 3 ? g2 : g3) : 1.0;
        m->g[2] = grows ? g3 : 1.0;
        m->g_out = grows ? g2 : 1.0; /* 2-D: X2 is out of plane */
        m->f_out = f_out;
    }
}

/* ---- the cell built and freed ------------------------------------------------------ */

/* the cell's kh: given, or the analytical critical one (0.25 in the Biot limit) */
static int analytic(const fol_tissue_params *p, fol_tissue_result *out, double *kh, double *rho, fol_error *err)
{
    fol_stab_params sp;
    fol_onset o;
    fol_stab_defaults(&sp);
    sp.mu_ratio = p->mu_ratio;
    int rc = fol_stability_onset(&sp, p->path, p->path_value, 1, &o, err);
    if (rc)
        return fol_error_prefix(err, "tissue: the analytical onset (the load steps' guess): ");
    out->eps_analytic = o.eps_xx;
    out->kh_analytic = o.kh;
    out->rho_analytic = o.rho_h;
    out->mode_analytic = o.mode;
    *rho = p->dim == 3 ? o.rho_h : 0.0;
    /* Biot limit (mu_f/mu_s -> 1): every kh is critical; a long wave is resolved best by
     * the film's elements (measured at nx = 24, nf = 3: kh = 1 +3.7 %, 0.5 +0.28 %, 0.25 +0.02 %) */
    /* 2-D follows waves along X1: the analytical |k| (at the equi-biaxial tie every
     * direction of the same |k| is critical, so the X1 wave is one of them) */
    double k_abs = p->dim == 2 ? hypot(o.kh, o.rho_h) : o.kh;
    *kh = p->kh > 0 ? p->kh : (k_abs >= 0.01 ? k_abs : 0.25);
    if (p->dim == 2 || *rho < 0.01 || p->kh > 0)
        *rho = 0.0; /* (3-D: a zero component makes the cell square) */
    if (p->dim == 3 && p->kh == 0 && o.kh < 0.01 && *rho > 0)
        *kh = 0.0; /* uniaxial along X2: a square cell of its wavelength */
    return FOL_OK;
}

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
    if ((rc = analytic(p, out, &kh, &rho, err)))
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
