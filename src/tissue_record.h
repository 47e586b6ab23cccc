/* Internal: the codec of the finished tissue points a run checkpoint keeps (src/tissue_stage.c):
 * fol_tissue_result field by field, fixed widths, no struct padding, the load history only
 * as long as it is.
 *   "FOLTIS02" | u32 0x01020304 (byte order) | u64 count | count records | u64 FNV-1a of all before */
#ifndef FOLIA_SRC_TISSUE_RECORD_H
#define FOLIA_SRC_TISSUE_RECORD_H

#include <stddef.h>

#include "folia/error.h"
#include "folia/tissue.h"

#include "bytes.h"

/* The records of the n results res[rows[k]], k < n, into b (b->oom on failure). */
void fol_tissue_records_put(fol_wbuf *b, const fol_tissue_result *res, const int *rows, size_t n);

/* Decodes the n records of bytes[0 .. len) into out[0 .. n) (the count is checked against
 * n); what: the file, for messages. */
int fol_tissue_records_get(const void *bytes, size_t len, size_t n, fol_tissue_result *out,
                           const char *what, fol_error *err);

#endif
