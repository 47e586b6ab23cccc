/* folia: the tissue cell's solvers and one load step on PETSc and SLEPc: SNES does Newton
 * (GMRES preconditioned by the last inertia factor, or a fresh LDL^T per iteration), a
 * MUMPS LDL^T factor gives the inertia, SLEPc the smallest eigenvalue; the set-up of the
 * cell's DMDA, tangent and solvers. */
#include <math.h>

#include <petscdmda.h>
#include <petscsnes.h>
#include <slepceps.h>

#include "tissue/tissue_cell.h"

/* ---- Newton's residual, tangent and linear solver --------------------------------- */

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

/* ---- set-up ------------------------------------------------------------------------ */

/* the cell's DMDA, tangent, residual, SNES and the inertia's KSP (for tissue_build) */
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

/* ---- one load step: Newton, then the inertia ---------------------------------------- */

/* Newton at load t into x from the predictor from + dt v (v: du/dt along the stable
 * branch, or NULL); *ok = 0 when SNES did not converge (*why set) */
int tissue_build(const fol_tissue_params *p, fol_tissue_result *out, cell *c, fol_error *err)
{
    int rc = tissue_mesh_build(p, out, c, err);
    if (rc)
        return rc;
    PetscErrorCode ierr = petsc_setup(c);
    return ierr ? tissue_petsc_fail(err, ierr, "while setting up the cell") : FOL_OK;
}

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
