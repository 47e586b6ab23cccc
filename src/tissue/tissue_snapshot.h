/* Internal: a tissue point between two load steps (doc/tissue.md, "The stage"): what the
 * onset search or the continuation needs to go on where it stopped, gathered on MPI rank 0
 * in natural ordering (X1 fastest), and the hooks through which the stage saves a point
 * in progress into its checkpoint and stops it on a signal.  No PETSc types: the stage
 * and the codec (src/tissue/tissue_record.c) use it too. */
#ifndef FOLIA_SRC_TISSUE_SNAPSHOT_H
#define FOLIA_SRC_TISSUE_SNAPSHOT_H

#include "folia/tissue.h"

enum { TISSUE_SNAP_ONSET = 0, TISSUE_SNAP_POST = 1 };
#define TISSUE_SNAP_VECS 4

typedef struct tissue_snapshot {
    int phase;        /* TISSUE_SNAP_ONSET: the bracket search; TISSUE_SNAP_POST: the continuation */
    int next;         /* onset: the next entry of the load-step list (bisecting once t_hi >= 0);
                       * post: the next continuation step (steps 0 .. next - 1 are done) */
    int factor_hi;    /* onset: the last LDL^T factor (Newton's lagged preconditioner) is of the
                       * state at t_hi, else of that at t_lo */
    int nneg_hi;      /* onset: negative eigenvalues at t_hi */
    int steps;        /* onset: converged load steps so far */
    long newton_its;  /* onset: Newton iterations so far */
    double t_lo, t_hi; /* onset: the bracket so far (t_hi < 0: no unstable state yet) */
    double seconds;   /* the point's wall time up to here (the continuation's: since its start) */
    double amp[6];    /* post, amplitude control (src/tissue/tissue_post.c amp_ctl): w.u_f, dt/dxi, the last
                       * two steps' amplitudes xi and loads t */
    int amp_n;        /* post, amplitude control: its steps so far (0: load control) */
    fol_tissue_result res; /* onset: the history so far; post: the finished onset (the cell's frame) */
    long n;           /* length of each vector: the cell's dofs */
    double *vec[TISSUE_SNAP_VECS]; /* onset: u_lo, the secant v, u_hi, the work vector u; post: u, the
                                    * secant (du/dt, or du/dxi under amplitude control), the imperfection
                                    * force, the mode */
} tissue_snapshot;

typedef struct tissue_hooks {
    /* after each converged load step, on every rank: 0 go on, 1 save the point, 2 save it and
     * stop (the largest over the ranks counts) */
    int (*poll)(void *ctx);
    /* rank 0: keep snap (valid during the call; in the continuation the steps table and the
     * frames of steps 0 .. next - 1 are the caller's already) */
    int (*save)(void *ctx, const tissue_snapshot *snap, fol_error *err);
    /* rank 0, before the poll (NULL: none): the step's counters and bracket in snap (its
     * vectors not filled), the point's seconds so far */
    void (*step)(void *ctx, const tissue_snapshot *snap, double seconds);
    void *ctx;
    /* continue from it (NULL: from the start); its vectors are read on rank 0 only */
    const tissue_snapshot *from;
} tissue_hooks;

/* fol_tissue_onset_field with hooks (NULL: none); FOL_EINTERRUPT once a poll asked to
 * stop (the point saved). */
int tissue_onset_hooked(const fol_tissue_params *p, const tissue_hooks *h, fol_tissue_result *out,
                        fol_tissue_field *field, fol_error *err);
/* fol_tissue_postbuckle_field with hooks.  Resumed in the continuation (h->from->phase =
 * TISSUE_SNAP_POST): *onset is the snapshot's, field is left as the caller has it (its
 * control net is the caller's to keep), steps[0 .. next) are the caller's, the frames go
 * on from step next. */
int tissue_postbuckle_hooked(const fol_tissue_params *p, double from, double to, int nsteps, double amplitude,
                             const tissue_hooks *h, fol_tissue_result *onset, fol_tissue_field *field,
                             fol_tissue_post_step *steps, fol_tissue_frame_fn frame, void *ctx, fol_error *err);

/* The vectors freed, *s zeroed. */
void tissue_snapshot_free(tissue_snapshot *s);

#endif
