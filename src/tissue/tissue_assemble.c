/* folia: the tissue cell's residual and tangent on its DMDA (one control point per DMDA
 * node, d displacement components, a box stencil of width p: the support of an element).
 * Element loops only compute local residuals and tangents (the physics:
 * src/tissue/tissue_elem.c, src/tissue/tissue_curved.c); the bottom layer is clamped. */
#include <string.h>

#include <petscdmda.h>

#include "tissue/tissue_cell.h"
#include "tissue/tissue_curved.h"
#include "tissue/tissue_elem.h"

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

/* ---- assembly ---------------------------------------------------------------------- */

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
