/* Internal: the state of one run, shared by the files of src/run/ that make it up: run.c
 * (the run), stages.c and cells_common.c (the stage drivers), distribute.c (the cells stage
 * over MPI ranks), tissue_stage.c and tissue_results.c (the tissue stage), checkpoint.c
 * (the checkpoint format), results.c (the result schema) and frames.c. */
#ifndef FOLIA_SRC_RUN_STATE_H
#define FOLIA_SRC_RUN_STATE_H

#include <stddef.h>

#include "folia/ensemble.h"
#include "folia/quality.h"
#include "folia/run.h"
#include "folia/sim.h"

#include "run/frames.h"
#include "run/tissue_results.h"

/* Per-kappa results of the cells (and fit) stages. */
typedef struct kappa_result {
    int n_clones;
    size_t *len;              /* history length per clone */
    fol_step_record **hist;   /* history per clone (copies) */
    fol_ensemble_stats stats; /* fit statistics (fit stage only) */
    int have_stats;
    fol_clone_quality *quality; /* per clone, once every clone has run */
    int flagged[FOL_QUALITY_NFLAGS]; /* clones with each flag */
    int n_flagged;            /* clones with any flag */
} kappa_result;

/* The two printf arguments "%s%s" that start a warning with the program's name
 * ("folia run: warning: ..."), or nothing without one (fol_run_options.name). */
#define FOL_RUN_TAG(o) ((o)->name ? (o)->name : ""), ((o)->name ? ": " : "")

typedef struct run_ctx {
    const fol_scene *sc;
    const fol_params *p;
    const fol_run_options *o;
    fol_run_summary *sum;
    int threads;
    int writer;               /* 1: this process writes the files (MPI rank 0, or alone) */
    int rank, ranks;          /* this process's MPI rank and the ranks (0 and 1 without MPI) */
    fol_frame_list frames;
    kappa_result *kr;
    tissue_results tissue;    /* the tissue stage's points */
    char ckpt_path[4200];
    double last_ckpt;         /* wall time of the last checkpoint (or of the start) */
} run_ctx;

#endif
