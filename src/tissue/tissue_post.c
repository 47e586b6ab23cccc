/* folia: post-buckling of the tissue cell, flat or curved, plane strain or 3-D (Fig 9d; see
 * include/folia/tissue.h).  After the onset search (src/tissue/tissue_onset.c), load
 * control from below to above the onset with an imperfection force in the shape of the
 * critical mode: without one, Newton from a perturbed fundamental state falls back onto the
 * fundamental branch, which stays an equilibrium past the onset (the prototype of issue
 * 19 measured that with a 1e-4 h perturbation); the force makes the path unique and
 * smooth (an imperfect pitchfork) and fixes the wave's phase along the periodic cell. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <omp.h>

#include "core/par.h"
#include "tissue/tissue_cell.h"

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
    int n, k0;            /* steps; the first this call computes (> 0: resumed) */
    int control;          /* enum fol_tissue_post_control */
    const fol_tissue_result *onset; /* the onset, for the snapshots */
    fol_tissue_post_step *steps;
    fol_tissue_frame_fn fn;
    void *ctx;
    int fail_step, cb_rc; /* the step that failed (-1: none); the callback's code */
    int stop_step;        /* steps done when a poll asked to stop */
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

/* ---- amplitude control (tissue.post_control = amplitude) ------------------------------
 * Each step prescribes xi = w.(u - u_f), w = v / (v.v) with v the mode at unit top
 * amplitude and u_f the fundamental state at the first load (so xi is the wave's
 * amplitude in h to first order), and solves for (u, t) together.  Why amplitude and not
 * pseudo-arc-length: along a pitchfork's buckled branch the mode's amplitude is the
 * branch's own parameter (monotone on super- and subcritical branches), the bordered
 * system stays regular at load limit points, xi = 0 is the fundamental branch, so a
 * step cannot fall back onto it; arc length needs a scaling of t against u and a
 * direction rule, and would gain only at amplitude turning points, which wrinkles do
 * not have. */
typedef struct amp_ctl {
    Vec w, r, rt, dur, dut, sv; /* w; residual; dr/dt; the two solves; du/dxi (the secant) */
    double wf, st;              /* w.u_f; dt/dxi (the secant) */
    double xi[2], t[2];         /* the last two steps' (xi, t), [1] the latest */
    int n;                      /* steps taken (the start included) */
} amp_ctl;

/* the residual r(u; t) - f_imp into R; *bad: an element turned inside out */
static PetscErrorCode residual(cell *c, Vec u, double t, Vec R, int *bad)
{
    PetscFunctionBeginUser;
    tissue_set_load(c, t);
    PetscCall(tissue_form(c, u, R, NULL));
    PetscCall(VecAXPY(R, -1.0, c->f_imp));
    *bad = c->domain_error;
    PetscFunctionReturn(0);
}

/* dr/dt at (u, t) by central differences into A->rt (the load is left at t).  Only
 * Newton's rate depends on its error: the converged state solves r = f_imp and xi. */
static PetscErrorCode load_derivative(cell *c, amp_ctl *A, Vec u, double t)
{
    const double h = 1e-6 * fmax(fabs(t), 1e-2);
    int bad;
    PetscFunctionBeginUser;
    PetscCall(residual(c, u, t + h, A->rt, &bad));
    PetscCall(residual(c, u, t - h, A->dut, &bad));
    PetscCall(VecAXPY(A->rt, -1.0, A->dut));
    PetscCall(VecScale(A->rt, 0.5 / h));
    tissue_set_load(c, t);
    PetscFunctionReturn(0);
}

/* Newton on the bordered system [K r_t; w^T 0] (du, dt) = -(R, w.(u - u_f) - xi) at
 * (u, *t): per iteration one LDL^T of K (the inertia's KSP, MUMPS), K du_r = R and
 * K du_t = r_t, du = -du_r - dt du_t with dt from the constraint.  Tolerances as the
 * load-controlled SNES's. */
static PetscErrorCode bordered_newton(cell *c, amp_ctl *A, double xi, Vec u, double *t, int *ok)
{
    const double lam_f = 2.0 * c->par->mu_ratio * c->par->nu / (1.0 - 2.0 * c->par->nu);
    PetscReal r0 = 0.0;
    PetscFunctionBeginUser;
    *ok = 0;
    for (int it = 0; it <= 30; it++) {
        PetscReal rn, wu, wr, wt;
        int bad;
        PetscCall(residual(c, u, *t, A->r, &bad));
        if (bad)
            break;
        PetscCall(VecNorm(A->r, NORM_2, &rn));
        PetscCall(VecDot(A->w, u, &wu));
        const double g = wu - A->wf - xi;
        r0 = it ? r0 : rn;
        if (!isfinite(rn))
            break;
        if ((rn <= 1e-10 * lam_f || rn <= 1e-10 * r0) && fabs(g) <= 1e-12 * fmax(1.0, fabs(xi))) {
            *ok = 1;
            break;
        }
        if (it == 30)
            break;
        PetscInt nneg;
        PetscCall(load_derivative(c, A, u, *t));
        PetscCall(tissue_inertia(c, u, &nneg)); /* K(u, t) and its factor */
        PetscCall(KSPSolve(c->kin, A->r, A->dur));
        PetscCall(KSPSolve(c->kin, A->rt, A->dut));
        PetscCall(VecDot(A->w, A->dur, &wr));
        PetscCall(VecDot(A->w, A->dut, &wt));
        if (!(fabs(wt) > 0))
            break;
        const double dt = (g - wr) / wt; /* w.(-du_r - dt du_t) = -g */
        PetscCall(VecAXPBYPCZ(u, -1.0, -dt, 1.0, A->dur, A->dut));
        *t += dt;
        c->newton_its++;
    }
    PetscFunctionReturn(0);
}

/* From (xi[1], u, t[1]) to xi1 by Newton from the secant predictor, A's secant and
 * history updated; a failed solve is retried as two half steps, up to `depth` times. */
static PetscErrorCode amp_step(cell *c, amp_ctl *A, double xi1, Vec u, int depth, int *ok)
{
    Vec x;
    const double xi0 = A->xi[1], t0 = A->t[1], d = xi1 - xi0;
    double t = t0 + d * A->st;
    PetscFunctionBeginUser;
    PetscCall(VecDuplicate(u, &x));
    PetscCall(VecWAXPY(x, d, A->sv, u));
    PetscCall(bordered_newton(c, A, xi1, x, &t, ok));
    if (*ok) {
        PetscCall(VecWAXPY(A->sv, -1.0, u, x));
        PetscCall(VecScale(A->sv, 1.0 / d));
        A->st = (t - t0) / d;
        PetscCall(VecCopy(x, u));
        A->xi[0] = xi0, A->t[0] = t0;
        A->xi[1] = xi1, A->t[1] = t;
    } else if (depth > 0) {
        PetscCall(amp_step(c, A, xi0 + 0.5 * d, u, depth - 1, ok));
        if (*ok)
            PetscCall(amp_step(c, A, xi1, u, depth - 1, ok));
    }
    PetscCall(VecDestroy(&x));
    PetscFunctionReturn(0);
}

/* The amplitude at the last load t_end: a pitchfork A^2 = 1.5 h^2 (t / t_c - 1) (measured:
 * 1.3 on the flat cell, 1.9 on the cylinders) until there are two steps beyond the start,
 * then A^2 extrapolated linearly in the load through the last two (the pitchfork's law
 * past the onset; below it that underestimates, so not below the first guess there).
 * -1: none (the load falls, past a limit point; or the amplitude is beyond the guess). */
static double end_amplitude(const amp_ctl *A, const path *pa)
{
    const double t_end = pa->to * pa->tc, guess = sqrt(1.5 * fmax(pa->to - 1.0, 0.0));
    if (A->n < 3)
        return guess > A->xi[1] ? guess : -1.0;
    if (!(A->t[1] > A->t[0]))
        return -1.0;
    const double a0 = A->xi[0] * A->xi[0], a1 = A->xi[1] * A->xi[1];
    const double e = sqrt(fmax(a1 + (a1 - a0) * (t_end - A->t[1]) / (A->t[1] - A->t[0]), 0.0));
    return A->t[1] < pa->tc ? fmax(e, guess) : e;
}

/* Step k of n by amplitude: targets spaced evenly from the latest xi to the end
 * estimate (re-estimated every step; the previous increment while the load falls), and
 * the last step a secant on xi onto t = to t_c when the load rises there. *t: its load. */
static PetscErrorCode amplitude_step(cell *c, amp_ctl *A, const path *pa, int k, Vec u, double *t, int *ok)
{
    const double t_end = pa->to * pa->tc, inc = A->n > 1 ? A->xi[1] - A->xi[0] : 0.0;
    PetscFunctionBeginUser;
    const double xe = end_amplitude(A, pa);
    double xi = xe > A->xi[1] ? A->xi[1] + (xe - A->xi[1]) / (pa->n - k) : A->xi[1] + inc;
    if (!(xi > A->xi[1]))
        xi = A->xi[1] + fmax(inc, pa->amp);
    PetscCall(amp_step(c, A, xi, u, 4, ok));
    for (int j = 0; *ok && k == pa->n - 1 && j < 8 && A->t[1] != A->t[0]; j++) {
        const double slope = (A->xi[1] - A->xi[0]) / (A->t[1] - A->t[0]);
        if (fabs(A->t[1] - t_end) <= 1e-9 * pa->tc || !(slope > 0))
            break; /* there, or the load falls: the amplitude's step stands */
        PetscCall(amp_step(c, A, A->xi[1] + slope * (t_end - A->t[1]), u, 4, ok));
    }
    *t = A->t[1];
    A->n++;
    PetscFunctionReturn(0);
}

/* A's vectors, w from the mode at unit top amplitude */
static PetscErrorCode amp_vectors(amp_ctl *A, Vec mode)
{
    PetscReal vv;
    PetscFunctionBeginUser;
    memset(A, 0, sizeof *A);
    Vec *v[] = {&A->w, &A->r, &A->rt, &A->dur, &A->dut, &A->sv};
    for (int i = 0; i < 6; i++)
        PetscCall(VecDuplicate(mode, v[i]));
    PetscCall(VecDot(mode, mode, &vv));
    PetscCall(VecAXPBY(A->w, 1.0 / vv, 0.0, mode));
    PetscFunctionReturn(0);
}

/* A as the snapshot f left it (s->u: its mode) */
static PetscErrorCode amp_resume(amp_ctl *A, search *s, const tissue_snapshot *f, Vec v)
{
    PetscFunctionBeginUser;
    PetscCall(amp_vectors(A, s->u));
    PetscCall(VecCopy(v, A->sv));
    A->wf = f->amp[0], A->st = f->amp[1];
    A->xi[0] = f->amp[2], A->xi[1] = f->amp[3];
    A->t[0] = f->amp[4], A->t[1] = f->amp[5];
    A->n = f->amp_n;
    PetscFunctionReturn(0);
}

/* A's vectors and its first point: the start state u at t0 (s: the mode s->u at unit
 * top amplitude, the fundamental state s->u_hi at t0) */
static PetscErrorCode amp_open(amp_ctl *A, search *s, Vec u, double t0)
{
    PetscReal wu;
    PetscFunctionBeginUser;
    PetscCall(amp_vectors(A, s->u));
    PetscCall(VecDot(A->w, s->u_hi, &A->wf));
    PetscCall(VecDot(A->w, u, &wu));
    PetscCall(VecCopy(s->u, A->sv)); /* the first predictor: the mode, the load held */
    A->xi[0] = A->xi[1] = wu - A->wf;
    A->t[0] = A->t[1] = t0;
    A->n = 1;
    PetscFunctionReturn(0);
}

static void amp_close(amp_ctl *A)
{
    Vec *v[] = {&A->w, &A->r, &A->rt, &A->dur, &A->dut, &A->sv};
    for (int i = 0; i < 6; i++)
        if (*v[i])
            VecDestroy(v[i]);
}

/* the load of step k (every caller the same expression: a resumed run's loads are bitwise
 * the uninterrupted run's) */
static double step_load(const path *pa, int k)
{
    return pa->tc * (pa->from + (pa->to - pa->from) * k / (pa->n - 1));
}

/* The continuation as it stood after step k0 - 1 (s->hooks->from: u, v, the force, the mode), with
 * the factors the uninterrupted run had (as src/tissue/tissue_onset.c's bracket_resume): the search's
 * first (t = 0, u = 0), then the last step's state's, Newton's lagged preconditioner. */
static PetscErrorCode resume_path(cell *c, search *s, const path *pa, Vec u, Vec v, Vec tmp)
{
    const tissue_snapshot *f = s->hooks->from;
    PetscInt nneg;
    PetscFunctionBeginUser;
    PetscCall(tissue_scatter(c, f->vec[0], u));
    PetscCall(tissue_scatter(c, f->vec[1], v));
    PetscCall(VecDuplicate(u, &c->f_imp));
    PetscCall(tissue_scatter(c, f->vec[2], c->f_imp));
    PetscCall(tissue_scatter(c, f->vec[3], s->u));
    PetscCall(tissue_first_factor(c, tmp));
    tissue_set_load(c, pa->steps[pa->k0 - 1].t);
    PetscCall(tissue_inertia(c, u, &nneg));
    PetscFunctionReturn(0);
}

/* step k's row of the table at the converged state u at load t (its inertia: the next step's factor) */
static PetscErrorCode record(cell *c, path *pa, int k, double t, Vec u, long *its0)
{
    fol_tissue_post_step *st = &pa->steps[k];
    PetscInt nneg;
    PetscFunctionBeginUser;
    PetscCall(tissue_inertia(c, u, &nneg));
    tissue_set_load(c, t);
    st->t = t;
    st->factor = t / pa->tc;
    memcpy(st->g, c->g, sizeof st->g);
    st->n_neg = (int)nneg;
    st->newton_its = (int)(c->newton_its - *its0);
    *its0 = c->newton_its;
    PetscCall(amplitude(c, u, &st->amplitude));
    PetscReal fu, ff, uu;
    PetscCall(VecDot(c->f_imp, u, &fu));
    PetscCall(VecNorm(c->f_imp, NORM_2, &ff));
    PetscCall(VecNorm(u, NORM_2, &uu));
    st->alignment = ff > 0 && uu > 0 ? fu / (ff * uu) : 0.0;
    PetscFunctionReturn(0);
}

/* the continuation: start (or a snapshot), then each load from the last two states' secant */
static PetscErrorCode continuation(cell *c, search *s, path *pa, fol_error *err)
{
    Vec u, v, tmp;
    amp_ctl A = {0};
    const int amplitude = pa->control == FOL_TISSUE_POST_AMPLITUDE;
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
    if (pa->k0 > 0) {
        PetscCall(resume_path(c, s, pa, u, v, tmp));
    } else {
        PetscCall(start(c, s, pa, u, tmp, &ok));
        PetscCall(VecCopy(s->v, v)); /* the first predictor: the fundamental branch's (start) */
    }
    if (!ok) {
        pa->fail_step = 0;
        pa->fail_t = pa->from * pa->tc;
    } else if (amplitude && pa->k0 > 0) {
        PetscCall(amp_resume(&A, s, s->hooks->from, v));
    } else if (amplitude) {
        PetscCall(amp_open(&A, s, u, pa->from * pa->tc));
    }
    for (int k = pa->k0; k < pa->n && ok && !pa->cb_rc && !s->stopped && !s->hook_rc; k++) {
        double t = step_load(pa, k);
        if (k > 0 && amplitude) {
            PetscCall(amplitude_step(c, &A, pa, k, u, &t, &ok));
            if (!ok) {
                pa->fail_step = k;
                pa->fail_t = A.t[1];
                break;
            }
        } else if (k > 0) {
            double a = pa->steps[k - 1].amplitude;
            PetscCall(branch_step(c, step_load(pa, k - 1), t, u, v, &a, 4, &ok));
            if (!ok) {
                pa->fail_step = k;
                pa->fail_t = t;
                break;
            }
        }
        PetscCall(record(c, pa, k, t, u, &its0));
        PetscCall(emit(c, u, &pa->steps[k], pa->fn, pa->ctx, &pa->cb_rc, err));
        if (k + 1 < pa->n && !pa->cb_rc) { /* between two steps: the hooks' snapshot */
            tissue_snapshot snap = {.phase = TISSUE_SNAP_POST, .next = k + 1, .res = *pa->onset,
                                    .amp = {A.wf, A.st, A.xi[0], A.xi[1], A.t[0], A.t[1]}, .amp_n = A.n};
            Vec vec[TISSUE_SNAP_VECS] = {u, amplitude ? A.sv : v, c->f_imp, s->u};
            PetscCall(tissue_checkpoint(c, s, &snap, vec));
            pa->stop_step = k + 1;
        }
    }
    amp_close(&A);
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
    return tissue_postbuckle_hooked(p, from, to, nsteps, amplitude_h, NULL, onset, field, steps, frame, ctx, err);
}

/* The cell and search to continue the snapshot h->from of the continuation: no onset
 * search, *onset the snapshot's */
static int reopen(const fol_tissue_params *p, const tissue_hooks *h, int nsteps, fol_tissue_result *onset, cell *c,
                  search *s, fol_error *err)
{
    fol_tissue_result built;
    memset(s, 0, sizeof *s);
    int rc = tissue_build(p, &built, c, err);
    if (!rc) rc = tissue_snapshot_fits(c, &built, h->from, TISSUE_SNAP_POST, err);
    if (!rc && h->from->next >= nsteps)
        rc = fol_error_set(err, FOL_EINPUT, "tissue: the point's saved state does not fit it: step %d of %d steps",
                           h->from->next, nsteps);
    if (rc)
        return rc;
    *onset = h->from->res;
    *s = (search){.hooks = h, .err = err, .t_start = MPI_Wtime(), .seconds0 = h->from->seconds};
    PetscErrorCode ierr = DMCreateGlobalVector(c->da, &s->u);
    return ierr ? tissue_petsc_fail(err, ierr, "while resuming the continuation") : FOL_OK;
}

/* folia's error for a continuation that stopped early (FOL_OK: it did not) */
static int path_error(const path *pa, const search *s, fol_error *err)
{
    if (pa->cb_rc)
        return pa->cb_rc;
    if (s->hook_rc)
        return s->hook_rc;
    if (pa->fail_step > 0 && pa->control == FOL_TISSUE_POST_AMPLITUDE)
        return fol_error_set(err, FOL_ENUMERIC,
                             "tissue: post-buckling step %d (amplitude control, from t = %.6g = %.4g t_c) did not "
                             "converge after 4 halvings of the amplitude step",
                             pa->fail_step, pa->fail_t, pa->fail_t / pa->tc);
    if (pa->fail_step > 0)
        return fol_error_set(err, FOL_ENUMERIC,
                             "tissue: post-buckling step %d (t = %.6g = %.4g t_c) did not converge, or fell back "
                             "onto the fundamental branch, after 4 halvings",
                             pa->fail_step, pa->fail_t, pa->fail_t / pa->tc);
    if (pa->fail_step == 0)
        return fol_error_set(err, FOL_ENUMERIC,
                             "tissue: post-buckling start at t = %.6g = %.4g t_c failed (the fundamental state, or "
                             "Newton under the imperfection of amplitude %g h)",
                             pa->fail_t, pa->from, pa->amp);
    if (s->stopped)
        return fol_error_set(err, FOL_EINTERRUPT, "tissue: stopped after post-buckling step %d of %d, the point saved",
                             pa->stop_step, pa->n);
    return FOL_OK;
}

int tissue_postbuckle_hooked(const fol_tissue_params *point, double from, double to, int nsteps, double amplitude_h,
                             const tissue_hooks *h, fol_tissue_result *onset, fol_tissue_field *field,
                             fol_tissue_post_step *steps, fol_tissue_frame_fn frame, void *ctx, fol_error *err)
{
    fol_tissue_params mirror;
    const int mirrored = tissue_mirror_params(point, &mirror);
    const fol_tissue_params *p = &mirror; /* the cell's axes (frames too) */
    const int k0 = h && h->from && h->from->phase == TISSUE_SNAP_POST ? h->from->next : 0;
    if (field && !k0)
        memset(field, 0, sizeof *field);
    if (!(nsteps >= 2 && from > 0 && to > from && amplitude_h > 0 && steps))
        return fol_error_set(err, FOL_EINPUT,
                             "tissue: post-buckling needs nsteps >= 2 (%d), 0 < from < to (%g, %g), amplitude > 0 (%g)",
                             nsteps, from, to, amplitude_h);
    cell c;
    search s;
    const int threads_saved = fol_lib_threads_begin(p->blas_threads);
    int rc = k0 ? reopen(p, h, nsteps, onset, &c, &s, err) : tissue_open(p, onset, field, &c, &s, h, err);
    if (!rc) {
        path pa = {.tc = 0.5 * (onset->t_lo + onset->t_hi), .from = from, .to = to, .amp = amplitude_h,
                   .n = nsteps, .k0 = k0, .control = p->post_control, .onset = onset, .steps = steps,
                   .fn = frame, .ctx = ctx};
        memset(steps + k0, 0, (size_t)(nsteps - k0) * sizeof *steps);
        PetscErrorCode ierr = continuation(&c, &s, &pa, err);
        rc = ierr ? tissue_petsc_fail(err, ierr, "in the post-buckling continuation") : path_error(&pa, &s, err);
    }
    tissue_close(&c, &s);
    fol_lib_threads_end(threads_saved);
    if (rc && field && !k0)
        fol_tissue_field_free(field);
    if (!rc) {
        tissue_cell_answered(p, mirrored, onset);
        for (int k = 0; mirrored && k < nsteps; k++) { /* the growth in the point's axes */
            double g = steps[k].g[0];
            steps[k].g[0] = steps[k].g[1];
            steps[k].g[1] = g;
        }
    }
    return rc;
}
