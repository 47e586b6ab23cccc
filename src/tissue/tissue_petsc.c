/* folia: the PETSc/SLEPc session of the tissue model (include/folia/tissue.h): brought up
 * and down, which rank prints, and PETSc's errors as folia's (the first message of a
 * failure kept by an error handler of ours, returned, never printed). */
#include <stdio.h>

#include <petscsys.h>
#include <slepcsys.h>

#include "folia/tissue.h"
#include "tissue/tissue_cell.h"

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
