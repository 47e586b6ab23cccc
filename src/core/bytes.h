/* Internal: growable byte buffers for the binary formats (clone checkpoints, step
 * records).  Values go in native byte order; the formats that use them record the byte
 * order in their headers.  A writer that runs out of memory sets oom and ignores the
 * rest; a reader that runs past the end sets bad and reads zeros, so a format is parsed
 * straight through and checked once. */
#ifndef FOLIA_SRC_BYTES_H
#define FOLIA_SRC_BYTES_H

#include <stddef.h>
#include <stdint.h>

typedef struct fol_wbuf {
    unsigned char *p;
    size_t len, cap;
    int oom;
} fol_wbuf;

typedef struct fol_rbuf {
    const unsigned char *p;
    size_t len, pos;
    int bad;
} fol_rbuf;

void fol_wbuf_put(fol_wbuf *b, const void *data, size_t n);
/* Append the value v as its own type (PUT(b, (int32_t)x)). */
#define FOL_PUT(b, v) do { __typeof__(v) v_ = (v); fol_wbuf_put(b, &v_, sizeof v_); } while (0)

void fol_rbuf_get(fol_rbuf *b, void *out, size_t n);
int32_t fol_rbuf_i32(fol_rbuf *b);
uint64_t fol_rbuf_u64(fol_rbuf *b);
int64_t fol_rbuf_i64(fol_rbuf *b);
double fol_rbuf_f64(fol_rbuf *b);

#endif
