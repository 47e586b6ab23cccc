/* bytes: growable byte buffers (src/core/bytes.h). */
#include "core/bytes.h"

#include <stdlib.h>
#include <string.h>

void fol_wbuf_put(fol_wbuf *b, const void *data, size_t n)
{
    if (b->oom)
        return;
    if (b->len + n > b->cap) {
        size_t cap = b->cap ? b->cap : 4096;
        while (cap < b->len + n)
            cap *= 2;
        unsigned char *q = realloc(b->p, cap);
        if (!q) {
            b->oom = 1;
            return;
        }
        b->p = q;
        b->cap = cap;
    }
    memcpy(b->p + b->len, data, n);
    b->len += n;
}

void fol_rbuf_get(fol_rbuf *b, void *out, size_t n)
{
    if (b->bad || n > b->len - b->pos) {
        b->bad = 1;
        memset(out, 0, n);
        return;
    }
    memcpy(out, b->p + b->pos, n);
    b->pos += n;
}

int32_t fol_rbuf_i32(fol_rbuf *b) { int32_t v; fol_rbuf_get(b, &v, sizeof v); return v; }
uint64_t fol_rbuf_u64(fol_rbuf *b) { uint64_t v; fol_rbuf_get(b, &v, sizeof v); return v; }
int64_t fol_rbuf_i64(fol_rbuf *b) { int64_t v; fol_rbuf_get(b, &v, sizeof v); return v; }
double fol_rbuf_f64(fol_rbuf *b) { double v; fol_rbuf_get(b, &v, sizeof v); return v; }
