/* Internal: the tissue stage's points and what is known of them, their /tissue group in the
 * result (and /checkpoint/tissue in a checkpoint), the XDMF sidecars OUT.tissue.xmf of their
 * control nets and OUT.post.xmf of their post-buckling frames. */
#ifndef FOLIA_SRC_TISSUE_RESULTS_H
#define FOLIA_SRC_TISSUE_RESULTS_H

#include <stddef.h>

#include "folia/io.h"
#include "folia/params.h"
#include "folia/tissue.h"

#include "params/tissue_points.h"
#include "tissue/tissue_snapshot.h"

/* A point's post-buckling (post_steps > 0): the steps and their frames on the sample
 * grid (s1 x s2 x s3 points, X1 fastest, s2 = 1 in plane strain; 3 components (X1, X2,
 * X3) like the control net, X2 = 0 in plane strain). */
typedef struct tissue_post {
    int n;                        /* steps (0: none) */
    fol_tissue_post_step *steps;  /* n */
    int s1, s2, s3;
    double *X;                    /* s1 s3 x 3: the reference positions */
    double *x;                    /* n x s1 s3 x 3: the deformed positions per step */
} tissue_post;

/* The stage's points and what is known of them (finished in this run or a checkpoint's). */
typedef struct tissue_results {
    int n;
    fol_tissue_stage_point *pt;
    fol_tissue_result *res;
    fol_tissue_field *field;
    tissue_post *post;            /* n; post[i].n = 0 without post-buckling */
    unsigned char *done;
    /* the point in progress: the checkpoint's to continue (resume_point >= 0), and while a
     * save hook writes the checkpoint the snapshot it keeps (cur_snap, of point cur) */
    int resume_point;
    tissue_snapshot resume;
    fol_tissue_post_step *resume_steps; /* its continuation's steps so far (resume.next) */
    int cur;
    const tissue_snapshot *cur_snap;
} tissue_results;

struct run_ctx;
/* The points finished in the checkpoint x->o->resume, and the point it left in progress;
 * *from_ckpt the count of finished ones. */
int fol_tissue_results_read_checkpoint(struct run_ctx *x, int *from_ckpt, fol_error *err);
/* The finished points under root: "/tissue" (a result) or "/checkpoint/tissue" (also
 * their records, so that a resumed run writes the same file). */
int fol_results_write_tissue(fol_h5 *h, const struct run_ctx *x, const char *root, fol_error *err);
/* OUT.tissue.xmf: each point's control net at the unstable end with its mode; written
 * (len bytes) receives the path, or "" without tissue points. */
int fol_tissue_write_xdmf(const struct run_ctx *x, const char *output, char *written, size_t len, fol_error *err);
/* OUT.post.xmf: per point with post-buckling a temporal collection of its frames (the
 * sample grid's quadrilaterals, one time step per load step); "" without any. */
int fol_tissue_write_post_xdmf(const struct run_ctx *x, const char *output, char *written, size_t len, fol_error *err);
void fol_tissue_results_free(tissue_results *t);

#endif
