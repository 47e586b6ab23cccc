/* tissue_record: the codec of finished tissue points (src/tissue/tissue_record.h). */
#include "tissue/tissue_record.h"

#include <stdlib.h>
#include <string.h>

#include "core/hash.h"

#define MAGIC "FOLTIS03" /* 03: model, evals, mirrored, unresolved, tie_analytic */
#define ENDIAN 0x01020304u

static void put_result(fol_wbuf *b, const fol_tissue_result *r)
{
    const double d[] = {r->eps_xx, r->eps_yy, r->g[0], r->g[1], r->g[2], r->t_lo, r->t_hi,
                        r->eig_lo, r->eig_hi, r->kh, r->rho_h, r->mode_fraction, r->kh_cell,
                        r->kh_analytic, r->rho_analytic, r->eps_analytic, r->seconds};
    const int32_t i[] = {r->mode, r->wave_m, r->wave_m2, r->n_neg, r->tie, r->mode_analytic,
                         r->el_x, r->el_y, r->el_z, r->steps, r->newton_its, r->ranks,
                         r->model, r->mirrored, r->unresolved, r->tie_analytic};
    fol_wbuf_put(b, d, sizeof d);
    fol_wbuf_put(b, i, sizeof i);
    FOL_PUT(b, (int64_t)r->dofs);
    FOL_PUT(b, (int64_t)r->evals);
    int nh = r->n_history < 0 ? 0 : r->n_history > FOL_TISSUE_MAX_HISTORY ? FOL_TISSUE_MAX_HISTORY : r->n_history;
    FOL_PUT(b, (int32_t)nh);
    for (int k = 0; k < nh; k++) {
        const fol_tissue_load_step *s = &r->history[k];
        FOL_PUT(b, s->t);
        FOL_PUT(b, (int32_t)s->n_neg);
        FOL_PUT(b, (int32_t)s->newton_its);
        FOL_PUT(b, s->eig);
    }
}

/* One record into *r (zeroed first); b->bad on a short or malformed record. */
static void get_result(fol_rbuf *b, fol_tissue_result *r)
{
    memset(r, 0, sizeof *r);
    double *d[] = {&r->eps_xx, &r->eps_yy, &r->g[0], &r->g[1], &r->g[2], &r->t_lo, &r->t_hi,
                   &r->eig_lo, &r->eig_hi, &r->kh, &r->rho_h, &r->mode_fraction, &r->kh_cell,
                   &r->kh_analytic, &r->rho_analytic, &r->eps_analytic, &r->seconds};
    int *i[] = {&r->mode, &r->wave_m, &r->wave_m2, &r->n_neg, &r->tie, &r->mode_analytic,
                &r->el_x, &r->el_y, &r->el_z, &r->steps, &r->newton_its, &r->ranks,
                &r->model, &r->mirrored, &r->unresolved, &r->tie_analytic};
    for (size_t k = 0; k < sizeof d / sizeof *d; k++)
        *d[k] = fol_rbuf_f64(b);
    for (size_t k = 0; k < sizeof i / sizeof *i; k++)
        *i[k] = fol_rbuf_i32(b);
    r->dofs = (long)fol_rbuf_i64(b);
    r->evals = (long)fol_rbuf_i64(b);
    int nh = fol_rbuf_i32(b);
    if (nh < 0 || nh > FOL_TISSUE_MAX_HISTORY) {
        b->bad = 1;
        return;
    }
    r->n_history = nh;
    for (int k = 0; k < nh; k++) {
        fol_tissue_load_step *s = &r->history[k];
        s->t = fol_rbuf_f64(b);
        s->n_neg = fol_rbuf_i32(b);
        s->newton_its = fol_rbuf_i32(b);
        s->eig = fol_rbuf_f64(b);
    }
}

void fol_tissue_records_put(fol_wbuf *b, const fol_tissue_result *res, const int *rows, size_t n)
{
    fol_wbuf_put(b, MAGIC, 8);
    FOL_PUT(b, (uint32_t)ENDIAN);
    FOL_PUT(b, (uint64_t)n);
    for (size_t k = 0; k < n; k++)
        put_result(b, &res[rows[k]]);
    if (!b->oom)
        FOL_PUT(b, fol_fnv1a(FOL_FNV_INIT, b->p, b->len));
}

int fol_tissue_records_get(const void *bytes, size_t len, size_t n, fol_tissue_result *out,
                           const char *what, fol_error *err)
{
    uint64_t sum = 0;
    if (len < 8 + 4 + 8 + sizeof sum || memcmp(bytes, MAGIC, 8))
        return fol_error_set(err, FOL_EINPUT, "%s: the tissue points' records are from another version", what);
    memcpy(&sum, (const unsigned char *)bytes + len - sizeof sum, sizeof sum);
    if (fol_fnv1a(FOL_FNV_INIT, bytes, len - sizeof sum) != sum)
        return fol_error_set(err, FOL_EINPUT, "%s: the tissue points' records fail their checksum", what);
    fol_rbuf b = {.p = bytes, .len = len - sizeof sum, .pos = 8};
    uint32_t endian = (uint32_t)fol_rbuf_i32(&b);
    if (endian != ENDIAN)
        return fol_error_set(err, FOL_EINPUT, "%s: the tissue points' records were written on a machine of other byte order", what);
    if (fol_rbuf_u64(&b) != n)
        return fol_error_set(err, FOL_EINPUT, "%s: the tissue points' records do not match their index", what);
    for (size_t k = 0; k < n; k++)
        get_result(&b, &out[k]);
    if (b.bad || b.pos != b.len)
        return fol_error_set(err, FOL_EINPUT, "%s: the tissue points' records are truncated", what);
    return FOL_OK;
}

/* ---- the point in progress ---------------------------------------------------------------- */

#define SNAP_MAGIC "FOLTIP01"

static void put_step(fol_wbuf *b, const fol_tissue_post_step *st)
{
    const double d[] = {st->t, st->factor, st->g[0], st->g[1], st->g[2], st->amplitude, st->alignment};
    fol_wbuf_put(b, d, sizeof d);
    FOL_PUT(b, (int32_t)st->newton_its);
    FOL_PUT(b, (int32_t)st->n_neg);
}

static void get_step(fol_rbuf *b, fol_tissue_post_step *st)
{
    double *d[] = {&st->t, &st->factor, &st->g[0], &st->g[1], &st->g[2], &st->amplitude, &st->alignment};
    for (size_t k = 0; k < sizeof d / sizeof *d; k++)
        *d[k] = fol_rbuf_f64(b);
    st->newton_its = fol_rbuf_i32(b);
    st->n_neg = fol_rbuf_i32(b);
}

void fol_tissue_snapshot_put(fol_wbuf *b, int point, const tissue_snapshot *s, const fol_tissue_post_step *steps)
{
    fol_wbuf_put(b, SNAP_MAGIC, 8);
    FOL_PUT(b, (uint32_t)ENDIAN);
    const int32_t i[] = {point, s->phase, s->next, s->factor_hi, s->nneg_hi, s->steps};
    fol_wbuf_put(b, i, sizeof i);
    FOL_PUT(b, (int64_t)s->newton_its);
    FOL_PUT(b, (int64_t)s->n);
    const double d[] = {s->t_lo, s->t_hi, s->seconds};
    fol_wbuf_put(b, d, sizeof d);
    fol_wbuf_put(b, s->amp, sizeof s->amp);
    FOL_PUT(b, (int32_t)s->amp_n);
    put_result(b, &s->res);
    for (int k = 0; s->phase == TISSUE_SNAP_POST && k < s->next; k++)
        put_step(b, &steps[k]);
    for (int v = 0; v < TISSUE_SNAP_VECS; v++)
        fol_wbuf_put(b, s->vec[v], (size_t)s->n * sizeof *s->vec[v]);
    if (!b->oom)
        FOL_PUT(b, fol_fnv1a(FOL_FNV_INIT, b->p, b->len));
}

/* the scalars and the result of a snapshot record; b->bad when one is out of its range */
static void get_snapshot_head(fol_rbuf *b, int *point, tissue_snapshot *s)
{
    int *i[] = {point, &s->phase, &s->next, &s->factor_hi, &s->nneg_hi, &s->steps};
    for (size_t k = 0; k < sizeof i / sizeof *i; k++)
        *i[k] = fol_rbuf_i32(b);
    s->newton_its = (long)fol_rbuf_i64(b);
    s->n = (long)fol_rbuf_i64(b);
    s->t_lo = fol_rbuf_f64(b);
    s->t_hi = fol_rbuf_f64(b);
    s->seconds = fol_rbuf_f64(b);
    for (int k = 0; k < 6; k++)
        s->amp[k] = fol_rbuf_f64(b);
    s->amp_n = fol_rbuf_i32(b);
    get_result(b, &s->res);
    const size_t left = b->len > b->pos ? b->len - b->pos : 0;
    if (*point < 0 || (s->phase != TISSUE_SNAP_ONSET && s->phase != TISSUE_SNAP_POST) || s->next < 0 || s->n < 1 || s->amp_n < 0 ||
        (size_t)s->n > left / (TISSUE_SNAP_VECS * sizeof(double)) || (size_t)s->next > left)
        b->bad = 1;
}

int fol_tissue_snapshot_get(const void *bytes, size_t len, int *point, tissue_snapshot *s,
                            fol_tissue_post_step **steps, const char *what, fol_error *err)
{
    uint64_t sum = 0;
    memset(s, 0, sizeof *s);
    *steps = NULL;
    if (len < 8 + 4 + sizeof sum || memcmp(bytes, SNAP_MAGIC, 8))
        return fol_error_set(err, FOL_EINPUT, "%s: the tissue point in progress is from another version", what);
    memcpy(&sum, (const unsigned char *)bytes + len - sizeof sum, sizeof sum);
    if (fol_fnv1a(FOL_FNV_INIT, bytes, len - sizeof sum) != sum)
        return fol_error_set(err, FOL_EINPUT, "%s: the tissue point in progress fails its checksum (corrupted)", what);
    fol_rbuf b = {.p = bytes, .len = len - sizeof sum, .pos = 8};
    if ((uint32_t)fol_rbuf_i32(&b) != ENDIAN)
        return fol_error_set(err, FOL_EINPUT, "%s: the tissue point in progress was written on a machine of other byte order", what);
    get_snapshot_head(&b, point, s);
    const int k = s->phase == TISSUE_SNAP_POST ? s->next : 0;
    if (!b.bad && k && !(*steps = calloc((size_t)k, sizeof **steps)))
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    for (int j = 0; !b.bad && j < k; j++)
        get_step(&b, &(*steps)[j]);
    for (int v = 0; !b.bad && v < TISSUE_SNAP_VECS; v++) {
        if (!(s->vec[v] = malloc((size_t)s->n * sizeof *s->vec[v]))) {
            b.bad = 2;
            break;
        }
        fol_rbuf_get(&b, s->vec[v], (size_t)s->n * sizeof *s->vec[v]);
    }
    if (!b.bad && b.pos == b.len)
        return FOL_OK;
    tissue_snapshot_free(s);
    free(*steps);
    *steps = NULL;
    if (b.bad == 2)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    return fol_error_set(err, FOL_EINPUT, "%s: the tissue point in progress is truncated or malformed", what);
}

void tissue_snapshot_free(tissue_snapshot *s)
{
    for (int i = 0; i < TISSUE_SNAP_VECS; i++) {
        free(s->vec[i]);
        s->vec[i] = NULL;
    }
}
