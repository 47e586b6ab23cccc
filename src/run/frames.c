/* frames: the cell frames a run keeps, their HDF5 groups and the XDMF sidecar. */
#include "run/frames.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/bytes.h"

int fol_frames_add(fol_frame_list *L, int ki, int ci, int step, const fol_clone *c, fol_error *err)
{
    if (L->n == L->cap) {
        size_t cap = L->cap ? 2 * L->cap : 16;
        fol_frame *v = realloc(L->v, cap * sizeof *v);
        if (!v)
            return fol_error_set(err, FOL_ENOMEM, "out of memory buffering frames");
        L->v = v;
        L->cap = cap;
    }
    size_t n = c->n;
    fol_frame f = {ki, ci, step, n, malloc(3 * n * sizeof(double) + 1), malloc(n * sizeof(double) + 1),
               malloc(n * sizeof(double) + 1), malloc(n * sizeof(int32_t) + 1), malloc(n * sizeof(int64_t) + 1),
               malloc(n + 1)};
    if (!f.pos || !f.radius || !f.g || !f.label || !f.id || !f.fiducial) {
        free(f.pos); free(f.radius); free(f.g); free(f.label); free(f.id); free(f.fiducial);
        return fol_error_set(err, FOL_ENOMEM, "out of memory buffering a frame of %zu cells", n);
    }
    for (size_t i = 0; i < n; i++) {
        for (int d = 0; d < 3; d++)
            f.pos[3 * i + d] = c->pos[3 * i + d] * 1e6;
        f.radius[i] = (1 + c->g[i]) * c->radius[i] * 1e6;
        f.g[i] = c->g[i];
        f.label[i] = c->label[i];
        f.id[i] = c->id[i];
        f.fiducial[i] = c->marker[i] >= 0;
    }
    L->v[L->n++] = f;
    return FOL_OK;
}

void fol_frames_free(fol_frame_list *L)
{
    for (size_t i = 0; i < L->n; i++) {
        fol_frame *f = &L->v[i];
        free(f->pos); free(f->radius); free(f->g); free(f->label); free(f->id); free(f->fiducial);
    }
    free(L->v);
    memset(L, 0, sizeof *L);
}

static void frame_group(const fol_frame *f, char *buf, size_t len)
{
    snprintf(buf, len, "/cells/kappa_%d/frames/clone_%d_step_%06d", f->kappa_index, f->clone_index, f->step);
}

int fol_frames_write(fol_h5 *h, const fol_frame_list *L, fol_error *err)
{
    int rc = FOL_OK;
    char g[256], path[320];
    for (size_t i = 0; i < L->n && !rc; i++) {
        const fol_frame *f = &L->v[i];
        frame_group(f, g, sizeof g);
        size_t d2[2] = {f->n, 3};
        rc = fol_h5_group(h, g, err);
        if (!rc) { snprintf(path, sizeof path, "%s/position", g); rc = fol_h5_write_f64(h, path, f->pos, 2, d2, err); }
        if (!rc) { snprintf(path, sizeof path, "%s/radius", g); rc = fol_h5_write_f64(h, path, f->radius, 1, &f->n, err); }
        if (!rc) { snprintf(path, sizeof path, "%s/g", g); rc = fol_h5_write_f64(h, path, f->g, 1, &f->n, err); }
        if (!rc) { snprintf(path, sizeof path, "%s/label", g); rc = fol_h5_write_i32(h, path, f->label, 1, &f->n, err); }
        if (!rc) { snprintf(path, sizeof path, "%s/id", g); rc = fol_h5_write_i64(h, path, f->id, 1, &f->n, err); }
        if (!rc) { snprintf(path, sizeof path, "%s/fiducial", g); rc = fol_h5_write_u8(h, path, f->fiducial, f->n, err); }
        if (!rc) rc = fol_h5_attr_i64(h, g, "step", f->step, err);
        if (!rc) rc = fol_h5_attr_i64(h, g, "clone", f->clone_index, err);
    }
    return rc;
}

int fol_frames_read(fol_frame_list *L, fol_h5 *h, const char *list_path, int n_kappa, int clones,
                    fol_error *err)
{
    char g[256], path[320];
    int64_t *list = NULL;
    size_t nl = 0;
    int rc = fol_h5_read_array(h, list_path, 'l', (void **)&list, &nl, err);
    if (rc)
        return rc;
    if (nl % 3) {
        free(list);
        return fol_error_set(err, FOL_EINPUT, "%s: %s holds %zu numbers, not (kappa, clone, step) triples",
                             h->path, list_path, nl);
    }
    for (size_t i = 0; i < nl / 3 && !rc; i++) {
        int64_t ki = list[3 * i], ci = list[3 * i + 1], step = list[3 * i + 2];
        if (ki < 0 || ki >= n_kappa || ci < 0 || ci >= clones || step < 0 || step > INT32_MAX) {
            rc = fol_error_set(err, FOL_EINPUT, "%s: frame %zu names kappa %lld, clone %lld, step %lld, outside the scene",
                               h->path, i, (long long)ki, (long long)ci, (long long)step);
            break;
        }
        fol_frame f = {(int)ki, (int)ci, (int)step, 0, 0, 0, 0, 0, 0, 0};
        frame_group(&f, g, sizeof g);
        size_t n = 0, m;
        snprintf(path, sizeof path, "%s/position", g);
        rc = fol_h5_read_array(h, path, 'd', (void **)&f.pos, &m, err);
        n = m / 3;
        if (!rc && (m % 3 || n == 0))
            rc = fol_error_set(err, FOL_EINPUT, "%s: %s holds %zu numbers, not N x 3 positions", h->path, path, m);
        /* every per-cell array of a frame must have one entry per cell */
#define READ(name, type, field)                                                                        \
    if (!rc) {                                                                                         \
        snprintf(path, sizeof path, "%s/" name, g);                                                    \
        rc = fol_h5_read_array(h, path, type, (void **)&f.field, &m, err);                            \
        if (!rc && m != n)                                                                             \
            rc = fol_error_set(err, FOL_EINPUT, "%s: %s has %zu entries for %zu cells", h->path, path, m, n); \
    }
        READ("radius", 'd', radius)
        READ("g", 'd', g)
        READ("label", 'i', label)
        READ("id", 'l', id)
        READ("fiducial", 'u', fiducial)
#undef READ
        f.n = n;
        if (!rc && L->n == L->cap) {
            size_t cap = L->cap ? 2 * L->cap : 16;
            fol_frame *v = realloc(L->v, cap * sizeof *v);
            if (!v)
                rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
            else {
                L->v = v;
                L->cap = cap;
            }
        }
        if (rc) {
            free(f.pos); free(f.radius); free(f.g); free(f.label); free(f.id); free(f.fiducial);
            break;
        }
        L->v[L->n++] = f;
    }
    free(list);
    return rc;
}

/* XDMF sidecar: one temporal collection of point clouds per (kappa, clone) with frames. */
int fol_frames_write_xdmf(const fol_frame_list *L, const char *output, char *written, size_t len,
                          fol_error *err)
{
    written[0] = '\0';
    if (!L->n)
        return FOL_OK;
    const char *base = strrchr(output, '/');
    base = base ? base + 1 : output;
    size_t cap = 4096, used = 0;
    for (size_t i = 0; i < L->n; i++)
        cap += 3072 + strlen(base) * 8 + L->v[i].n * 21; /* markup + "index " per cell */
    char *t = malloc(cap);
    if (!t)
        return fol_error_set(err, FOL_ENOMEM, "out of memory writing the XDMF sidecar");
#define PUT(...) used += (size_t)snprintf(t + used, cap - used, __VA_ARGS__)
    PUT("<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n");
    for (size_t i = 0; i < L->n;) {
        const fol_frame *f0 = &L->v[i];
        PUT("  <Grid Name=\"kappa_%d_clone_%d\" GridType=\"Collection\" CollectionType=\"Temporal\">\n",
            f0->kappa_index, f0->clone_index);
        size_t j = i;
        for (; j < L->n && L->v[j].kappa_index == f0->kappa_index && L->v[j].clone_index == f0->clone_index; j++) {
            const fol_frame *f = &L->v[j];
            char g[256];
            frame_group(f, g, sizeof g);
            PUT("   <Grid Name=\"step_%d\" GridType=\"Uniform\">\n    <Time Value=\"%d\"/>\n", f->step, f->step);
            /* explicit connectivity: meshio's reader needs it (VTK would default to 0..N-1) */
            PUT("    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"%zu\" NodesPerElement=\"1\">\n"
                "     <DataItem Dimensions=\"%zu 1\" NumberType=\"Int\" Precision=\"8\" Format=\"XML\">",
                f->n, f->n);
            for (size_t k = 0; k < f->n; k++)
                PUT(k ? " %zu" : "%zu", k);
            PUT("</DataItem>\n    </Topology>\n");
            PUT("    <Geometry GeometryType=\"XYZ\">\n     <DataItem Dimensions=\"%zu 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">%s:%s/position</DataItem>\n    </Geometry>\n",
                f->n, base, g);
            static const struct { const char *name, *type; int prec; } at[] = {
                {"radius", "Float", 8}, {"g", "Float", 8}, {"label", "Int", 4}, {"fiducial", "UChar", 1}, {"id", "Int", 8}};
            for (int a = 0; a < 5; a++)
                PUT("    <Attribute Name=\"%s\" AttributeType=\"Scalar\" Center=\"Node\">\n     <DataItem Dimensions=\"%zu\" NumberType=\"%s\" Precision=\"%d\" Format=\"HDF\">%s:%s/%s</DataItem>\n    </Attribute>\n",
                    at[a].name, f->n, at[a].type, at[a].prec, base, g, at[a].name);
            /* positions again as a vector attribute: meshio reads geometry from the first step only */
            PUT("    <Attribute Name=\"position\" AttributeType=\"Vector\" Center=\"Node\">\n     <DataItem Dimensions=\"%zu 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">%s:%s/position</DataItem>\n    </Attribute>\n",
                f->n, base, g);
            PUT("   </Grid>\n");
        }
        PUT("  </Grid>\n");
        i = j;
    }
    PUT(" </Domain>\n</Xdmf>\n");
#undef PUT
    char path[4200];
    size_t l = strlen(output);
    if (l > 3 && !strcmp(output + l - 3, ".h5"))
        snprintf(path, sizeof path, "%.*s.xmf", (int)(l - 3), output);
    else
        snprintf(path, sizeof path, "%s.xmf", output);
    int rc = fol_write_file_atomic(path, t, used, err);
    free(t);
    if (!rc)
        snprintf(written, len, "%s", path);
    return rc;
}

static int frame_order(const void *a, const void *b)
{
    const fol_frame *fa = a, *fb = b;
    if (fa->kappa_index != fb->kappa_index)
        return fa->kappa_index - fb->kappa_index;
    if (fa->clone_index != fb->clone_index)
        return fa->clone_index - fb->clone_index;
    return fa->step - fb->step;
}

void fol_frames_sort(fol_frame_list *L)
{
    if (L->n > 1) /* qsort's base must not be NULL, even for no elements */
        qsort(L->v, L->n, sizeof(fol_frame), frame_order);
}

/* ---- the frame codec (another MPI rank's frames, src/run/distribute.c) ---------------------------- */

void fol_frame_put(fol_wbuf *b, const fol_frame *f)
{
    FOL_PUT(b, (int32_t)f->kappa_index);
    FOL_PUT(b, (int32_t)f->clone_index);
    FOL_PUT(b, (int32_t)f->step);
    FOL_PUT(b, (uint64_t)f->n);
    fol_wbuf_put(b, f->pos, 3 * f->n * sizeof *f->pos);
    fol_wbuf_put(b, f->radius, f->n * sizeof *f->radius);
    fol_wbuf_put(b, f->g, f->n * sizeof *f->g);
    fol_wbuf_put(b, f->label, f->n * sizeof *f->label);
    fol_wbuf_put(b, f->id, f->n * sizeof *f->id);
    fol_wbuf_put(b, f->fiducial, f->n);
}

int fol_frame_get(fol_frame_list *L, fol_rbuf *b, fol_error *err)
{
    fol_frame f = {0};
    f.kappa_index = fol_rbuf_i32(b);
    f.clone_index = fol_rbuf_i32(b);
    f.step = fol_rbuf_i32(b);
    uint64_t n = fol_rbuf_u64(b);
    /* each cell takes 53 bytes: a count beyond what is left is a damaged message */
    if (b->bad || n > (b->len - b->pos) / 53)
        return fol_error_set(err, FOL_EIO, "a frame message is truncated");
    f.n = (size_t)n;
    f.pos = malloc(3 * f.n * sizeof(double) + 1), f.radius = malloc(f.n * sizeof(double) + 1);
    f.g = malloc(f.n * sizeof(double) + 1), f.label = malloc(f.n * sizeof(int32_t) + 1);
    f.id = malloc(f.n * sizeof(int64_t) + 1), f.fiducial = malloc(f.n + 1);
    if (L->n == L->cap) {
        size_t cap = L->cap ? 2 * L->cap : 16;
        fol_frame *v = realloc(L->v, cap * sizeof *v);
        if (v)
            L->v = v, L->cap = cap;
    }
    if (!f.pos || !f.radius || !f.g || !f.label || !f.id || !f.fiducial || L->n == L->cap) {
        free(f.pos); free(f.radius); free(f.g); free(f.label); free(f.id); free(f.fiducial);
        return fol_error_set(err, FOL_ENOMEM, "out of memory for a frame of %zu cells", f.n);
    }
    fol_rbuf_get(b, f.pos, 3 * f.n * sizeof *f.pos);
    fol_rbuf_get(b, f.radius, f.n * sizeof *f.radius);
    fol_rbuf_get(b, f.g, f.n * sizeof *f.g);
    fol_rbuf_get(b, f.label, f.n * sizeof *f.label);
    fol_rbuf_get(b, f.id, f.n * sizeof *f.id);
    fol_rbuf_get(b, f.fiducial, f.n);
    L->v[L->n++] = f;
    return b->bad ? fol_error_set(err, FOL_EIO, "a frame message is truncated") : FOL_OK;
}
