/* mpi: the MPI world of a run (folia/mpi.h). */
#include "folia/mpi.h"

#include "folia_config.h"

#if FOL_HAVE_MPI
#include <mpi.h>
#include <time.h>

static int started; /* by fol_mpi_start, so fol_mpi_finalize ends it */

int fol_mpi_available(void) { return 1; }

static int up(void)
{
    int init = 0, fin = 0;
    MPI_Initialized(&init);
    MPI_Finalized(&fin);
    return init && !fin;
}

int fol_mpi_start(fol_error *err)
{
    if (up())
        return FOL_OK;
    int provided = 0;
    if (MPI_Init_thread(NULL, NULL, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
        return fol_error_set(err, FOL_EIO, "MPI_Init_thread failed");
    started = 1;
    if (provided < MPI_THREAD_FUNNELED)
        return fol_error_set(err, FOL_EIO, "this MPI gives thread level %d; folia's OpenMP threads need "
                             "MPI_THREAD_FUNNELED (%d)", provided, MPI_THREAD_FUNNELED);
    return FOL_OK;
}

int fol_mpi_rank(void)
{
    int r = 0;
    if (up())
        MPI_Comm_rank(MPI_COMM_WORLD, &r);
    return r;
}

int fol_mpi_size(void)
{
    int s = 1;
    if (up())
        MPI_Comm_size(MPI_COMM_WORLD, &s);
    return s;
}

void fol_mpi_finalize(void)
{
    if (started && up()) {
        /* The ranks done first wait here for rank 0 (which fits and writes the result
         * meanwhile) asleep: in MPI_Finalize OpenMPI would spin and take its core. */
        MPI_Request req;
        MPI_Ibarrier(MPI_COMM_WORLD, &req);
        for (int done = 0; !done;) {
            MPI_Test(&req, &done, MPI_STATUS_IGNORE);
            if (!done)
                nanosleep(&(struct timespec){0, 1000000}, NULL);
        }
        MPI_Finalize();
    }
    started = 0;
}

#else /* a build without MPI: one rank */

int fol_mpi_available(void) { return 0; }

int fol_mpi_start(fol_error *err)
{
    return fol_error_set(err, FOL_EINPUT, "this folia was built without MPI (meson -Dmpi=disabled, or no "
                         "libopenmpi-dev); under mpirun every rank would run the whole scene. Run it without "
                         "mpirun, or rebuild with MPI (scripts/install-deps.sh, meson setup -Dmpi=enabled)");
}

int fol_mpi_rank(void) { return 0; }
int fol_mpi_size(void) { return 1; }
void fol_mpi_finalize(void) {}

#endif
