/* step_record: the codec and the copy of step records (src/cells/step_record.h). */
#include "cells/step_record.h"

#include <stdlib.h>
#include <string.h>

static void put_stats(fol_wbuf *b, const fol_relax_stats *st)
{
    FOL_PUT(b, (int32_t)st->iterations);
    FOL_PUT(b, st->residual);
    FOL_PUT(b, (int32_t)st->capped);
    FOL_PUT(b, (int32_t)st->rebuilds);
    FOL_PUT(b, (int32_t)st->remasses);
    FOL_PUT(b, st->max_move);
    FOL_PUT(b, (int32_t)st->unbonded);
    FOL_PUT(b, (int32_t)st->unbonded_markers);
    FOL_PUT(b, (int32_t)st->refreshes);
    FOL_PUT(b, (int32_t)st->changed);
    FOL_PUT(b, (int32_t)st->settle_iterations);
}

static void get_stats(fol_rbuf *b, fol_relax_stats *st)
{
    st->iterations = fol_rbuf_i32(b);
    st->residual = fol_rbuf_f64(b);
    st->capped = fol_rbuf_i32(b);
    st->rebuilds = fol_rbuf_i32(b);
    st->remasses = fol_rbuf_i32(b);
    st->max_move = fol_rbuf_f64(b);
    st->unbonded = fol_rbuf_i32(b);
    st->unbonded_markers = fol_rbuf_i32(b);
    st->refreshes = fol_rbuf_i32(b);
    st->changed = fol_rbuf_i32(b);
    st->settle_iterations = fol_rbuf_i32(b);
}

void fol_step_record_put(fol_wbuf *b, const fol_step_record *r)
{
    FOL_PUT(b, (int32_t)r->step);
    FOL_PUT(b, (uint64_t)r->cells);
    FOL_PUT(b, (int32_t)r->divisions);
    FOL_PUT(b, r->dcn);
    put_stats(b, &r->relax_growth);
    put_stats(b, &r->relax_division);
    fol_wbuf_put(b, r->F, sizeof r->F);
    FOL_PUT(b, r->detF);
    FOL_PUT(b, r->fit_cond);
}

void fol_step_record_get(fol_rbuf *b, fol_step_record *r)
{
    memset(r, 0, sizeof *r);
    r->step = fol_rbuf_i32(b);
    r->cells = (size_t)fol_rbuf_u64(b);
    r->divisions = fol_rbuf_i32(b);
    r->dcn = fol_rbuf_f64(b);
    get_stats(b, &r->relax_growth);
    get_stats(b, &r->relax_division);
    fol_rbuf_get(b, r->F, sizeof r->F);
    r->detF = fol_rbuf_f64(b);
    r->fit_cond = fol_rbuf_f64(b);
}

int fol_step_records_dup(const fol_step_record *src, size_t n, fol_step_record **out, fol_error *err)
{
    *out = malloc((n ? n : 1) * sizeof **out);
    if (!*out)
        return fol_error_set(err, FOL_ENOMEM, "out of memory copying a history of %zu steps", n);
    if (n)
        memcpy(*out, src, n * sizeof **out);
    return FOL_OK;
}
