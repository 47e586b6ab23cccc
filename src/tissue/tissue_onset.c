/* folia: the numerical tissue model's onset search on PETSc and SLEPc (see
 * include/folia/tissue.h, doc/tissue.md): load steps from the start to the first unstable
 * state, bisection on the inertia, the eigenvalues and the mode's wave number at the
 * bracket, the control net for the result file; the public onset functions.  The PETSc
 * session: src/tissue/tissue_petsc.c; the cell: src/tissue/tissue_mesh.c and
 * src/tissue/tissue_step.c (tissue_build); its residual and tangent:
 * src/tissue/tissue_assemble.c; a load step: src/tissue/tissue_step.c; its vectors on
 * rank 0: src/tissue/tissue_gather.c. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <petscdmda.h>
#include <petscsnes.h>
#include <slepceps.h>

#include "core/par.h"
#include "folia/stability.h"
#include "folia/tissue.h"
#include "tissue/spline.h"
#include "tissue/tissue_cell.h"
#include "tissue/tissue_curved.h"

enum { FILM = TISSUE_FILM, SUBSTRATE = TISSUE_SUBSTRATE };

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

/* ---- the onset of one point ----------------------------------------------------------------- */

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
    if (status == SEARCH_STOPPED && s->t_hi < 0) /* no unstable load yet: t_hi is unset, not a value */
        return fol_error_set(err, FOL_EINTERRUPT, "tissue: stopped after load step %d (stable up to t = %.8g), the point saved",
                             c->steps, s->t_lo);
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
    tissue_cell_free(c);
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

/* fol_tissue_onset_progress: the step hook in the public callback's terms */
typedef struct progress_ctx {
    fol_tissue_progress_fn fn;
    void *ctx;
    double tol;
} progress_ctx;

static void progress_step(void *ctx, const tissue_snapshot *snap, double seconds)
{
    const progress_ctx *pc = ctx;
    int left = -1; /* walking: the bracket's upper end not met yet */
    if (snap->t_hi > 0) {
        left = 0;
        for (double w = snap->t_hi - snap->t_lo; w > pc->tol * snap->t_hi; w *= 0.5)
            left++;
    }
    pc->fn(pc->ctx, snap->steps, snap->t_lo, snap->t_hi, left, seconds);
}

int fol_tissue_onset_progress(const fol_tissue_params *p, fol_tissue_progress_fn fn, void *ctx,
                              fol_tissue_result *out, fol_error *err)
{
    progress_ctx pc = {fn, ctx, p->tol};
    tissue_hooks h = {.step = fn ? progress_step : NULL, .ctx = &pc};
    return tissue_onset_hooked(p, &h, out, NULL, err);
}

int tissue_onset_hooked(const fol_tissue_params *point, const tissue_hooks *h, fol_tissue_result *out,
                        fol_tissue_field *field, fol_error *err)
{
    if (field)
        memset(field, 0, sizeof *field);
    fol_tissue_params mirror;
    const int mirrored = tissue_mirror_params(point, &mirror);
    const fol_tissue_params *p = &mirror; /* the cell's axes */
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
    if (!rc)
        tissue_cell_answered(p, mirrored, out);
    return rc;
}

void tissue_cell_answered(const fol_tissue_params *cell_p, int mirrored, fol_tissue_result *out)
{
    out->model = FOL_TISSUE_MODEL_CELL;
    tissue_plane_strain_unresolved(cell_p, out);
    if (mirrored)
        tissue_result_mirror(out);
}
