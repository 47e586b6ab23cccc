/* folia: the MPI world of a run over several processes (`mpirun -np N folia run`).
 *
 * MPI comes up only when asked: fol_run starts it for a run launched by an MPI launcher
 * (fol_run_options.mpi, set by the command from the launcher's environment) or through
 * PETSc for a scene with the tissue stage; a process started any other way never touches
 * MPI.  Calls to MPI are made from the thread that started it only (MPI_THREAD_FUNNELED);
 * the OpenMP threads of a rank compute.  A build without MPI (meson -Dmpi=disabled) has
 * these functions too: one rank, and fol_mpi_start says what is missing. */
#ifndef FOLIA_MPI_H
#define FOLIA_MPI_H

#include "folia/api.h"
#include "folia/error.h"

/* 1 if this folia was built with MPI. */
FOL_API int fol_mpi_available(void);
/* Start MPI (MPI_Init_thread, MPI_THREAD_FUNNELED) unless it is up already (by PETSc, or
 * the caller); an input error in a build without MPI. */
FOL_API int fol_mpi_start(fol_error *err);
/* Rank and size of MPI_COMM_WORLD; 0 and 1 when MPI is not up. */
FOL_API int fol_mpi_rank(void);
FOL_API int fol_mpi_size(void);
/* MPI_Finalize if fol_mpi_start started MPI and it is still up (after fol_tissue_finalize,
 * which ends a PETSc that started MPI itself).  Once per process: MPI cannot restart. */
FOL_API void fol_mpi_finalize(void);

#endif
