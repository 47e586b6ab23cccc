#include "folia/clone.h"

#include <stdlib.h>
#include <string.h>

int fol_clone_init(fol_clone *c, size_t cap, fol_error *err)
{
    memset(c, 0, sizeof *c);
    return fol_clone_reserve(c, cap ? cap : 16, err);
}

void fol_clone_free(fol_clone *c)
{
    free(c->pos); free(c->g); free(c->rate); free(c->radius); free(c->label);
    free(c->marker); free(c->id); free(c->parent); free(c->birth); free(c->marker_ref);
    memset(c, 0, sizeof *c);
}

#define GROW(field, count)                                                        \
    do {                                                                          \
        void *p_ = realloc(c->field, (count) * sizeof *c->field);                 \
        if (!p_)                                                                  \
            return fol_error_set(err, FOL_ENOMEM, "out of memory growing clone to %zu cells", cap); \
        c->field = p_;                                                            \
    } while (0)

int fol_clone_reserve(fol_clone *c, size_t cap, fol_error *err)
{
    if (cap <= c->cap)
        return FOL_OK;
    GROW(pos, 3 * cap);
    GROW(g, cap);
    GROW(rate, cap);
    GROW(radius, cap);
    GROW(label, cap);
    GROW(marker, cap);
    GROW(id, cap);
    GROW(parent, cap);
    GROW(birth, cap);
    c->cap = cap;
    return FOL_OK;
}

int fol_clone_push(fol_clone *c, const double pos[3], double g, double rate, double radius,
                   int32_t label, int32_t marker, int64_t parent, int32_t birth,
                   size_t *index, fol_error *err)
{
    if (c->n == c->cap) {
        int rc = fol_clone_reserve(c, c->cap ? 2 * c->cap : 16, err);
        if (rc)
            return rc;
    }
    size_t i = c->n++;
    memcpy(c->pos + 3 * i, pos, 3 * sizeof(double));
    c->g[i] = g;
    c->rate[i] = rate;
    c->radius[i] = radius;
    c->label[i] = label;
    c->marker[i] = marker;
    c->id[i] = c->next_id++;
    c->parent[i] = parent;
    c->birth[i] = birth;
    if (index)
        *index = i;
    return FOL_OK;
}

#define PERMUTE(field, type, width)                                               \
    do {                                                                          \
        type *t_ = (type *)buf;                                                   \
        for (size_t i = 0; i < n; i++)                                            \
            memcpy(t_ + (width) * i, c->field + (width) * perm[i], (width) * sizeof(type)); \
        memcpy(c->field, t_, (width) * n * sizeof(type));                         \
    } while (0)

int fol_clone_permute(fol_clone *c, const size_t *perm, double *scratch, fol_error *err)
{
    size_t n = c->n;
    void *buf = scratch;
    if (!buf) {
        buf = malloc(3 * (n ? n : 1) * sizeof(double));
        if (!buf)
            return fol_error_set(err, FOL_ENOMEM, "out of memory reordering %zu cells", n);
    }
    PERMUTE(pos, double, 3);
    PERMUTE(g, double, 1);
    PERMUTE(rate, double, 1);
    PERMUTE(radius, double, 1);
    PERMUTE(label, int32_t, 1);
    PERMUTE(marker, int32_t, 1);
    PERMUTE(id, int64_t, 1);
    PERMUTE(parent, int64_t, 1);
    PERMUTE(birth, int32_t, 1);
    if (!scratch)
        free(buf);
    return FOL_OK;
}

int fol_clone_set_marker_reference(fol_clone *c, fol_error *err)
{
    size_t m = 0;
    for (size_t i = 0; i < c->n; i++)
        if (c->marker[i] >= 0 && (size_t)c->marker[i] + 1 > m)
            m = (size_t)c->marker[i] + 1;
    double *ref = realloc(c->marker_ref, 3 * (m ? m : 1) * sizeof(double));
    if (!ref)
        return fol_error_set(err, FOL_ENOMEM, "out of memory for %zu marker references", m);
    c->marker_ref = ref;
    c->n_markers = m;
    for (size_t i = 0; i < c->n; i++)
        if (c->marker[i] >= 0)
            memcpy(ref + 3 * c->marker[i], c->pos + 3 * i, 3 * sizeof(double));
    return FOL_OK;
}

int fol_clone_copy(fol_clone *dst, const fol_clone *src, fol_error *err)
{
    int rc = fol_clone_init(dst, src->cap, err);
    if (rc)
        return rc;
    size_t n = src->n;
    memcpy(dst->pos, src->pos, 3 * n * sizeof(double));
    memcpy(dst->g, src->g, n * sizeof(double));
    memcpy(dst->rate, src->rate, n * sizeof(double));
    memcpy(dst->radius, src->radius, n * sizeof(double));
    memcpy(dst->label, src->label, n * sizeof(int32_t));
    memcpy(dst->marker, src->marker, n * sizeof(int32_t));
    memcpy(dst->id, src->id, n * sizeof(int64_t));
    memcpy(dst->parent, src->parent, n * sizeof(int64_t));
    memcpy(dst->birth, src->birth, n * sizeof(int32_t));
    dst->n = n;
    dst->next_id = src->next_id;
    if (src->n_markers) {
        dst->marker_ref = malloc(3 * src->n_markers * sizeof(double));
        if (!dst->marker_ref) {
            fol_clone_free(dst);
            return fol_error_set(err, FOL_ENOMEM, "out of memory copying markers");
        }
        memcpy(dst->marker_ref, src->marker_ref, 3 * src->n_markers * sizeof(double));
        dst->n_markers = src->n_markers;
    }
    return FOL_OK;
}

size_t fol_clone_bytes(const fol_clone *c)
{
    size_t per = 3 * sizeof(double) + 3 * sizeof(double) + 3 * sizeof(int32_t) + 2 * sizeof(int64_t);
    return c->cap * per + 3 * c->n_markers * sizeof(double);
}
