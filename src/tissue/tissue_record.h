/* Internal: the codec of the finished tissue points a run checkpoint keeps (src/run/tissue_results.c):
 * fol_tissue_result field by field, fixed widths, no struct padding, the load history only
 * as long as it is.
 *   "FOLTIS03" | u32 0x01020304 (byte order) | u64 count | count records | u64 FNV-1a of all before
 * and of the one point in progress (below: its own magic, so that the finished points'
 * layout stays as it was; FOLTIS03 added model, evals, mirrored, unresolved, tie_analytic). */
#ifndef FOLIA_SRC_TISSUE_RECORD_H
#define FOLIA_SRC_TISSUE_RECORD_H

#include <stddef.h>

#include "folia/error.h"
#include "folia/tissue.h"

#include "core/bytes.h"
#include "tissue/tissue_snapshot.h"

/* The records of the n results res[rows[k]], k < n, into b (b->oom on failure). */
void fol_tissue_records_put(fol_wbuf *b, const fol_tissue_result *res, const int *rows, size_t n);

/* Decodes the n records of bytes[0 .. len) into out[0 .. n) (the count is checked against
 * n); what: the file, for messages. */
int fol_tissue_records_get(const void *bytes, size_t len, size_t n, fol_tissue_result *out,
                           const char *what, fol_error *err);

/* The point in progress (its index, the snapshot and, in the continuation, the steps
 * table so far: steps[0 .. s->next)) into b:
 *   "FOLTIP01" | u32 byte order | i32 point, phase, next, factor_hi, nneg_hi, steps |
 *   i64 newton_its, n | f64 t_lo, t_hi, seconds | f64 x 6 amp, i32 amp_n (amplitude control) |
 *   the result record | the steps so far | 4 x n f64 (the vectors) | u64 FNV-1a of all before */
void fol_tissue_snapshot_put(fol_wbuf *b, int point, const tissue_snapshot *s, const fol_tissue_post_step *steps);

/* Its inverse: *s with its vectors and *steps (the continuation's: s->next rows, else
 * NULL) allocated; every field checked for its range, not yet against the point
 * (tissue_snapshot_fits does that). */
int fol_tissue_snapshot_get(const void *bytes, size_t len, int *point, tissue_snapshot *s,
                            fol_tissue_post_step **steps, const char *what, fol_error *err);

#endif
