/* folia: the numerical tissue model on PETSc and SLEPc (see include/folia/tissue.h,
 * doc/tissue.md).  Layout: a tensor-product B-spline patch on a DMDA (one control point
 * per DMDA node, d displacement components, a box stencil of width p: the support of
 * an element), periodic along X1 (and X2 in 3-D), open along X3.  Element loops only
 * compute local residuals and tangents (src/tissue/tissue_elem.c); SNES does Newton (GMRES
 * preconditioned by the last inertia factor), a MUMPS LDL^T factor gives the inertia,
 * SLEPc the mode. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <omp.h>
#include <petscdmda.h>
#include <petscsnes.h>
#include <slepceps.h>

#include "folia/params.h"
#include "tissue/spline.h"
#include "folia/stability.h"
#include "folia/tissue.h"
#include "core/par.h"
#include "tissue/tissue_cell.h"
#include "tissue/tissue_curved.h"
#include "tissue/tissue_elem.h"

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

/* ---- assembly ---------------------------------------------------------------------- */

/* ---- indexing: X1, X2, X3 on the DMDA's (i, j) in 2-D, (i, j, k) in 3-D -------------- */

typedef struct box {
    PetscInt x0, y0, z0, nx, ny, nz; /* first node and extent along X1, X2, X3 */
} box;

static PetscErrorCode corners(const cell *c, int ghosted, box *b)
{
    PetscInt s[3], m[3];
    PetscFunctionBeginUser;
    if (ghosted)
        PetscCall(DMDAGetGhostCorners(c->da, &s[0], &s[1], &s[2], &m[0], &m[1], &m[2]));
    else
        PetscCall(DMDAGetCorners(c->da, &s[0], &s[1], &s[2], &m[0], &m[1], &m[2]));
    if (c->d == 2)
        *b = (box){.x0 = s[0], .y0 = 0, .z0 = s[1], .nx = m[0], .ny = 1, .nz = m[1]};
    else
        *b = (box){.x0 = s[0], .y0 = s[1], .z0 = s[2], .nx = m[0], .ny = m[1], .nz = m[2]};
    PetscFunctionReturn(0);
}

/* node (ix, iy, iz) in the array of a vector laid out on box b */
static inline PetscInt node(const box *b, PetscInt ix, PetscInt iy, PetscInt iz)
{
    return ((iz - b->z0) * b->ny + (iy - b->y0)) * b->nx + (ix - b->x0);
}

static inline MatStencil stencil(int d, PetscInt ix, PetscInt iy, PetscInt iz, PetscInt comp)
{
    if (d == 2)
        return (MatStencil){.k = 0, .j = iz, .i = ix, .c = comp};
    return (MatStencil){.k = iz, .j = iy, .i = ix, .c = comp};
}

/* the clamped bottom (X3 = -D, the first layer of control points): u = 0 as rows and
 * columns of the tangent with unit diagonal (the elements leave those rows and columns
 * out, so the tangent stays symmetric), r = u in the residual */
static PetscErrorCode bottom_clamp(cell *c, Vec X, Vec F, Mat J)
{
    box o;
    const int d = c->d;

    PetscFunctionBeginUser;
    PetscCall(corners(c, 0, &o));
    const PetscInt nrow = o.z0 == 0 ? o.nx * o.ny * d : 0;
    if (F && nrow) {
        const PetscScalar *x;
        PetscScalar *f;
        PetscCall(VecGetArrayRead(X, &x));
        PetscCall(VecGetArray(F, &f));
        for (PetscInt r = 0; r < nrow; r++) /* the bottom layer is the first nx ny nodes */
            f[r] = x[r];
        PetscCall(VecRestoreArray(F, &f));
        PetscCall(VecRestoreArrayRead(X, &x));
    }
    if (J) {
        const double one[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, one2[4] = {1, 0, 0, 1};
        for (PetscInt n = 0; n < nrow / d; n++) {
            MatStencil st = stencil(d, o.x0 + n % o.nx, o.y0 + n / o.nx, 0, 0);
            PetscCall(MatSetValuesBlockedStencil(J, 1, &st, 1, &st, d == 3 ? one : one2, ADD_VALUES));
        }
        PetscCall(MatAssemblyBegin(J, MAT_FINAL_ASSEMBLY));
        PetscCall(MatAssemblyEnd(J, MAT_FINAL_ASSEMBLY));
    }
    PetscFunctionReturn(0);
}

/* element (ex, ey, ez): gather its coefficients from the ghosted x (box g), add its
 * residual to f (if f) and its tangent to J (if J); *bad = 1 when det F^e <= 0 at one
 * of its points */
static PetscErrorCode element(cell *c, const box *g, int ex, int ey, int ez, const PetscScalar *x, PetscScalar *f,
                              Mat J, int *bad)
{
    const int d = c->d, p1 = c->p + 1, py = d == 3 ? p1 : 1, nb = c->nb, n = nb * d, j0 = c->sz.first[ez];
    const int same = c->par->integration == FOL_TISSUE_FULL;
    const fol_tissue_qp *qs = c->qs + (size_t)ez * c->nqs, *qb = same ? qs : c->qb + (size_t)ez * c->nqb;
    double u[FOL_TISSUE_MAX_NB * 3] = {0}, R[FOL_TISSUE_MAX_NB * 3];
    double Ke[(FOL_TISSUE_MAX_NB * 3) * (FOL_TISSUE_MAX_NB * 3)];
    MatStencil st[FOL_TISSUE_MAX_NB];
    PetscInt at[FOL_TISSUE_MAX_NB];

    PetscFunctionBeginUser;
    for (int az = 0; az < p1; az++)
        for (int ay = 0; ay < py; ay++)
            for (int ax = 0; ax < p1; ax++) {
                int a = (az * py + ay) * p1 + ax;
                at[a] = node(g, ex + ax, ey + ay, j0 + az) * d;
                for (int i = 0; i < d; i++)
                    u[a * d + i] = x[at[a] + i];
                st[a] = stencil(d, ex + ax, ey + ay, j0 + az, 0);
            }
    if (f)
        memset(R, 0, (size_t)n * sizeof *R);
    if (J)
        memset(Ke, 0, (size_t)(n * n) * sizeof *Ke);
    int rc;
    if (c->curved) {
        const fol_tissue_cqp *cs = c->cqs + (size_t)ez * c->nqs, *cb = same ? cs : c->cqb + (size_t)ez * c->nqb;
        rc = fol_tissue_curved_element(d, nb, u, &c->mat[c->layer[ez]], cs, c->nqs, cb, same ? c->nqs : c->nqb, NULL,
                                       f ? R : NULL, J ? Ke : NULL);
    } else {
        rc = fol_tissue_element(d, nb, u, c->Fbar, &c->mat[c->layer[ez]], qs, c->nqs, qb, same ? c->nqs : c->nqb, NULL,
                                f ? R : NULL, J ? Ke : NULL);
    }
    if (rc) {
        *bad = 1;
        PetscFunctionReturn(0);
    }
    if (f)
        for (int a = 0; a < nb; a++)
            for (int i = 0; i < d; i++)
                f[at[a] + i] += R[a * d + i];
    if (J && j0 == 0) /* the clamped layer's rows and columns stay out (bottom_clamp) */
        for (int a = 0; a < p1 * py; a++)
            for (int i = 0; i < d; i++)
                for (int r = 0; r < n; r++)
                    Ke[(a * d + i) * n + r] = Ke[r * n + a * d + i] = 0.0;
    if (J)
        PetscCall(MatSetValuesBlockedStencil(J, nb, st, nb, st, Ke, ADD_VALUES));
    PetscFunctionReturn(0);
}

/* residual into F (if F) and tangent into J (if J) at X: the elements whose first
 * control point this rank owns, then the clamp */
PetscErrorCode tissue_form(cell *c, Vec X, Vec F, Mat J)
{
    DM da = c->da;
    Vec Xl, Fl = NULL;
    const PetscScalar *x;
    PetscScalar *f = NULL;
    box o, g;

    PetscFunctionBeginUser;
    PetscCall(DMGetLocalVector(da, &Xl));
    PetscCall(DMGlobalToLocalBegin(da, X, INSERT_VALUES, Xl));
    PetscCall(DMGlobalToLocalEnd(da, X, INSERT_VALUES, Xl));
    PetscCall(VecGetArrayRead(Xl, &x));
    if (F) {
        PetscCall(DMGetLocalVector(da, &Fl));
        PetscCall(VecZeroEntries(Fl));
        PetscCall(VecGetArray(Fl, &f));
    }
    if (J)
        PetscCall(MatZeroEntries(J));
    PetscCall(corners(c, 0, &o));
    PetscCall(corners(c, 1, &g));
    int bad = 0;
    for (int ez = 0; ez < c->sz.n_el && !bad; ez++) {
        if (c->sz.first[ez] < o.z0 || c->sz.first[ez] >= o.z0 + o.nz)
            continue;
        for (int ey = (int)o.y0; ey < o.y0 + o.ny && !bad; ey++)
            for (int ex = (int)o.x0; ex < o.x0 + o.nx && !bad; ex++)
                PetscCall(element(c, &g, ex, ey, ez, x, f, J, &bad));
    }
    PetscCall(VecRestoreArrayRead(Xl, &x));
    PetscCall(DMRestoreLocalVector(da, &Xl));
    if (F) {
        PetscCall(VecRestoreArray(Fl, &f));
        PetscCall(VecZeroEntries(F));
        PetscCall(DMLocalToGlobalBegin(da, Fl, ADD_VALUES, F));
        PetscCall(DMLocalToGlobalEnd(da, Fl, ADD_VALUES, F));
        PetscCall(DMRestoreLocalVector(da, &Fl));
    }
    PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &bad, 1, MPI_INT, MPI_MAX, PetscObjectComm((PetscObject)da)));
    c->domain_error = bad;
    PetscCall(bottom_clamp(c, X, F, J));
    PetscFunctionReturn(0);
}

static PetscErrorCode snes_residual(SNES snes, Vec X, Vec F, void *ctx)
{
    cell *c = ctx;
    PetscFunctionBeginUser;
    PetscCall(tissue_form(c, X, F, NULL));
    if (c->f_imp)
        PetscCall(VecAXPY(F, -1.0, c->f_imp));
    if (c->domain_error)
        PetscCall(SNESSetFunctionDomainError(snes));
    PetscFunctionReturn(0);
}

static PetscErrorCode snes_tangent(SNES snes, Vec X, Mat A, Mat P, void *ctx)
{
    (void)snes;
    (void)A;
    PetscFunctionBeginUser;
    PetscCall(tissue_form(ctx, X, NULL, P));
    PetscFunctionReturn(0);
}

/* a direct LDL^T solve: MUMPS Cholesky of a symmetric indefinite matrix */
static PetscErrorCode ldlt(KSP ksp)
{
    PC pc;
    PetscFunctionBeginUser;
    PetscCall(KSPSetType(ksp, KSPPREONLY));
    PetscCall(KSPGetPC(ksp, &pc));
    PetscCall(PCSetType(pc, PCCHOLESKY));
    PetscCall(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS));
    PetscFunctionReturn(0);
}

/* Newton's preconditioner when lagged: a solve with the inertia's factor as it stands */
static PetscErrorCode pc_last_factor(PC pc, Vec x, Vec y)
{
    cell *c;
    PetscFunctionBeginUser;
    PetscCall(PCShellGetContext(pc, &c));
    PetscCall(KSPSolve(c->kin, x, y));
    PetscFunctionReturn(0);
}

/* Newton's linear solver: lagged, GMRES on the tangent preconditioned by the LDL^T
 * factor of the last state whose inertia was taken (no factorisation per Newton
 * iteration); else a MUMPS LDL^T of each tangent */
static PetscErrorCode newton_solver(cell *c, int lagged)
{
    KSP ksp;
    PC pc;
    PetscFunctionBeginUser;
    PetscCall(SNESGetKSP(c->snes, &ksp));
    if (!lagged) {
        PetscCall(ldlt(ksp));
        PetscFunctionReturn(0);
    }
    PetscCall(KSPSetType(ksp, KSPGMRES));
    PetscCall(KSPGMRESSetRestart(ksp, 100));
    PetscCall(KSPSetPCSide(ksp, PC_RIGHT));
    PetscCall(KSPSetTolerances(ksp, 1e-10, PETSC_DEFAULT, PETSC_DEFAULT, 100));
    PetscCall(KSPGetPC(ksp, &pc));
    PetscCall(PCSetType(pc, PCSHELL));
    PetscCall(PCShellSetContext(pc, c));
    PetscCall(PCShellSetApply(pc, pc_last_factor));
    PetscCall(PCShellSetName(pc, "LDL^T of the last inertia state"));
    PetscFunctionReturn(0);
}

/* ---- setup and teardown ---------------------------------------------------------- */

static PetscErrorCode petsc_setup(cell *c)
{
    const PetscInt M = c->sx.n_basis, N = c->sz.n_basis;
    const PetscInt My = c->d == 3 ? c->sy.n_basis : 1;
    PC pc;
    Mat Fm;

    PetscFunctionBeginUser;
    if (c->d == 2)
        PetscCall(DMDACreate2d(PETSC_COMM_WORLD, DM_BOUNDARY_PERIODIC, DM_BOUNDARY_NONE, DMDA_STENCIL_BOX, M, N,
                               PETSC_DECIDE, PETSC_DECIDE, c->d, c->p, NULL, NULL, &c->da));
    else
        PetscCall(DMDACreate3d(PETSC_COMM_WORLD, DM_BOUNDARY_PERIODIC, DM_BOUNDARY_PERIODIC, DM_BOUNDARY_NONE,
                               DMDA_STENCIL_BOX, M, My, N, PETSC_DECIDE, PETSC_DECIDE, PETSC_DECIDE, c->d, c->p, NULL,
                               NULL, NULL, &c->da));
    /* symmetric block storage: the upper blocks of each element, inserted block-wise
     * (point-wise AIJ insertion cost 6x the element kernel in 3-D) */
    PetscCall(DMSetMatType(c->da, MATSBAIJ));
    PetscCall(DMSetUp(c->da));
    PetscCall(DMCreateMatrix(c->da, &c->K));
    PetscCall(MatSetOption(c->K, MAT_IGNORE_LOWER_TRIANGULAR, PETSC_TRUE));
    PetscCall(MatSetOption(c->K, MAT_SYMMETRIC, PETSC_TRUE));
    PetscCall(DMCreateGlobalVector(c->da, &c->r));

    PetscCall(SNESCreate(PETSC_COMM_WORLD, &c->snes));
    PetscCall(SNESSetOptionsPrefix(c->snes, "tissue_"));
    PetscCall(SNESSetFunction(c->snes, c->r, snes_residual, c));
    const int lagged = c->par->newton_pc == FOL_TISSUE_PC_LAGGED;
    if (lagged)
        PetscCall(MatDuplicate(c->K, MAT_DO_NOT_COPY_VALUES, &c->J));
    PetscCall(SNESSetJacobian(c->snes, lagged ? c->J : c->K, lagged ? c->J : c->K, snes_tangent, c));
    /* absolute tolerance on the forces from the largest modulus (the bulk term of the
     * film): the residual of a converged state sits at round-off of lam_f, below which
     * Newton cannot go */
    const double lam_f = 2.0 * c->par->mu_ratio * c->par->nu / (1.0 - 2.0 * c->par->nu);
    PetscCall(SNESSetTolerances(c->snes, 1e-10 * lam_f, 1e-10, 1e-14, 30, 1000));
    PetscCall(newton_solver(c, lagged));
    PetscCall(SNESSetFromOptions(c->snes));

    PetscCall(KSPCreate(PETSC_COMM_WORLD, &c->kin));
    PetscCall(KSPSetOptionsPrefix(c->kin, "tissue_inertia_"));
    PetscCall(ldlt(c->kin));
    PetscCall(KSPSetOperators(c->kin, c->K, c->K));
    PetscCall(KSPGetPC(c->kin, &pc));
    PetscCall(PCFactorSetUpMatSolverType(pc));
    PetscCall(PCFactorGetMatrix(pc, &Fm));
    PetscCall(MatMumpsSetIcntl(Fm, 13, 1)); /* the inertia on several ranks needs it */
    PetscCall(MatMumpsSetIcntl(Fm, 24, 1)); /* null pivots detected (and counted as zero) */
    PetscCall(KSPSetFromOptions(c->kin));
    PetscFunctionReturn(0);
}

static void cell_free(cell *c)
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

/* ---- one load step: Newton, then the inertia ---------------------------------------- */

/* Newton at load t into x from the predictor from + dt v (v: du/dt along the stable
 * branch, or NULL); *ok = 0 when SNES did not converge (*why set) */
PetscErrorCode tissue_newton(cell *c, double t, Vec from, Vec v, double dt, Vec x, int *ok, const char **why)
{
    SNESConvergedReason reason;
    PetscInt its;
    PetscFunctionBeginUser;
    tissue_set_load(c, t);
    const int lagged = c->par->newton_pc == FOL_TISSUE_PC_LAGGED;
    for (int attempt = 0; attempt < 1 + lagged; attempt++) {
        PetscCall(VecCopy(from, x));
        if (v)
            PetscCall(VecAXPY(x, dt, v));
        if (attempt) /* the lagged preconditioner failed: this step with a fresh LDL^T per iteration */
            PetscCall(newton_solver(c, 0));
        PetscCall(SNESSolve(c->snes, NULL, x));
        PetscCall(SNESGetConvergedReason(c->snes, &reason));
        PetscCall(SNESGetIterationNumber(c->snes, &its));
        c->newton_its += its;
        if (attempt)
            PetscCall(newton_solver(c, 1));
        if (reason > 0)
            break;
    }
    *ok = reason > 0;
    *why = SNESConvergedReasons[reason];
    if (*ok)
        c->steps++;
    PetscFunctionReturn(0);
}

/* number of negative eigenvalues of the tangent at x */
PetscErrorCode tissue_inertia(cell *c, Vec x, PetscInt *nneg)
{
    PC pc;
    Mat Fm;
    PetscInt nzero, npos;
    PetscFunctionBeginUser;
    PetscCall(tissue_form(c, x, NULL, c->K));
    PetscCall(KSPSetOperators(c->kin, c->K, c->K));
    PetscCall(KSPSetUp(c->kin));
    PetscCall(KSPGetPC(c->kin, &pc));
    PetscCall(PCFactorGetMatrix(pc, &Fm));
    PetscCall(MatGetInertia(Fm, nneg, &nzero, &npos));
    PetscFunctionReturn(0);
}

/* smallest eigenvalue of the tangent at x among the few nearest zero (shift-invert at
 * 0, Krylov-Schur); its vector into v (if v).  *ok = 0 when none converged. */
PetscErrorCode tissue_smallest_eig(cell *c, Vec x, double *lam, Vec v, int *ok)
{
    EPS eps;
    ST st;
    KSP ksp;
    PetscInt nconv;
    PetscFunctionBeginUser;
    PetscCall(tissue_form(c, x, NULL, c->K));
    PetscCall(EPSCreate(PETSC_COMM_WORLD, &eps));
    PetscCall(EPSSetOptionsPrefix(eps, "tissue_"));
    PetscCall(EPSSetOperators(eps, c->K, NULL));
    PetscCall(EPSSetProblemType(eps, EPS_HEP));
    PetscCall(EPSSetTarget(eps, 0.0));
    PetscCall(EPSSetWhichEigenpairs(eps, EPS_TARGET_MAGNITUDE));
    PetscCall(EPSSetDimensions(eps, 4, PETSC_DEFAULT, PETSC_DEFAULT));
    PetscCall(EPSSetTolerances(eps, 1e-10, 500));
    PetscCall(EPSGetST(eps, &st));
    PetscCall(STSetType(st, STSINVERT));
    PetscCall(STGetKSP(st, &ksp));
    PetscCall(ldlt(ksp));
    PetscCall(EPSSetFromOptions(eps));
    PetscCall(EPSSolve(eps));
    PetscCall(EPSGetConverged(eps, &nconv));
    *ok = nconv > 0;
    *lam = INFINITY;
    int best = -1;
    for (PetscInt i = 0; i < nconv; i++) {
        PetscScalar kr;
        PetscCall(EPSGetEigenvalue(eps, i, &kr, NULL));
        if (PetscRealPart(kr) < *lam) {
            *lam = PetscRealPart(kr);
            best = (int)i;
        }
    }
    if (v && best >= 0)
        PetscCall(EPSGetEigenvector(eps, best, v, NULL));
    PetscCall(EPSDestroy(&eps));
    PetscFunctionReturn(0);
}

/* ---- the mode's wave number ---------------------------------------------------------- */

/* the top surface's normal displacement of the coefficients a (natural ordering) at
 * sample (sx, sy) of an n1 x n2 grid */
static double top_value(const cell *c, const PetscScalar *a, int sx, int sy, int n1, int n2)
{
    const int d = c->d, M = c->sx.n_basis, My = d == 3 ? c->sy.n_basis : 1, N = c->sz.n_basis;
    double x = (sx + 0.5) * c->Lx / n1, Nx[FOL_SPLINE_MAX_P + 1], Ny[FOL_SPLINE_MAX_P + 1] = {1.0};
    int ex = fol_spline_find_el(&c->sx, x), ey = 0, py = 0;
    fol_spline_eval(&c->sx, ex, x, Nx, NULL);
    if (d == 3) {
        double y = (sy + 0.5) * c->Ly / n2;
        ey = fol_spline_find_el(&c->sy, y);
        fol_spline_eval(&c->sy, ey, y, Ny, NULL);
        py = c->p;
    }
    double v = 0.0;
    for (int b = 0; b <= py; b++) {
        PetscInt iy = d == 3 ? (c->sy.first[ey] + b) % My : 0;
        for (int k = 0; k <= c->p; k++) {
            PetscInt ix = (c->sx.first[ex] + k) % M;
            v += Nx[k] * Ny[b] * a[(((PetscInt)(N - 1) * My + iy) * M + ix) * d + d - 1];
        }
    }
    return v;
}

/* dominant wave (m1 >= 0, m2; m1 = m2 = 0 when there is none) of the n1 x n2 samples u
 * (row-major, X1 fastest) by a separable DFT, and its share of the wave energy; re, im:
 * scratch of (n1/2 + 1) n2 */
static void dominant_wave(const double *u, int n1, int n2, double *re, double *im, int m[2], double *frac)
{
    const int h1 = n1 / 2 + 1;
    m[0] = m[1] = 0;
    for (int j = 0; j < n2; j++) /* along X1 */
        for (int k = 0; k < h1; k++) {
            double r = 0.0, s = 0.0;
            for (int i = 0; i < n1; i++) {
                r += u[j * n1 + i] * cos(2.0 * M_PI * k * i / n1);
                s -= u[j * n1 + i] * sin(2.0 * M_PI * k * i / n1);
            }
            re[k * n2 + j] = r;
            im[k * n2 + j] = s;
        }
    double total = 0.0, best = -1.0;
    for (int k = 0; k < h1; k++) /* along X2, then the energy of (k, l) */
        for (int l = 0; l < n2; l++) {
            double r = 0.0, s = 0.0;
            for (int j = 0; j < n2; j++) {
                double cs = cos(2.0 * M_PI * l * j / n2), sn = sin(2.0 * M_PI * l * j / n2);
                r += re[k * n2 + j] * cs + im[k * n2 + j] * sn;
                s += im[k * n2 + j] * cs - re[k * n2 + j] * sn;
            }
            double e2 = r * r + s * s;
            int ml = l <= n2 / 2 ? l : l - n2;
            if (k == 0 && ml <= 0) /* (0, 0) is no wave; (0, -l) is (0, l) */
                continue;
            total += e2;
            if (e2 > best * (1.0 + 1e-9)) {
                best = e2;
                m[0] = k;
                m[1] = ml;
            }
        }
    if (!(total > 0))
        m[0] = m[1] = 0;
    *frac = total > 0 ? best / total : 0.0;
}

/* Dominant Fourier indices (m1 >= 0, m2) across the cell of the top surface's normal
 * displacement of v (sampled on 8 points per element in 2-D, 4 x 4 in 3-D; a separable
 * DFT), and the fraction of the top's wave energy in that mode and its mirror (m1, -m2);
 * m1 = m2 = 0 (mode unknown) when the top hardly moves (a k = 0 shear mode). */
PetscErrorCode tissue_gather(cell *c, Vec v, Vec *seq)
{
    Vec nat;
    VecScatter sc;
    PetscFunctionBeginUser;
    PetscCall(DMDACreateNaturalVector(c->da, &nat));
    PetscCall(DMDAGlobalToNaturalBegin(c->da, v, INSERT_VALUES, nat));
    PetscCall(DMDAGlobalToNaturalEnd(c->da, v, INSERT_VALUES, nat));
    PetscCall(VecScatterCreateToZero(nat, &sc, seq));
    PetscCall(VecScatterBegin(sc, nat, *seq, INSERT_VALUES, SCATTER_FORWARD));
    PetscCall(VecScatterEnd(sc, nat, *seq, INSERT_VALUES, SCATTER_FORWARD));
    PetscCall(VecScatterDestroy(&sc));
    PetscCall(VecDestroy(&nat));
    PetscFunctionReturn(0);
}

PetscErrorCode tissue_scatter(cell *c, const double *a, Vec v)
{
    Vec nat, seq;
    VecScatter sc;
    PetscMPIInt rank;
    PetscFunctionBeginUser;
    PetscCall(DMDACreateNaturalVector(c->da, &nat));
    PetscCall(VecScatterCreateToZero(nat, &sc, &seq));
    PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
    if (rank == 0) {
        PetscScalar *x;
        PetscInt n;
        PetscCall(VecGetLocalSize(seq, &n));
        PetscCall(VecGetArray(seq, &x));
        for (PetscInt i = 0; i < n; i++)
            x[i] = a[i];
        PetscCall(VecRestoreArray(seq, &x));
    }
    PetscCall(VecScatterBegin(sc, seq, nat, INSERT_VALUES, SCATTER_REVERSE));
    PetscCall(VecScatterEnd(sc, seq, nat, INSERT_VALUES, SCATTER_REVERSE));
    PetscCall(DMDANaturalToGlobalBegin(c->da, nat, INSERT_VALUES, v));
    PetscCall(DMDANaturalToGlobalEnd(c->da, nat, INSERT_VALUES, v));
    PetscCall(VecScatterDestroy(&sc));
    PetscCall(VecDestroy(&seq));
    PetscCall(VecDestroy(&nat));
    PetscFunctionReturn(0);
}

/* the vectors v gathered into snap->vec on rank 0 (*nomem: out of memory there) */
static PetscErrorCode snapshot_vectors(cell *c, tissue_snapshot *snap, Vec v[TISSUE_SNAP_VECS], int *nomem)
{
    PetscMPIInt rank;
    PetscFunctionBeginUser;
    PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
    *nomem = 0;
    for (int i = 0; i < TISSUE_SNAP_VECS; i++) {
        Vec seq;
        PetscCall(tissue_gather(c, v[i], &seq));
        if (rank == 0) {
            const PetscScalar *a;
            PetscInt n;
            PetscCall(VecGetLocalSize(seq, &n));
            snap->n = n;
            snap->vec[i] = malloc(((size_t)n + 1) * sizeof *snap->vec[i]);
            *nomem |= !snap->vec[i];
            PetscCall(VecGetArrayRead(seq, &a));
            for (PetscInt j = 0; snap->vec[i] && j < n; j++)
                snap->vec[i][j] = PetscRealPart(a[j]);
            PetscCall(VecRestoreArrayRead(seq, &a));
        }
        PetscCall(VecDestroy(&seq));
    }
    PetscFunctionReturn(0);
}

PetscErrorCode tissue_checkpoint(cell *c, search *s, tissue_snapshot *snap, Vec v[TISSUE_SNAP_VECS])
{
    const tissue_hooks *h = s->hooks;
    PetscMPIInt rank;
    int nomem = 0, rc = FOL_OK;
    PetscFunctionBeginUser;
    if (!h || !h->poll)
        PetscFunctionReturn(0);
    int want = h->poll(h->ctx); /* a signal may reach one rank only: the largest answer */
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &want, 1, MPI_INT, MPI_MAX, PETSC_COMM_WORLD));
    if (!want)
        PetscFunctionReturn(0);
    PetscCall(snapshot_vectors(c, snap, v, &nomem));
    PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
    snap->seconds = s->seconds0 + MPI_Wtime() - s->t_start;
    if (rank == 0)
        rc = nomem ? fol_error_set(s->err, FOL_ENOMEM, "tissue: out of memory for the point's snapshot")
                   : h->save(h->ctx, snap, s->err);
    tissue_snapshot_free(snap);
    PetscCallMPI(MPI_Bcast(&rc, 1, MPI_INT, 0, PETSC_COMM_WORLD));
    s->hook_rc = rc;
    s->stopped = !rc && want > 1;
    PetscFunctionReturn(0);
}

int tissue_snapshot_fits(const cell *c, const fol_tissue_result *built, const tissue_snapshot *f, int phase,
                         fol_error *err)
{
    const long dofs = (long)c->sx.n_basis * (c->d == 3 ? c->sy.n_basis : 1) * c->sz.n_basis * c->d;
    const char *why = NULL;
    if (f->phase != phase)
        why = phase == TISSUE_SNAP_ONSET ? "it is of the continuation, not of the onset search"
                                         : "it is of the onset search, not of the continuation";
    else if (f->n != dofs)
        why = "its vectors are not the cell's size (another mesh?)";
    else if (f->res.eps_analytic != built->eps_analytic || f->res.kh_analytic != built->kh_analytic)
        why = "it is of another point (its analytical onset differs)";
    else if (phase == TISSUE_SNAP_ONSET &&
             !(f->t_lo >= 0 && (f->t_hi < 0 || f->t_hi > f->t_lo) && f->next >= 1 && f->steps >= 1 &&
               f->res.n_history >= 1 && f->res.n_history <= FOL_TISSUE_MAX_HISTORY && f->newton_its >= 0))
        why = "its load bracket or counters are inconsistent";
    else if (phase == TISSUE_SNAP_POST && !(f->res.t_hi > f->res.t_lo && f->res.t_lo > 0 && f->next >= 1))
        why = "its onset bracket or step is inconsistent";
    if (!why)
        return FOL_OK;
    return fol_error_set(err, FOL_EINPUT, "tissue: the point's saved state does not fit it: %s", why);
}

double tissue_top_amplitude(const cell *c, const PetscScalar *a)
{
    /* 8 points per element along each in-plane direction (X2 only in 3-D) */
    const int n1 = 8 * c->sx.n_basis, n2 = c->d == 3 ? 8 * c->sy.n_basis : 1;
    double lo = INFINITY, hi = -INFINITY;
    for (int j = 0; j < n2; j++)
        for (int i = 0; i < n1; i++) {
            double v = top_value(c, a, i, j, n1, n2);
            lo = fmin(lo, v);
            hi = fmax(hi, v);
        }
    return 0.5 * (hi - lo);
}

PetscErrorCode tissue_top_fourier(cell *c, Vec v, int m_out[2], double *frac_out)
{
    Vec seq;
    PetscMPIInt rank;
    int m[2] = {0, 0};
    double frac = 0.0;
    PetscFunctionBeginUser;
    PetscCall(tissue_gather(c, v, &seq));
    PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
    if (rank == 0) {
        const PetscScalar *a;
        PetscInt n;
        const int n1 = (c->d == 3 ? 4 : 8) * c->sx.n_basis, n2 = c->d == 3 ? 4 * c->sy.n_basis : 1;
        const int h1 = n1 / 2 + 1;
        double vmax = 0.0, rms = 0.0, *u, *re, *im;
        PetscCall(VecGetArrayRead(seq, &a));
        PetscCall(VecGetLocalSize(seq, &n));
        for (PetscInt i = 0; i < n; i++)
            vmax = fmax(vmax, fabs(a[i]));
        PetscCall(PetscMalloc3(n1 * n2, &u, h1 * n2, &re, h1 * n2, &im));
        for (int j = 0; j < n2; j++)
            for (int i = 0; i < n1; i++) {
                u[j * n1 + i] = top_value(c, a, i, j, n1, n2);
                rms += u[j * n1 + i] * u[j * n1 + i] / (n1 * n2);
            }
        dominant_wave(u, n1, n2, re, im, m, &frac);
        if (!(sqrt(rms) > 1e-6 * vmax)) /* the top hardly moves: no wave */
            m[0] = m[1] = 0;
        PetscCall(PetscFree3(u, re, im));
        PetscCall(VecRestoreArrayRead(seq, &a));
    }
    PetscCallMPI(MPI_Bcast(m, 2, MPI_INT, 0, PETSC_COMM_WORLD));
    PetscCallMPI(MPI_Bcast(&frac, 1, MPI_DOUBLE, 0, PETSC_COMM_WORLD));
    m_out[0] = m[0];
    m_out[1] = m[1];
    *frac_out = frac;
    PetscCall(VecDestroy(&seq));
    PetscFunctionReturn(0);
}

/* ---- the onset search ------------------------------------------------------------------ */

/* a converged load step into the result's history (the eigenvalue is known later, at
 * the bracket ends only); no history when c->out is NULL (the continuation) */
static void record_step(cell *c, double t, PetscInt nneg, long its)
{
    fol_tissue_result *o = c->out;
    if (o && o->n_history < FOL_TISSUE_MAX_HISTORY)
        o->history[o->n_history++] = (fol_tissue_load_step){t, (int)nneg, (int)its, NAN};
}

/* the smallest eigenvalue lam at load t into the last history entry of that load */
static void record_eig(cell *c, double t, double lam)
{
    for (int i = c->out ? c->out->n_history - 1 : -1; i >= 0; i--)
        if (c->out->history[i].t == t) {
            c->out->history[i].eig = lam;
            return;
        }
}

/* the stable end moves to (t, s->u); the secant through the old end is the predictor */
static PetscErrorCode move_lo(search *s, double t)
{
    PetscFunctionBeginUser;
    PetscCall(VecWAXPY(s->v, -1.0, s->u_lo, s->u));
    PetscCall(VecScale(s->v, 1.0 / (t - s->t_lo)));
    PetscCall(VecCopy(s->u, s->u_lo));
    s->t_lo = t;
    PetscFunctionReturn(0);
}

/* Converged state at t (or at a sub-step on the way, if that is already unstable) in
 * s->u with its inertia: Newton from the stable state at s->t_lo, halving the step up
 * to `depth` times when Newton fails.  *ok = 0: failed (s->fail_t, s->why). */
static PetscErrorCode advance(cell *c, search *s, double t, int depth, double *t_at, PetscInt *nneg, int *ok)
{
    PetscFunctionBeginUser;
    const long its0 = c->newton_its;
    PetscCall(tissue_newton(c, t, s->u_lo, s->v, t - s->t_lo, s->u, ok, &s->why));
    if (*ok) {
        PetscCall(tissue_inertia(c, s->u, nneg));
        record_step(c, t, *nneg, c->newton_its - its0);
        *t_at = t;
        PetscFunctionReturn(0);
    }
    if (depth == 0) {
        s->fail_t = t;
        PetscFunctionReturn(0);
    }
    double tm = 0.5 * (s->t_lo + t);
    PetscCall(advance(c, s, tm, depth - 1, t_at, nneg, ok));
    if (!*ok || *nneg > 0)
        PetscFunctionReturn(0);
    PetscCall(move_lo(s, tm));
    PetscCall(advance(c, s, t, depth - 1, t_at, nneg, ok));
    PetscFunctionReturn(0);
}

enum { SEARCH_OK = 0, SEARCH_NEWTON = 1, SEARCH_NONE = 2, SEARCH_UNSTABLE_START = 4, SEARCH_NOMEM = 5,
       SEARCH_STOPPED = 6, SEARCH_HOOK = 7 };

/* One load step of the bracket to t: the stable end moves up, or t becomes the unstable
 * end.  *ok = 0: Newton failed (advance). */
static PetscErrorCode bracket_step(cell *c, search *s, double t, int *ok)
{
    double t_at;
    PetscInt nneg;
    PetscFunctionBeginUser;
    PetscCall(advance(c, s, t, 4, &t_at, &nneg, ok));
    if (!*ok)
        PetscFunctionReturn(0);
    s->factor_hi = nneg > 0; /* the last factor is of the state the step converged to */
    if (nneg == 0) {
        PetscCall(move_lo(s, t_at));
    } else {
        s->t_hi = t_at;
        s->nneg_hi = nneg;
        PetscCall(VecCopy(s->u, s->u_hi));
    }
    PetscFunctionReturn(0);
}

PetscErrorCode tissue_first_factor(cell *c, Vec z)
{
    PetscInt nneg;
    PetscFunctionBeginUser;
    PetscCall(VecZeroEntries(z));
    tissue_set_load(c, 0.0);
    PetscCall(tissue_inertia(c, z, &nneg));
    PetscFunctionReturn(0);
}

/* The search's start t = 0: equilibrium under the held eps_yy of an eta path (u = 0
 * otherwise), stable or SEARCH_UNSTABLE_START. */
static PetscErrorCode bracket_start(cell *c, search *s, int *status)
{
    PetscInt nneg = 0;
    int ok;
    PetscFunctionBeginUser;
    s->t_lo = 0.0;
    s->t_hi = -1.0;
    s->next = 0;
    PetscCall(VecZeroEntries(s->v));
    PetscCall(tissue_first_factor(c, s->u_lo));
    PetscCall(tissue_newton(c, 0.0, s->u_lo, NULL, 0.0, s->u, &ok, &s->why));
    if (!ok) {
        s->fail_t = 0.0;
        *status = SEARCH_NEWTON;
        PetscFunctionReturn(0);
    }
    c->steps = 0; /* load steps count from this start */
    PetscCall(tissue_inertia(c, s->u, &nneg));
    record_step(c, 0.0, nneg, c->newton_its);
    PetscCall(VecCopy(s->u, s->u_lo));
    s->factor_hi = 0;
    *status = nneg > 0 ? SEARCH_UNSTABLE_START : SEARCH_OK;
    PetscFunctionReturn(0);
}

/* The search as the snapshot s->hooks->from left it, with the factors the uninterrupted
 * search had.  Newton's lagged preconditioner is the factor of the last converged state
 * (no counter or clock decides the lag), so that one again; before it the search's first
 * (t = 0, u = 0), because MUMPS's analysis may use the values it sees (its automatic
 * ordering and scaling choices): one factorisation per resume as insurance, the 16/2/16
 * cell resumes to the same bits without it too (measured).  The same Newton path, to
 * every bit (test). */
static PetscErrorCode bracket_resume(cell *c, search *s)
{
    const tissue_snapshot *f = s->hooks->from;
    Vec vec[TISSUE_SNAP_VECS] = {s->u_lo, s->v, s->u_hi, s->u};
    PetscInt nneg;
    PetscFunctionBeginUser;
    for (int i = 0; i < TISSUE_SNAP_VECS; i++)
        PetscCall(tissue_scatter(c, f->vec[i], vec[i]));
    s->t_lo = f->t_lo;
    s->t_hi = f->t_hi;
    s->nneg_hi = f->nneg_hi;
    s->next = f->next;
    s->factor_hi = f->factor_hi;
    c->steps = f->steps;
    c->newton_its = f->newton_its;
    c->out->n_history = f->res.n_history;
    memcpy(c->out->history, f->res.history, sizeof c->out->history);
    PetscCall(tissue_first_factor(c, s->u));
    tissue_set_load(c, f->factor_hi ? f->t_hi : f->t_lo);
    PetscCall(tissue_inertia(c, f->factor_hi ? s->u_hi : s->u_lo, &nneg));
    PetscFunctionReturn(0);
}

/* After a converged bracket step: the snapshot to the hooks (SEARCH_STOPPED: saved and
 * asked to stop; SEARCH_HOOK: the save failed) */
static PetscErrorCode bracket_checkpoint(cell *c, search *s, int *status)
{
    PetscFunctionBeginUser;
    *status = SEARCH_OK;
    if (!s->hooks)
        PetscFunctionReturn(0);
    tissue_snapshot snap = {.phase = TISSUE_SNAP_ONSET, .next = s->next, .factor_hi = s->factor_hi,
                            .nneg_hi = (int)s->nneg_hi, .steps = c->steps, .newton_its = c->newton_its,
                            .t_lo = s->t_lo, .t_hi = s->t_hi, .res = *c->out};
    Vec vec[TISSUE_SNAP_VECS] = {s->u_lo, s->v, s->u_hi, s->u};
    PetscCall(tissue_checkpoint(c, s, &snap, vec));
    *status = s->stopped ? SEARCH_STOPPED : s->hook_rc ? SEARCH_HOOK : SEARCH_OK;
    PetscFunctionReturn(0);
}

/* Load steps t_guess x (0.6 .. 4, then 1.5 per step up to t = 0.9) from the list's entry
 * s->next until the tangent has a negative eigenvalue (SEARCH_NONE: none up to t = 0.9). */
static PetscErrorCode bracket_walk(cell *c, double t_guess, search *s, int *status)
{
    /* dense just above the analytical onset, where a converged mesh's onset lies (the
     * discrete cell is stiffer): 11 steps to a 1e-4 bracket at +0.2 %, 15 before */
    static const double f[] = {0.6,  0.9,  0.98, 1.0, 1.005, 1.01, 1.02, 1.04, 1.07, 1.1,
                               1.2,  1.35, 1.5,  1.75, 2.0,  2.5,  3.0,  4.0};
    const double t_max = 0.9;
    const size_t nf = sizeof f / sizeof f[0];
    int ok;
    PetscFunctionBeginUser;
    for (size_t k = (size_t)s->next; s->t_hi < 0; k++) { /* past the list: x 1.5 per step up to t_max */
        double t = fmin(k < nf ? f[k] * t_guess : 1.5 * s->t_lo, t_max);
        if (t <= s->t_lo)
            break;
        s->next = (int)k + 1;
        PetscCall(bracket_step(c, s, t, &ok));
        if (!ok) {
            *status = SEARCH_NEWTON;
            PetscFunctionReturn(0);
        }
        PetscCall(bracket_checkpoint(c, s, status));
        if (*status)
            PetscFunctionReturn(0);
    }
    *status = s->t_hi < 0 ? SEARCH_NONE : SEARCH_OK;
    PetscFunctionReturn(0);
}

/* The walk to the first unstable state, then bisection on the inertia (integer decisions
 * only: the same on any number of ranks) to a bracket of relative width tol; from the
 * start, or from a snapshot (s->hooks->from). */
static PetscErrorCode bracket_onset(cell *c, double t_guess, search *s, int *status)
{
    int ok;
    PetscFunctionBeginUser;
    *status = SEARCH_OK;
    if (s->hooks && s->hooks->from && s->hooks->from->phase == TISSUE_SNAP_ONSET)
        PetscCall(bracket_resume(c, s));
    else
        PetscCall(bracket_start(c, s, status));
    if (*status)
        PetscFunctionReturn(0);
    PetscCall(bracket_walk(c, t_guess, s, status));
    while (*status == SEARCH_OK && s->t_hi - s->t_lo > c->par->tol * s->t_hi) {
        PetscCall(bracket_step(c, s, 0.5 * (s->t_lo + s->t_hi), &ok));
        if (!ok) {
            *status = SEARCH_NEWTON;
            PetscFunctionReturn(0);
        }
        PetscCall(bracket_checkpoint(c, s, status));
    }
    PetscFunctionReturn(0);
}

/* eigenvalues at the bracket ends, the mode at the unstable end and its wave number */
static PetscErrorCode finish(cell *c, search *s, fol_tissue_result *out, int *eig_ok)
{
    int ok_lo, ok_hi;
    double frac = 0.0;
    PetscFunctionBeginUser;
    tissue_set_load(c, s->t_lo);
    PetscCall(tissue_smallest_eig(c, s->u_lo, &out->eig_lo, NULL, &ok_lo));
    tissue_set_load(c, s->t_hi);
    PetscCall(tissue_smallest_eig(c, s->u_hi, &out->eig_hi, s->u, &ok_hi));
    *eig_ok = ok_lo && ok_hi;
    if (!*eig_ok)
        PetscFunctionReturn(0);
    record_eig(c, s->t_lo, out->eig_lo);
    record_eig(c, s->t_hi, out->eig_hi);
    int m[2] = {0, 0};
    PetscCall(tissue_top_fourier(c, s->u, m, &frac));
    double t = 0.5 * (s->t_lo + s->t_hi);
    tissue_set_load(c, t);
    /* wave numbers in the film's stress-free configuration */
    const fol_tissue_mat *film = &c->mat[FILM];
    const int d = c->d;
    double Lx_free = c->Lx * film->g[0], h_free = film->g[d - 1];
    double Ly_free = d == 3 ? c->Ly * film->g[1] : 1.0;
    out->wave_m = m[0];
    out->wave_m2 = m[1];
    out->kh_cell = 2.0 * M_PI * c->par->waves * h_free / Lx_free;
    out->kh = 2.0 * M_PI * m[0] * h_free / Lx_free;
    out->rho_h = d == 3 ? 2.0 * M_PI * abs(m[1]) * h_free / Ly_free : 0.0;
    if (m[0] == 0 && m[1] == 0)
        out->mode = -1;
    else if (m[1] == 0)
        out->mode = FOL_MODE_UNIAXIAL_X1;
    else if (m[0] == 0)
        out->mode = FOL_MODE_UNIAXIAL_X2;
    else if (fabs(out->kh - out->rho_h) <= 1e-9 * out->kh)
        out->mode = FOL_MODE_CHECKERBOARD;
    else
        out->mode = FOL_MODE_OBLIQUE;
    out->mode_fraction = frac;
    out->n_neg = (int)s->nneg_hi;
    out->tie = s->nneg_hi > 2; /* one wave crossing is a cos/sin pair (the cell's translations) */
    out->t_lo = s->t_lo;
    out->t_hi = s->t_hi;
    if (c->par->loading == FOL_TISSUE_COMPRESSION) {
        out->eps_xx = t;
        out->eps_yy = c->eps_yy;
    } else {
        out->eps_xx = 1.0 - 1.0 / c->g[0];
        out->eps_yy = 1.0 - 1.0 / c->g[1];
    }
    memcpy(out->g, c->g, sizeof out->g);
    PetscFunctionReturn(0);
}

/* ---- the control net: the mode and the unstable state for the result file ------------------ */

/* v in natural order (X1 fastest) into a[] on rank 0 */
static PetscErrorCode gather_natural(cell *c, Vec v, double *a)
{
    Vec seq;
    PetscMPIInt rank;
    PetscFunctionBeginUser;
    PetscCall(tissue_gather(c, v, &seq));
    PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
    if (rank == 0) {
        const PetscScalar *x;
        PetscInt n;
        PetscCall(VecGetLocalSize(seq, &n));
        PetscCall(VecGetArrayRead(seq, &x));
        for (PetscInt i = 0; i < n; i++)
            a[i] = PetscRealPart(x[i]);
        PetscCall(VecRestoreArrayRead(seq, &x));
    }
    PetscCall(VecDestroy(&seq));
    PetscFunctionReturn(0);
}

/* Greville abscissa of basis function a (unwrapped index): the mean of its inner knots */
static double greville(const fol_spline *sp, int a)
{
    double g = 0.0;
    for (int k = 1; k <= sp->p; k++)
        g += sp->U[a + k];
    return g / sp->p;
}

/* the d-component coefficients a (natural order) as n x 3 rows (X, X2, X3) */
static void to_rows(int d, const double *a, size_t n, double *rows)
{
    for (size_t i = 0; i < n; i++) {
        rows[3 * i] = a[i * d];
        rows[3 * i + 1] = d == 3 ? a[i * d + 1] : 0.0;
        rows[3 * i + 2] = a[i * d + d - 1];
    }
}

/* Control point `at` at parameters (xi, y, z): reference X and deformed x = Fbar X + u
 * (the box), or on the cylinder the polar map with u's (u_theta, u_r) rotated into
 * (X1, X3) at the point (u keeps its polar components in the field). */
static void place(const cell *c, size_t at, const double P[3], fol_tissue_field *f)
{
    const int d = c->d;
    double *X = &f->X[3 * at], *x = &f->x[3 * at];
    const double *u = &f->u[3 * at];
    if (c->curved) {
        double Xc[2], Q[4];
        fol_tissue_curved_map(&c->arc, P[0], P[2], Xc, Q);
        X[0] = Xc[0], X[1] = P[1], X[2] = Xc[1];
        x[0] = X[0] + Q[0] * u[0] + Q[1] * u[2];
        x[1] = X[1] + u[1];
        x[2] = X[2] + Q[2] * u[0] + Q[3] * u[2];
        return;
    }
    double Xd[3] = {P[0], d == 3 ? P[1] : P[2], P[2]}, y[3] = {0, 0, 0};
    for (int r = 0; r < d; r++) { /* Fbar X in the cell's d coordinates */
        y[r] = 0.0;
        for (int q = 0; q < d; q++)
            y[r] += c->Fbar[r * d + q] * Xd[q];
    }
    memcpy(X, P, 3 * sizeof *X);
    x[0] = y[0] + u[0];
    x[1] = d == 3 ? y[1] + u[1] : 0.0;
    x[2] = y[d - 1] + u[2];
}

/* The control net at the unstable end (rank 0; s->u holds the mode, s->u_hi the state). */
static PetscErrorCode control_net(cell *c, search *s, fol_tissue_field *f, int *nomem)
{
    const int d = c->d, M = c->sx.n_basis, My = d == 3 ? c->sy.n_basis : 1, N = c->sz.n_basis;
    const size_t n = (size_t)M * My * N;
    double *a = calloc(n * d, sizeof *a); /* filled on rank 0 only */
    f->n1 = M, f->n2 = My, f->n3 = N;
    f->X = malloc(3 * n * sizeof *f->X), f->u = malloc(3 * n * sizeof *f->u);
    f->x = malloc(3 * n * sizeof *f->x), f->mode = malloc(3 * n * sizeof *f->mode);
    PetscFunctionBeginUser;
    *nomem = !a || !f->X || !f->u || !f->x || !f->mode;
    if (*nomem) {
        free(a);
        PetscFunctionReturn(0);
    }
    PetscCall(gather_natural(c, s->u, a));
    to_rows(d, a, n, f->mode);
    double big = 0.0;
    for (size_t i = 0; i < 3 * n; i++)
        big = fabs(f->mode[i]) > fabs(big) ? f->mode[i] : big;
    for (size_t i = 0; big != 0.0 && i < 3 * n; i++) /* max |component| 1, the largest positive */
        f->mode[i] /= big;
    PetscCall(gather_natural(c, s->u_hi, a));
    to_rows(d, a, n, f->u);
    tissue_set_load(c, s->t_hi);
    for (int k = 0; k < N; k++)
        for (int j = 0; j < My; j++)
            for (int i = 0; i < M; i++) {
                const double P[3] = {greville(&c->sx, i), d == 3 ? greville(&c->sy, j) : 0.0, greville(&c->sz, k)};
                place(c, ((size_t)k * My + j) * M + i, P, f);
            }
    free(a);
    PetscFunctionReturn(0);
}

void fol_tissue_field_free(fol_tissue_field *f)
{
    free(f->X);
    free(f->u);
    free(f->x);
    free(f->mode);
    memset(f, 0, sizeof *f);
}

/* ---- the public functions ---------------------------------------------------------------- */

int fol_tissue_initialized(void) { return PetscInitializeCalled && !PetscFinalizeCalled; }

int fol_tissue_available(void) { return 1; }

int fol_tissue_is_root(void)
{
    PetscMPIInt rank = 0;
    if (PetscInitializeCalled && !PetscFinalizeCalled)
        MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
    return rank == 0;
}

/* PETSc's message of the first error of the current failure (PETSc's error handler is
 * process-global state, so is this; it is only written by the handler below) */
static char petsc_message[512];

static PetscErrorCode keep_message(MPI_Comm comm, int line, const char *fun, const char *file, PetscErrorCode n,
                                   PetscErrorType p, const char *mess, void *ctx)
{
    (void)comm;
    (void)ctx;
    if (p == PETSC_ERROR_INITIAL)
        snprintf(petsc_message, sizeof petsc_message, "%s (%s, %s:%d)", mess ? mess : "", fun, file, line);
    return n;
}

int fol_tissue_init(fol_error *err)
{
    if (PetscInitializeCalled)
        return FOL_OK;
    /* folia's own error handling: no PETSc signal handlers, errors returned, not printed */
    PetscErrorCode ierr = PetscOptionsSetValue(NULL, "-no_signal_handler", NULL);
    if (!ierr)
        ierr = SlepcInitialize(NULL, NULL, NULL, NULL);
    if (!ierr)
        ierr = PetscPushErrorHandler(keep_message, NULL);
    if (ierr)
        return fol_error_set(err, FOL_ENUMERIC, "tissue: PETSc/SLEPc initialisation failed (error %d)", (int)ierr);
    return FOL_OK;
}

void fol_tissue_finalize(void)
{
    if (PetscInitializeCalled && !PetscFinalizeCalled)
        (void)SlepcFinalize();
}

int tissue_petsc_fail(fol_error *err, PetscErrorCode ierr, const char *what)
{
    const char *text = NULL;
    PetscErrorMessage(ierr, &text, NULL);
    return fol_error_set(err, FOL_ENUMERIC, "tissue: PETSc error %d (%s) %s: %s", (int)ierr, text ? text : "unknown",
                         what, petsc_message);
}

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

static PetscErrorCode solve_cell(cell *c, double t_guess, fol_tissue_result *out, int *status, search *s,
                                 fol_tissue_field *field)
{
    int eig_ok = 0, nomem = 0;
    PetscFunctionBeginUser;
    PetscCall(DMCreateGlobalVector(c->da, &s->u));
    PetscCall(VecDuplicate(s->u, &s->u_lo));
    PetscCall(VecDuplicate(s->u, &s->u_hi));
    PetscCall(VecDuplicate(s->u, &s->v));
    PetscCall(bracket_onset(c, t_guess, s, status));
    if (*status == SEARCH_OK) {
        PetscCall(finish(c, s, out, &eig_ok));
        if (!eig_ok)
            *status = 3;
    }
    if (*status == SEARCH_OK && field)
        PetscCall(control_net(c, s, field, &nomem));
    if (nomem)
        *status = SEARCH_NOMEM;
    PetscFunctionReturn(0);
}

/* folia's error for a search that ended with status (SEARCH_*; 3: no eigenpair) */
static int search_error(const fol_tissue_params *p, const cell *c, const search *s, int status, fol_error *err)
{
    if (status == SEARCH_NEWTON)
        return fol_error_set(err, FOL_ENUMERIC,
                             "tissue: Newton did not converge at load step %d (t = %.6g, from the stable state at "
                             "t = %.6g, after 4 step halvings): SNES %s",
                             c->steps + 1, s->fail_t, s->t_lo, s->why);
    if (status == SEARCH_NONE)
        return fol_error_set(err, FOL_ENUMERIC, "tissue: no instability up to t = %.3g (%d load steps)", s->t_lo,
                             c->steps);
    if (status == SEARCH_UNSTABLE_START)
        return fol_error_set(err, FOL_EINPUT,
                             "tissue: the cell is already unstable at eps_xx = 0 under the held eps_yy = %.6g "
                             "(eta = %g): the onset of this path is at its start",
                             1.0 - p->path_value, p->path_value);
    if (status == SEARCH_NOMEM)
        return fol_error_set(err, FOL_ENOMEM, "tissue: out of memory for the control net's fields");
    if (status == SEARCH_STOPPED)
        return fol_error_set(err, FOL_EINTERRUPT, "tissue: stopped after load step %d (bracket [%.8g, %.8g]), the point saved",
                             c->steps, s->t_lo, s->t_hi);
    if (status == SEARCH_HOOK)
        return s->hook_rc;
    if (status == 3)
        return fol_error_set(err, FOL_ENUMERIC, "tissue: the eigen-solve (SLEPc shift-invert at 0) at the bracket "
                                                "[%.8g, %.8g] returned no eigenpair", s->t_lo, s->t_hi);
    return FOL_OK;
}

int tissue_build(const fol_tissue_params *p, fol_tissue_result *out, cell *c, fol_error *err)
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
    if ((rc = build_splines(c, kh, rho, err)) || (rc = build_quadrature(c, err)))
        return rc;
    PetscErrorCode ierr = petsc_setup(c);
    return ierr ? tissue_petsc_fail(err, ierr, "while setting up the cell") : FOL_OK;
}

int tissue_open(const fol_tissue_params *p, fol_tissue_result *out, fol_tissue_field *field, cell *c, search *s,
                const tissue_hooks *h, fol_error *err)
{
    memset(s, 0, sizeof *s);
    memset(c, 0, sizeof *c);
    if (!PetscInitializeCalled)
        return fol_error_set(err, FOL_EINPUT, "tissue: fol_tissue_init was not called");
    const double t0 = MPI_Wtime();
    int rc = tissue_build(p, out, c, err), status = SEARCH_OK;
    if (rc)
        return rc;
    c->out = out;
    *s = (search){.hooks = h, .err = err, .t_start = t0};
    if (h && h->from && (rc = tissue_snapshot_fits(c, out, h->from, TISSUE_SNAP_ONSET, err)))
        return rc;
    s->seconds0 = h && h->from ? h->from->seconds : 0.0;
    PetscErrorCode ierr = solve_cell(c, out->eps_analytic, out, &status, s, field);
    if (ierr)
        return tissue_petsc_fail(err, ierr, "while searching the onset");
    if ((rc = search_error(p, c, s, status, err)))
        return rc;
    PetscInt n = 0;
    VecGetSize(s->u, &n);
    out->dofs = n;
    out->el_x = c->sx.n_el;
    out->el_y = c->d == 3 ? c->sy.n_el : 0;
    out->el_z = c->sz.n_el;
    out->steps = c->steps;
    out->newton_its = (int)c->newton_its;
    PetscMPIInt size;
    MPI_Comm_size(PETSC_COMM_WORLD, &size);
    out->ranks = size;
    out->seconds = s->seconds0 + MPI_Wtime() - t0;
    return FOL_OK;
}

void tissue_close(cell *c, search *s)
{
    if (s->u)
        VecDestroy(&s->u);
    if (s->u_lo)
        VecDestroy(&s->u_lo);
    if (s->u_hi)
        VecDestroy(&s->u_hi);
    if (s->v)
        VecDestroy(&s->v);
    cell_free(c);
}

int fol_tissue_onset(const fol_tissue_params *p, fol_tissue_result *out, fol_error *err)
{
    return fol_tissue_onset_field(p, out, NULL, err);
}

int fol_tissue_onset_field(const fol_tissue_params *p, fol_tissue_result *out, fol_tissue_field *field,
                           fol_error *err)
{
    return tissue_onset_hooked(p, NULL, out, field, err);
}

int tissue_onset_hooked(const fol_tissue_params *p, const tissue_hooks *h, fol_tissue_result *out,
                        fol_tissue_field *field, fol_error *err)
{
    if (field)
        memset(field, 0, sizeof *field);
    cell c;
    search s;
    /* MUMPS's dense kernels are OpenMP OpenBLAS calls on small fronts: a team per call
     * costs more than it gains (0.25 s instead of 8 ms per factorisation of 1440 dofs on
     * a loaded 2-core machine), so they get tissue.blas_threads (the calling thread's
     * OpenMP setting, restored on return); the stage scales with MPI ranks instead. */
    const int threads_saved = fol_lib_threads_begin(p->blas_threads);
    int rc = tissue_open(p, out, field, &c, &s, h, err);
    tissue_close(&c, &s);
    fol_lib_threads_end(threads_saved);
    if (rc)
        memset(out, 0, sizeof *out);
    if (rc && field)
        fol_tissue_field_free(field);
    return rc;
}
