/* folia: post-buckling of the tissue cell, flat or curved, plane strain or 3-D (Fig 9d; see
 * include/folia/tissue.h).  After the onset search (src/tissue.c), load control from
 * below to above the onset with an imperfection force in the shape of the critical
 * mode: without one, Newton from a perturbed fundamental state falls back onto the
 * fundamental branch, which stays an equilibrium past the onset (the prototype of issue
 * 19 measured that with a 1e-4 h perturbation); the force makes the path unique and
 * smooth (an imperfect pitchfork) and fixes the wave's phase along the periodic cell. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <omp.h>

#include "src/par.h"
#include "src/tissue_cell.h"

/* the top amplitude of v (every rank) */
static PetscErrorCode amplitude(cell *c, Vec v, double *amp)
{
    Vec seq;
    PetscMPIInt rank;
    PetscFunctionBeginUser;
    PetscCall(tissue_gather(c, v, &seq));
    PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
    *amp = 0.0;
    if (rank == 0) {
        const PetscScalar *a;
        PetscCall(VecGetArrayRead(seq, &a));
        *amp = tissue_top_amplitude(c, a);
        PetscCall(VecRestoreArrayRead(seq, &a));
    }
    PetscCallMPI(MPI_Bcast(amp, 1, MPI_DOUBLE, 0, PETSC_COMM_WORLD));
    PetscCall(VecDestroy(&seq));
    PetscFunctionReturn(0);
}

/* Newton from (t0, u0) to t1 along the predictor v (NULL: none) into u1, halving the
 * step up to `depth` times; tmp: a work vector.  *ok = 0: failed. */
static PetscErrorCode reach(cell *c, double t0, Vec u0, Vec v, double t1, Vec u1, Vec tmp, int depth, int *ok)
{
    const char *why;
    PetscFunctionBeginUser;
    PetscCall(tissue_newton(c, t1, u0, v, t1 - t0, u1, ok, &why));
    if (*ok || depth == 0)
        PetscFunctionReturn(0);
    const double tm = 0.5 * (t0 + t1);
    PetscCall(reach(c, t0, u0, v, tm, tmp, u1, depth - 1, ok)); /* u1 is free scratch here */
    if (!*ok)
        PetscFunctionReturn(0);
    Vec mid;
    PetscCall(VecDuplicate(tmp, &mid));
    PetscCall(VecCopy(tmp, mid));
    PetscCall(reach(c, tm, mid, v, t1, u1, tmp, depth - 1, ok));
    PetscCall(VecDestroy(&mid));
    PetscFunctionReturn(0);
}

/* the displacement at parameter point (xi, y, z) of the natural-ordered coefficients a:
 * its d components (y unused in plane strain) */
static void displacement(const cell *c, const PetscScalar *a, double xi, double y, double z, double u[3])
{
    double Nx[FOL_SPLINE_MAX_P + 1], Ny[FOL_SPLINE_MAX_P + 1] = {1.0}, Nz[FOL_SPLINE_MAX_P + 1];
    const int d = c->d, ex = fol_spline_find_el(&c->sx, xi), ez = fol_spline_find_el(&c->sz, z), M = c->sx.n_basis;
    const int My = d == 3 ? c->sy.n_basis : 1, ey = d == 3 ? fol_spline_find_el(&c->sy, y) : 0, py = d == 3 ? c->p : 0;
    fol_spline_eval(&c->sx, ex, xi, Nx, NULL);
    fol_spline_eval(&c->sz, ez, z, Nz, NULL);
    if (d == 3)
        fol_spline_eval(&c->sy, ey, y, Ny, NULL);
    u[0] = u[1] = u[2] = 0.0;
    for (int k = 0; k <= c->p; k++)
        for (int b = 0; b <= py; b++) {
            const PetscInt iy = d == 3 ? (c->sy.first[ey] + b) % My : 0;
            for (int i = 0; i <= c->p; i++) {
                const PetscInt n = ((PetscInt)(c->sz.first[ez] + k) * My + iy) * M + (c->sx.first[ex] + i) % M;
                const double w = Nx[i] * Ny[b] * Nz[k]; /* Ny = 1 in plane strain: the same bits */
                for (int q = 0; q < d; q++)
                    u[q] += w * a[d * n + q];
            }
        }
}

/* the sample at parameters (xi, y, z) with displacement u: reference Xp and deformed xp,
 * d components (plane strain: (X1, X3); 3-D: (X1, X2, X3), X2 the cylinder's axis) */
static void place_sample(const cell *c, double xi, double y, double z, const double u[3], double *Xp, double *xp)
{
    double Q[4];
    if (c->curved && c->d == 2) {
        fol_tissue_curved_map(&c->arc, xi, z, Xp, Q);
        xp[0] = Xp[0] + Q[0] * u[0] + Q[1] * u[1];
        xp[1] = Xp[1] + Q[2] * u[0] + Q[3] * u[1];
    } else if (c->curved) { /* u = (u_theta, u_axis, u_r) */
        double Xc[2];
        fol_tissue_curved_map(&c->arc, xi, z, Xc, Q);
        Xp[0] = Xc[0], Xp[1] = y, Xp[2] = Xc[1];
        xp[0] = Xp[0] + Q[0] * u[0] + Q[1] * u[2];
        xp[1] = Xp[1] + u[1];
        xp[2] = Xp[2] + Q[2] * u[0] + Q[3] * u[2];
    } else if (c->d == 2) {
        Xp[0] = xi;
        Xp[1] = z;
        xp[0] = c->Fbar[0] * xi + c->Fbar[1] * z + u[0];
        xp[1] = c->Fbar[2] * xi + c->Fbar[3] * z + u[1];
    } else {
        Xp[0] = xi, Xp[1] = y, Xp[2] = z;
        for (int r = 0; r < 3; r++)
            xp[r] = c->Fbar[3 * r] * xi + c->Fbar[3 * r + 1] * y + c->Fbar[3 * r + 2] * z + u[r];
    }
}

/* reference and deformed sample positions (2 per element each way, ends included; the
 * periodic ends take the coefficients at 0) */
static void samples(const cell *c, const PetscScalar *a, int s1, int s2, int s3, double *X, double *x)
{
    const int d = c->d;
    for (int k = 0; k < s3; k++) {
        const int ez = k / 2 < c->sz.n_el ? k / 2 : c->sz.n_el - 1;
        const double lo = fol_spline_el_lo(&c->sz, ez), hi = fol_spline_el_hi(&c->sz, ez);
        const double z = k == s3 - 1 ? fol_spline_el_hi(&c->sz, c->sz.n_el - 1) : lo + 0.5 * (k % 2) * (hi - lo);
        for (int j = 0; j < s2; j++) {
            const double y = d == 3 ? c->Ly * j / (s2 - 1) : 0.0;
            for (int i = 0; i < s1; i++) {
                const double xi = c->Lx * i / (s1 - 1);
                const size_t at = ((size_t)(k * s2 + j) * s1 + i) * d;
                double u[3];
                displacement(c, a, i == s1 - 1 ? 0.0 : xi, j == s2 - 1 ? 0.0 : y, z, u);
                place_sample(c, xi, y, z, u, &X[at], &x[at]);
            }
        }
    }
}

/* the frame of state u on rank 0, through fn; *rc its return (every rank) */
static PetscErrorCode emit(cell *c, Vec u, const fol_tissue_post_step *st, fol_tissue_frame_fn fn, void *ctx, int *rc,
                           fol_error *err)
{
    Vec seq;
    PetscMPIInt rank;
    PetscFunctionBeginUser;
    *rc = 0;
    if (!fn)
        PetscFunctionReturn(0);
    PetscCall(tissue_gather(c, u, &seq));
    PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
    if (rank == 0) {
        const PetscScalar *a;
        const int three = c->d == 3;
        fol_tissue_frame fr = {.d = c->d, .n1 = c->sx.n_basis, .n2 = three ? c->sy.n_basis : 1, .n3 = c->sz.n_basis,
                               .s1 = 2 * c->sx.n_el + 1, .s2 = three ? 2 * c->sy.n_el + 1 : 1, .s3 = 2 * c->sz.n_el + 1};
        const size_t n = (size_t)fr.s1 * fr.s2 * fr.s3 * fr.d;
        double *X = malloc(n * sizeof *X), *x = malloc(n * sizeof *x);
        PetscCall(VecGetArrayRead(seq, &a));
        if (X && x) {
            samples(c, a, fr.s1, fr.s2, fr.s3, X, x);
            fr.coef = a;
            fr.X = X;
            fr.x = x;
            *rc = fn(ctx, st, &fr, err);
        } else {
            *rc = fol_error_set(err, FOL_ENOMEM, "tissue: out of memory for a frame");
        }
        PetscCall(VecRestoreArrayRead(seq, &a));
        free(X);
        free(x);
    }
    PetscCallMPI(MPI_Bcast(rc, 1, MPI_INT, 0, PETSC_COMM_WORLD));
    PetscCall(VecDestroy(&seq));
    PetscFunctionReturn(0);
}

typedef struct path {
    double tc, from, to, amp;
    int n;
    fol_tissue_post_step *steps;
    fol_tissue_frame_fn fn;
    void *ctx;
    int fail_step, cb_rc; /* the step that failed (-1: none); the callback's code */
    double fail_t;
} path;

/* The fundamental state at the first load (Newton back from the stable end of the
 * bracket, no force), the imperfection force f = amp K(u_f) mode there, the first
 * imperfect state from u_f + amp mode into u. */
static PetscErrorCode start(cell *c, search *s, path *pa, Vec u, Vec tmp, int *ok)
{
    double a;
    PetscInt nneg;
    const double t0 = pa->from * pa->tc;
    PetscFunctionBeginUser;
    PetscCall(amplitude(c, s->u, &a)); /* s->u: the mode at the unstable end */
    *ok = a > 0;
    if (!*ok)
        PetscFunctionReturn(0);
    PetscCall(VecScale(s->u, 1.0 / a));
    /* the fundamental state from the path's start t = 0 (its state there: the held
     * eps_yy of an eta path), not back from the bracket: the search's last secant spans
     * 1e-4 of the load next to the onset, where the soft mode amplifies round-off, and
     * Newton from it stalls */
    PetscCall(VecZeroEntries(tmp));
    PetscCall(reach(c, 0.0, tmp, NULL, 0.0, s->u_lo, s->u_hi, 0, ok));
    if (*ok)
        PetscCall(reach(c, 0.0, s->u_lo, NULL, t0, s->u_hi, tmp, 4, ok));
    if (!*ok)
        PetscFunctionReturn(0);
    PetscCall(VecWAXPY(s->v, -1.0, s->u_lo, s->u_hi)); /* the first predictor: the secant from t = 0 */
    PetscCall(VecScale(s->v, 1.0 / t0));
    PetscCall(tissue_inertia(c, s->u_hi, &nneg)); /* K(u_f), and Newton's preconditioner */
    PetscCall(VecDuplicate(u, &c->f_imp));
    PetscCall(MatMult(c->K, s->u, c->f_imp));
    PetscCall(VecScale(c->f_imp, pa->amp));
    PetscCall(VecWAXPY(tmp, pa->amp, s->u, s->u_hi));
    PetscCall(reach(c, t0, tmp, NULL, t0, u, s->u_lo, 0, ok));
    PetscFunctionReturn(0);
}

/* One step of the imperfect branch from (t0, u) to t1, u and the secant v updated, *amp
 * the amplitude: Newton from the secant predictor.  A state whose amplitude fell (Newton
 * jumped back onto the fundamental branch, an equilibrium too: measured on the cylinder
 * at R = 30 h from t_c to 1.05 t_c) or a failed solve is retried as two half steps, up
 * to `depth` times; the supercritical imperfect branch's amplitude grows with the load. */
static PetscErrorCode branch_step(cell *c, double t0, double t1, Vec u, Vec v, double *amp, int depth, int *ok)
{
    Vec x, tmp;
    double a = 0.0;
    PetscFunctionBeginUser;
    PetscCall(VecDuplicate(u, &x));
    PetscCall(VecDuplicate(u, &tmp));
    PetscCall(reach(c, t0, u, v, t1, x, tmp, 0, ok));
    if (*ok) {
        PetscCall(amplitude(c, x, &a));
        *ok = a >= *amp * (1.0 - 1e-3);
    }
    if (*ok) {
        PetscCall(VecWAXPY(v, -1.0, u, x));
        PetscCall(VecScale(v, 1.0 / (t1 - t0)));
        PetscCall(VecCopy(x, u));
        *amp = a;
    } else if (depth > 0) {
        const double tm = 0.5 * (t0 + t1);
        PetscCall(branch_step(c, t0, tm, u, v, amp, depth - 1, ok));
        if (*ok)
            PetscCall(branch_step(c, tm, t1, u, v, amp, depth - 1, ok));
    }
    PetscCall(VecDestroy(&x));
    PetscCall(VecDestroy(&tmp));
    PetscFunctionReturn(0);
}

/* the continuation: start, then each load from the last two states' secant */
static PetscErrorCode continuation(cell *c, search *s, path *pa, fol_error *err)
{
    Vec u, v, tmp;
    int ok = 1;
    PetscFunctionBeginUser;
    PetscCall(VecDuplicate(s->u, &u));
    PetscCall(VecDuplicate(u, &v));
    PetscCall(VecDuplicate(u, &tmp));
    pa->fail_step = -1;
    /* full Newton steps: near the onset the backtracking line search on |r| cut the
     * steps to 1e-2 .. 1e-3 and stalled at |r| ~ 1e-2 (the nearly incompressible bulk
     * term makes |r| a poor merit function); a failing step is halved instead */
    SNESLineSearch ls;
    PetscCall(SNESGetLineSearch(c->snes, &ls));
    PetscCall(SNESLineSearchSetType(ls, SNESLINESEARCHBASIC));
    long its0 = c->newton_its;
    PetscCall(start(c, s, pa, u, tmp, &ok));
    PetscCall(VecCopy(s->v, v)); /* the first predictor: the fundamental branch's (start) */
    if (!ok) {
        pa->fail_step = 0;
        pa->fail_t = pa->from * pa->tc;
    }
    double t_prev = 0.0;
    for (int k = 0; k < pa->n && ok && !pa->cb_rc; k++) {
        const double t = pa->tc * (pa->from + (pa->to - pa->from) * k / (pa->n - 1));
        fol_tissue_post_step *st = &pa->steps[k];
        if (k > 0) {
            double a = pa->steps[k - 1].amplitude;
            PetscCall(branch_step(c, t_prev, t, u, v, &a, 4, &ok));
            if (!ok) {
                pa->fail_step = k;
                pa->fail_t = t;
                break;
            }
        }
        PetscInt nneg;
        PetscCall(tissue_inertia(c, u, &nneg));
        tissue_set_load(c, t);
        st->t = t;
        st->factor = t / pa->tc;
        memcpy(st->g, c->g, sizeof st->g);
        st->n_neg = (int)nneg;
        st->newton_its = (int)(c->newton_its - its0);
        its0 = c->newton_its;
        PetscCall(amplitude(c, u, &st->amplitude));
        PetscReal fu, ff, uu;
        PetscCall(VecDot(c->f_imp, u, &fu));
        PetscCall(VecNorm(c->f_imp, NORM_2, &ff));
        PetscCall(VecNorm(u, NORM_2, &uu));
        st->alignment = ff > 0 && uu > 0 ? fu / (ff * uu) : 0.0;
        PetscCall(emit(c, u, st, pa->fn, pa->ctx, &pa->cb_rc, err));
        t_prev = t;
    }
    PetscCall(VecDestroy(&u));
    PetscCall(VecDestroy(&v));
    PetscCall(VecDestroy(&tmp));
    PetscFunctionReturn(0);
}

int fol_tissue_postbuckle(const fol_tissue_params *p, double from, double to, int nsteps, double amplitude_h,
                          fol_tissue_result *onset, fol_tissue_post_step *steps, fol_tissue_frame_fn frame, void *ctx,
                          fol_error *err)
{
    return fol_tissue_postbuckle_field(p, from, to, nsteps, amplitude_h, onset, NULL, steps, frame, ctx, err);
}

int fol_tissue_postbuckle_field(const fol_tissue_params *p, double from, double to, int nsteps, double amplitude_h,
                                fol_tissue_result *onset, fol_tissue_field *field, fol_tissue_post_step *steps,
                                fol_tissue_frame_fn frame, void *ctx, fol_error *err)
{
    if (field)
        memset(field, 0, sizeof *field);
    if (!(nsteps >= 2 && from > 0 && to > from && amplitude_h > 0 && steps))
        return fol_error_set(err, FOL_EINPUT,
                             "tissue: post-buckling needs nsteps >= 2 (%d), 0 < from < to (%g, %g), amplitude > 0 (%g)",
                             nsteps, from, to, amplitude_h);
    cell c;
    search s;
    const int threads_saved = fol_lib_threads_begin(p->blas_threads);
    int rc = tissue_open(p, onset, field, &c, &s, err);
    if (!rc) {
        path pa = {.tc = 0.5 * (onset->t_lo + onset->t_hi), .from = from, .to = to, .amp = amplitude_h,
                   .n = nsteps, .steps = steps, .fn = frame, .ctx = ctx};
        memset(steps, 0, (size_t)nsteps * sizeof *steps);
        PetscErrorCode ierr = continuation(&c, &s, &pa, err);
        if (ierr)
            rc = tissue_petsc_fail(err, ierr, "in the post-buckling continuation");
        else if (pa.cb_rc)
            rc = pa.cb_rc;
        else if (pa.fail_step > 0)
            rc = fol_error_set(err, FOL_ENUMERIC,
                               "tissue: post-buckling step %d (t = %.6g = %.4g t_c) did not converge, or fell back "
                               "onto the fundamental branch, after 4 halvings",
                               pa.fail_step, pa.fail_t, pa.fail_t / pa.tc);
        else if (pa.fail_step == 0)
            rc = fol_error_set(err, FOL_ENUMERIC,
                               "tissue: post-buckling start at t = %.6g = %.4g t_c failed (the fundamental state, or "
                               "Newton under the imperfection of amplitude %g h)",
                               pa.fail_t, pa.from, pa.amp);
    }
    tissue_close(&c, &s);
    fol_lib_threads_end(threads_saved);
    if (rc && field)
        fol_tissue_field_free(field);
    return rc;
}
