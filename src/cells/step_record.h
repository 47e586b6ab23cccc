/* Internal: the one codec of fol_step_record (folia/step_record.h), used by the clone checkpoint
 * (src/cells/sim.c) and the finished clones of a run checkpoint (src/run/checkpoint.c): field by
 * field, fixed widths, no struct padding.  And the one copy of a history. */
#ifndef FOLIA_SRC_STEP_RECORD_H
#define FOLIA_SRC_STEP_RECORD_H

#include "folia/error.h"
#include "folia/step_record.h"

#include "core/bytes.h"

/* Bytes of one encoded record (a reader checks a length against it). */
#define FOL_STEP_RECORD_BYTES (4 + 8 + 4 + 8 + 2 * (4 + 8 + 4 + 4 + 4 + 8 + 4 + 4 + 4 + 4 + 4) + 9 * 8 + 8 + 8)

void fol_step_record_put(fol_wbuf *b, const fol_step_record *r);
/* Reads one record into *r (zeroed first); b->bad when the bytes ran out. */
void fol_step_record_get(fol_rbuf *b, fol_step_record *r);

/* *out = a malloc'd copy of the n records at src (n may be 0). */
int fol_step_records_dup(const fol_step_record *src, size_t n, fol_step_record **out, fol_error *err);

#endif
