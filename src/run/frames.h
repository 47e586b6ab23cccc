/* Internal: the cell frames a run keeps (positions in um, as written), their HDF5 groups
 * /cells/kappa_K/frames/clone_C_step_S and the XDMF sidecar that points ParaView at them. */
#ifndef FOLIA_SRC_FRAMES_H
#define FOLIA_SRC_FRAMES_H

#include <stddef.h>
#include <stdint.h>

#include "folia/clone.h"
#include "folia/error.h"
#include "folia/io.h"

#include "core/bytes.h"

typedef struct fol_frame {
    int kappa_index, clone_index, step;
    size_t n;
    double *pos, *radius, *g;
    int32_t *label;
    int64_t *id;
    uint8_t *fiducial;
} fol_frame;

typedef struct fol_frame_list {
    fol_frame *v;
    size_t n, cap;
} fol_frame_list;

/* Buffer a frame of clone c (kappa index ki, clone ci) after step `step`. */
int fol_frames_add(fol_frame_list *L, int ki, int ci, int step, const fol_clone *c, fol_error *err);
void fol_frames_free(fol_frame_list *L);
/* Clones finish in any order; frames are written in (kappa, clone, step) order. */
void fol_frames_sort(fol_frame_list *L);

int fol_frames_write(fol_h5 *h, const fol_frame_list *L, fol_error *err);
/* Append the frames listed by the (kappa, clone, step) triples at list_path (a checkpoint's
 * frame list), each checked against the scene's n_kappa and clones. */
int fol_frames_read(fol_frame_list *L, fol_h5 *h, const char *list_path, int n_kappa, int clones,
                    fol_error *err);

/* A frame as bytes (src/core/bytes.h, native order: for another MPI rank of the same build), and
 * back, appended to L (a truncated message is an error; a frame read is kept). */
void fol_frame_put(fol_wbuf *b, const fol_frame *f);
int fol_frame_get(fol_frame_list *L, fol_rbuf *b, fol_error *err);

/* The XDMF sidecar of result file `output` (OUT.h5 -> OUT.xmf); nothing without frames.
 * written (len bytes) receives its path, or "" when none was written. */
int fol_frames_write_xdmf(const fol_frame_list *L, const char *output, char *written, size_t len,
                          fol_error *err);

#endif
