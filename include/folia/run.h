/* folia: a run of a scene — the stages it names, in order, into one HDF5 result file.
 *
 * The result layout is documented in doc/results.md. */
#ifndef FOLIA_RUN_H
#define FOLIA_RUN_H

#include <signal.h>
#include <stdio.h>

#include "folia/api.h"
#include "folia/error.h"
#include "folia/scene.h"

typedef struct fol_run_options {
    const char *output;                 /* result file (.h5) */
    int kernel;                         /* force kernel (FOL_KERNEL_*, folia/kernel.h; 0: the best) */
    FILE *progress;                     /* progress and warnings stream (NULL: quiet) */
    const char *resume;                 /* checkpoint to resume a run from, or NULL */
    /* 0: a fresh run (resume NULL) refuses to start while OUTPUT.ckpt exists (an earlier
     * run's work); 1: it starts over, its first checkpoint replacing that one */
    int overwrite_checkpoint;
    const volatile sig_atomic_t *stop;  /* set by a signal handler: checkpoint, then stop */
    const char *command_line;           /* recorded as provenance */
    const char *name;                   /* the program, e.g. "folia run": starts each warning
                                         * on the progress stream (NULL: none) */
    /* 1: this process is one of several ranks started by an MPI launcher (mpirun, srun;
     * the command sees it in the launcher's environment, the library reads none): MPI comes
     * up (folia/mpi.h) and the clones of the cells stage are spread over the ranks.  0: one
     * process, MPI untouched (unless the tissue stage brings PETSc up). */
    int mpi;
} fol_run_options;

typedef struct fol_run_summary {
    double seconds;        /* wall time of the run */
    int warnings;          /* relaxations that hit their cap, and other warnings */
    int clones_run;        /* clones simulated (0 for a scene without the cells stage) */
    char xdmf[4200];       /* XDMF sidecar written ("" if none) */
    char tissue_xdmf[4200];/* the tissue stage's XDMF sidecar ("" if none) */
    char post_xdmf[4200];  /* its post-buckling frames' sidecar OUT.post.xmf ("" if none) */
    int tissue_points_run; /* tissue onset points computed (not from a checkpoint) */
    char checkpoint[4200]; /* last checkpoint written ("" if none) */
} fol_run_summary;

/* Run every stage the scene names, on the calling thread's OpenMP team size
 * (omp_get_max_threads(); the caller sets it, e.g. `folia run --threads`: the library
 * changes no OpenMP setting).  Results do not depend on it.  Under `mpirun -np N` (with
 * o->mpi, or a scene with the tissue stage, which brings PETSc up first: fol_tissue_init)
 * every rank calls fol_run with the same scene: the clones of every kappa and the tissue
 * solves are spread over the ranks, and rank 0 alone writes and reports (o->progress is
 * ignored on the others); the result is the one process's, bit for bit (the tissue
 * stage's eigenvalues and fields to the solver tolerance).  The caller ends MPI with
 * fol_tissue_finalize and fol_mpi_finalize.  On failure no result file
 * is left behind (the checkpoint of a run with the cells or tissue stage is kept, so
 * --resume can continue it). */
FOL_API int fol_run(const fol_scene *sc, const fol_run_options *o, fol_run_summary *sum, fol_error *err);

/* If path is a checkpoint, print what it holds to f: finished clones per kappa, whether
 * a clone is in progress, and the command that continues it (for `folia info`); json:
 * as a `, "checkpoint": {...}` member for the object of fol_h5_summary. */
FOL_API void fol_run_describe_checkpoint(const char *path, FILE *f, int json);
/* The scene stored in checkpoint ckpt, with n_sets overrides SECTION.KEY=VALUE (for
 * `folia run --resume` without SCENE). */
FOL_API int fol_run_checkpoint_scene(fol_scene *sc, const char *ckpt, const char *const *sets, int n_sets,
                                     fol_error *err);
/* The clones' quality flags per kappa and what the fit left out (for `folia info`);
 * prints nothing for a file without the cells stage.  json: a ", \"quality\": [...]" member. */
FOL_API void fol_run_describe_quality(const char *path, FILE *f, int json);

/* The tissue stage's onset points of a result file, a short table (for `folia info`);
 * nothing for a file without them.  json: a ", \"tissue\": [...]" member. */
FOL_API void fol_run_describe_tissue(const char *path, FILE *f, int json);
/* For `folia info` (json: members ", \"name\": ..." of its object; nothing for what the
 * file lacks): the scene as run (the parameters not at their default, from the /scene
 * attributes, the same for a fresh and a resumed run; json: "scene", the resolved text, and
 * "scene_changed"); per kappa value the clones, the mean final F with its standard error,
 * det F, the strain ratios, the onset and the plane fractions (json: "results"); the
 * warnings with the kappa, clone and step each came from (json: "warnings"). */
FOL_API void fol_run_describe_scene(const char *path, FILE *f, int json);
FOL_API void fol_run_describe_results(const char *path, FILE *f, int json);
FOL_API void fol_run_describe_warnings(const char *path, FILE *f, int json);

/* Estimated peak memory of a scene's run, in bytes (for the up-front resource check). */
FOL_API double fol_run_memory_estimate(const fol_params *p, int threads);

#endif
