/* folia: the tissue cell's vectors in natural ordering (X1 fastest) on MPI rank 0:
 * gathered there and scattered back, the snapshot a checkpoint saves (and whether a saved
 * one fits the cell), and the top surface read from them (its amplitude and the mode's
 * dominant wave). */
#include <math.h>
#include <stdlib.h>

#include <petscdmda.h>

#include "tissue/spline.h"
#include "tissue/tissue_cell.h"
#include "tissue/tissue_snapshot.h"

/* ---- natural ordering on rank 0 ---------------------------------------------------- */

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

/* ---- the snapshot of a checkpoint -------------------------------------------------- */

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
    if (!h)
        PetscFunctionReturn(0);
    PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
    if (h->step && rank == 0)
        h->step(h->ctx, snap, s->seconds0 + MPI_Wtime() - s->t_start);
    if (!h->poll)
        PetscFunctionReturn(0);
    int want = h->poll(h->ctx); /* a signal may reach one rank only: the largest answer */
    PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &want, 1, MPI_INT, MPI_MAX, PETSC_COMM_WORLD));
    if (!want)
        PetscFunctionReturn(0);
    PetscCall(snapshot_vectors(c, snap, v, &nomem));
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

/* ---- the top surface: its amplitude and the mode's wave number ---------------------- */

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

/* Dominant Fourier indices (m1 >= 0, m2) across the cell of the top surface's normal
 * displacement of v (sampled on 8 points per element in 2-D, 4 x 4 in 3-D; a separable
 * DFT), and the fraction of the top's wave energy in that mode and its mirror (m1, -m2);
 * m1 = m2 = 0 (mode unknown) when the top hardly moves (a k = 0 shear mode). */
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
