/* folia: running a scene.  Stages run in order (cells -> fit -> stability) and only
 * when named; results are collected in memory and written to the result file at the
 * end, under a temporary name renamed on success.  Single-clone runs checkpoint. */
#include "folia/run.h"

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "folia_config.h"
#include "folia/ensemble.h"
#include "folia/growth.h"
#include "folia/io.h"
#include "folia/hash.h"
#include "folia/progress.h"
#include "folia/quality.h"
#include "folia/rng.h"
#include "folia/sim.h"
#include "folia/stability.h"

/* Checkpoint layout (see "checkpoints" below and doc/results.md). */
#define CKPT_DONE_INDEX "/checkpoint/done/index"
#define CKPT_DONE_RECORDS "/checkpoint/done/records"
#define CKPT_SIM "/checkpoint/sim"
#define CKPT_FRAMES "/checkpoint/frames"

/* A buffered cell frame (positions in um, as written). */
typedef struct frame {
    int kappa_index, clone_index, step;
    size_t n;
    double *pos, *radius, *g;
    int32_t *label;
    int64_t *id;
    uint8_t *fiducial;
} frame;

typedef struct frame_list {
    frame *v;
    size_t n, cap;
} frame_list;

/* Per-kappa results of the cells (and fit) stages. */
typedef struct kappa_result {
    int n_clones;
    size_t *len;              /* history length per clone */
    fol_step_record **hist;   /* history per clone (copies) */
    fol_ensemble_stats stats; /* fit statistics (fit stage only) */
    int have_stats;
    fol_clone_quality *quality; /* per clone, once every clone has run */
    int flagged[FOL_QUALITY_NFLAGS]; /* clones with each flag */
    int n_flagged;            /* clones with any flag */
} kappa_result;

typedef struct run_ctx {
    const fol_scene *sc;
    const fol_params *p;
    const fol_run_options *o;
    fol_run_summary *sum;
    int threads;
    frame_list frames;
    kappa_result *kr;
    char ckpt_path[4200];
    double last_ckpt;         /* wall time of the last checkpoint (or of the start) */
} run_ctx;

/* ---- frames ---------------------------------------------------------------------------- */

static int frame_add(run_ctx *x, int ki, int ci, int step, const fol_clone *c, fol_error *err)
{
    frame_list *L = &x->frames;
    if (L->n == L->cap) {
        size_t cap = L->cap ? 2 * L->cap : 16;
        frame *v = realloc(L->v, cap * sizeof *v);
        if (!v)
            return fol_error_set(err, FOL_ENOMEM, "out of memory buffering frames");
        L->v = v;
        L->cap = cap;
    }
    size_t n = c->n;
    frame f = {ki, ci, step, n, malloc(3 * n * sizeof(double) + 1), malloc(n * sizeof(double) + 1),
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

static void frames_free(frame_list *L)
{
    for (size_t i = 0; i < L->n; i++) {
        frame *f = &L->v[i];
        free(f->pos); free(f->radius); free(f->g); free(f->label); free(f->id); free(f->fiducial);
    }
    free(L->v);
    memset(L, 0, sizeof *L);
}

static void frame_group(const frame *f, char *buf, size_t len)
{
    snprintf(buf, len, "/cells/kappa_%d/frames/clone_%d_step_%06d", f->kappa_index, f->clone_index, f->step);
}

static int write_frames(fol_h5 *h, const frame_list *L, fol_error *err)
{
    int rc = FOL_OK;
    char g[256], path[320];
    for (size_t i = 0; i < L->n && !rc; i++) {
        const frame *f = &L->v[i];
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

/* Frames back from a checkpoint: /checkpoint/frames lists (kappa, clone, step) of each. */
static int read_frames(run_ctx *x, fol_h5 *h, fol_error *err)
{
    char g[256], path[320];
    int64_t *list = NULL;
    size_t nl = 0;
    int rc = fol_h5_read_array(h, CKPT_FRAMES, 'l', (void **)&list, &nl, err);
    if (rc)
        return rc;
    if (nl % 3) {
        free(list);
        return fol_error_set(err, FOL_EINPUT, "%s: /checkpoint/frames holds %zu numbers, not (kappa, clone, step) triples",
                             h->path, nl);
    }
    for (size_t i = 0; i < nl / 3 && !rc; i++) {
        int64_t ki = list[3 * i], ci = list[3 * i + 1], step = list[3 * i + 2];
        if (ki < 0 || ki >= x->p->cells.n_kappa || ci < 0 || ci >= x->p->cells.clones || step < 0 || step > INT32_MAX) {
            rc = fol_error_set(err, FOL_EINPUT, "%s: frame %zu names kappa %lld, clone %lld, step %lld, outside the scene",
                               h->path, i, (long long)ki, (long long)ci, (long long)step);
            break;
        }
        frame f = {(int)ki, (int)ci, (int)step, 0, 0, 0, 0, 0, 0, 0};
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
        frame_list *L = &x->frames;
        if (!rc && L->n == L->cap) {
            size_t cap = L->cap ? 2 * L->cap : 16;
            frame *v = realloc(L->v, cap * sizeof *v);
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
static int write_xdmf(run_ctx *x, fol_error *err)
{
    const frame_list *L = &x->frames;
    x->sum->xdmf[0] = '\0';
    if (!L->n)
        return FOL_OK;
    const char *base = strrchr(x->o->output, '/');
    base = base ? base + 1 : x->o->output;
    size_t cap = 4096, used = 0;
    for (size_t i = 0; i < L->n; i++)
        cap += 3072 + strlen(base) * 8 + L->v[i].n * 21; /* markup + "index " per cell */
    char *t = malloc(cap);
    if (!t)
        return fol_error_set(err, FOL_ENOMEM, "out of memory writing the XDMF sidecar");
#define PUT(...) used += (size_t)snprintf(t + used, cap - used, __VA_ARGS__)
    PUT("<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n");
    for (size_t i = 0; i < L->n;) {
        const frame *f0 = &L->v[i];
        PUT("  <Grid Name=\"kappa_%d_clone_%d\" GridType=\"Collection\" CollectionType=\"Temporal\">\n",
            f0->kappa_index, f0->clone_index);
        size_t j = i;
        for (; j < L->n && L->v[j].kappa_index == f0->kappa_index && L->v[j].clone_index == f0->clone_index; j++) {
            const frame *f = &L->v[j];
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
    size_t l = strlen(x->o->output);
    if (l > 3 && !strcmp(x->o->output + l - 3, ".h5"))
        snprintf(path, sizeof path, "%.*s.xmf", (int)(l - 3), x->o->output);
    else
        snprintf(path, sizeof path, "%s.xmf", x->o->output);
    int rc = fol_write_file_atomic(path, t, used, err);
    free(t);
    if (!rc)
        snprintf(x->sum->xdmf, sizeof x->sum->xdmf, "%s", path);
    return rc;
}

/* ---- provenance and scene -------------------------------------------------------------- */

static int write_scene(fol_h5 *h, const fol_scene *sc, fol_error *err)
{
    char *resolved = fol_scene_resolved_text(sc);
    if (!resolved)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    int rc = fol_h5_write_text(h, "/scene/text", sc->text, err);
    if (!rc)
        rc = fol_h5_write_text(h, "/scene/resolved", resolved, err);
    free(resolved);
    char name[160], val[4096];
    for (size_t i = 0; !rc && i < fol_scene_param_count(); i++) {
        fol_param_doc d;
        fol_scene_param_doc(i, &d);
        snprintf(name, sizeof name, "%s.%s", d.section, d.key);
        fol_scene_format_value(&sc->p, i, val, sizeof val);
        rc = fol_h5_attr_text(h, "/scene", name, val, err);
    }
    return rc;
}

static int write_provenance(run_ctx *x, fol_h5 *h, const char *kind, fol_error *err)
{
    char date[64], stages[64];
    time_t now = time(NULL);
    struct tm tm;
    gmtime_r(&now, &tm);
    strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", &tm);
    fol_stages_format(x->p->stages, stages, sizeof stages);
    int rc = fol_h5_attr_text(h, "/", "folia_version", FOL_VERSION, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "git_revision", FOL_GIT_REV, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "kind", kind, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "scene_name", x->p->name, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "scene_path", x->sc->path, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "stages", stages, err);
    if (!rc) {
        char seed[32];
        snprintf(seed, sizeof seed, "%llu", (unsigned long long)x->p->seed);
        rc = fol_h5_attr_text(h, "/", "seed", seed, err);
    }
    if (!rc) rc = fol_h5_attr_i64(h, "/", "threads", x->threads, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "date", date, err);
    if (!rc) rc = fol_h5_attr_text(h, "/", "command_line", x->o->command_line ? x->o->command_line : "", err);
    if (!rc) rc = write_scene(h, x->sc, err);
    return rc;
}

/* ---- cells stage -------------------------------------------------------------------------- */

/* Clones of r finished (kept when they finished, or read from a checkpoint). */
static int clones_done(const kappa_result *r)
{
    int done = 0;
    for (int ci = 0; ci < r->n_clones; ci++)
        done += r->hist[ci] != NULL;
    return done;
}

static int keep_history(kappa_result *r, int ci, const fol_sim *s, fol_error *err)
{
    size_t n = fol_sim_history_len(s);
    r->hist[ci] = malloc((n ? n : 1) * sizeof(fol_step_record));
    if (!r->hist[ci])
        return fol_error_set(err, FOL_ENOMEM, "out of memory keeping a clone history");
    memcpy(r->hist[ci], fol_sim_history(s), n * sizeof(fol_step_record));
    r->len[ci] = n;
    return FOL_OK;
}

static int count_capped(run_ctx *x, int ki, int ci, const fol_step_record *rec)
{
    int c = rec->relax_growth.capped + rec->relax_division.capped;
    if (c && x->o->progress)
        fprintf(x->o->progress, "warning: kappa %g clone %d step %d: relaxation reached max_iter (residual %.3g)\n",
                x->p->cells.kappa[ki], ci, rec->step,
                rec->relax_growth.capped ? rec->relax_growth.residual : rec->relax_division.residual);
    return c;
}

/* ---- checkpoints ------------------------------------------------------------------------
 * A checkpoint holds everything a run has finished and the one clone in progress:
 *   /checkpoint/done/index    (kappa, clone, history length) of every finished clone
 *   /checkpoint/done/records  their histories, in index order, with a length and checksum
 *   /checkpoint/sim           the clone in progress of a single-clone run (fol_sim blob),
 *                             attribute kappa_index
 *   /checkpoint/frames        (kappa, clone, step) of every frame so far, the frames
 *                             themselves where a result keeps them (/cells/...)
 * Clones of an ensemble are independent and deterministic, so a resumed ensemble runs
 * only the clones not in the index and ends bit for bit where an uninterrupted one does. */

#define HIST_MAGIC "FOLHIST1"

/* The finished clones (every kappa_result slot with a history) as index and blob. */
static int write_done(run_ctx *x, fol_h5 *h, fol_error *err)
{
    const fol_params *p = x->p;
    size_t count = 0, records = 0;
    for (int ki = 0; ki < p->cells.n_kappa; ki++)
        for (int ci = 0; ci < x->kr[ki].n_clones; ci++)
            if (x->kr[ki].hist[ci]) {
                count++;
                records += x->kr[ki].len[ci];
            }
    size_t rs = sizeof(fol_step_record), head = 8 + 2 * sizeof(uint64_t);
    size_t bytes = head + records * rs + sizeof(uint64_t);
    int64_t *index = malloc((3 * count + 1) * sizeof *index);
    uint8_t *blob = malloc(bytes);
    if (!index || !blob) {
        free(index);
        free(blob);
        return fol_error_set(err, FOL_ENOMEM, "out of memory writing a checkpoint");
    }
    memcpy(blob, HIST_MAGIC, 8);
    uint64_t u = rs;
    memcpy(blob + 8, &u, sizeof u);
    u = records;
    memcpy(blob + 8 + sizeof u, &u, sizeof u);
    size_t at = head, k = 0;
    for (int ki = 0; ki < p->cells.n_kappa; ki++)
        for (int ci = 0; ci < x->kr[ki].n_clones; ci++)
            if (x->kr[ki].hist[ci]) {
                size_t n = x->kr[ki].len[ci];
                index[3 * k] = ki;
                index[3 * k + 1] = ci;
                index[3 * k + 2] = (int64_t)n;
                k++;
                memcpy(blob + at, x->kr[ki].hist[ci], n * rs);
                at += n * rs;
            }
    u = fol_fnv1a(FOL_FNV_INIT, blob, at);
    memcpy(blob + at, &u, sizeof u);
    size_t dims[2] = {count, 3};
    int rc = fol_h5_group(h, "/checkpoint/done", err);
    if (!rc) rc = fol_h5_write_i64(h, CKPT_DONE_INDEX, index, 2, dims, err);
    if (!rc) rc = fol_h5_write_u8(h, CKPT_DONE_RECORDS, blob, bytes, err);
    free(index);
    free(blob);
    return rc;
}

/* Inverse of write_done, into x->kr (every slot checked before it is filled). */
static int read_done(run_ctx *x, fol_h5 *h, fol_error *err)
{
    int64_t *index = NULL;
    uint8_t *blob = NULL;
    size_t ni = 0, bytes = 0;
    int rc = fol_h5_read_array(h, CKPT_DONE_INDEX, 'l', (void **)&index, &ni, err);
    if (!rc) rc = fol_h5_read_u8(h, CKPT_DONE_RECORDS, &blob, &bytes, err);
    size_t rs = sizeof(fol_step_record), head = 8 + 2 * sizeof(uint64_t);
    uint64_t u[2], sum;
    if (!rc && (ni % 3 || bytes < head + sizeof sum || memcmp(blob, HIST_MAGIC, 8)))
        rc = fol_error_set(err, FOL_EINPUT, "%s: the finished clones' histories are truncated or corrupted", h->path);
    if (!rc) {
        memcpy(u, blob + 8, sizeof u);
        memcpy(&sum, blob + bytes - sizeof sum, sizeof sum);
        if (u[0] != rs || u[1] > (bytes - head) / rs || head + u[1] * rs + sizeof sum != bytes)
            rc = fol_error_set(err, FOL_EINPUT, "%s: the finished clones' histories have the wrong size (written by another build?)",
                               h->path);
        else if (fol_fnv1a(FOL_FNV_INIT, blob, bytes - sizeof sum) != sum)
            rc = fol_error_set(err, FOL_EINPUT, "%s: the finished clones' histories fail their checksum (corrupted)", h->path);
    }
    size_t at = head, total = 0;
    for (size_t k = 0; !rc && k < ni / 3; k++) {
        int64_t ki = index[3 * k], ci = index[3 * k + 1], n = index[3 * k + 2];
        if (ki < 0 || ki >= x->p->cells.n_kappa || ci < 0 || ci >= x->kr[ki].n_clones || n < 1 ||
            (uint64_t)n > u[1] - total || x->kr[ki].hist[ci]) {
            rc = fol_error_set(err, FOL_EINPUT, "%s: finished clone %zu (kappa %lld, clone %lld, %lld records) does not fit the scene",
                               h->path, k, (long long)ki, (long long)ci, (long long)n);
            break;
        }
        fol_step_record *hist = malloc((size_t)n * rs);
        if (!hist) {
            rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
            break;
        }
        memcpy(hist, blob + at, (size_t)n * rs);
        at += (size_t)n * rs;
        total += (size_t)n;
        x->kr[ki].hist[ci] = hist;
        x->kr[ki].len[ci] = (size_t)n;
    }
    if (!rc && total != u[1])
        rc = fol_error_set(err, FOL_EINPUT, "%s: the finished clones' index and histories disagree", h->path);
    free(index);
    free(blob);
    return rc;
}

/* Write the checkpoint: finished clones, frames and (s non-NULL) the clone in progress. */
static int checkpoint(run_ctx *x, const fol_sim *s, int ki, fol_error *err)
{
    void *blob = NULL;
    size_t len = 0;
    int rc = s ? fol_sim_serialize(s, &blob, &len, err) : FOL_OK;
    if (rc)
        return rc;
    fol_h5 h;
    rc = fol_h5_create(&h, x->ckpt_path, err);
    if (!rc) rc = write_provenance(x, &h, "checkpoint", err);
    if (!rc) rc = fol_h5_group(&h, "/checkpoint", err);
    if (!rc && s) rc = fol_h5_write_u8(&h, CKPT_SIM, blob, len, err);
    if (!rc && s) rc = fol_h5_attr_i64(&h, CKPT_SIM, "kappa_index", ki, err);
    if (!rc) rc = write_done(x, &h, err);
    if (!rc) {
        int64_t *list = malloc((3 * x->frames.n + 1) * sizeof *list);
        if (!list)
            rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
        for (size_t i = 0; list && i < x->frames.n; i++) {
            list[3 * i] = x->frames.v[i].kappa_index;
            list[3 * i + 1] = x->frames.v[i].clone_index;
            list[3 * i + 2] = x->frames.v[i].step;
        }
        size_t dims[2] = {x->frames.n, 3};
        if (list)
            rc = fol_h5_write_i64(&h, CKPT_FRAMES, list, 2, dims, err);
        free(list);
    }
    if (!rc) rc = write_frames(&h, &x->frames, err);
    free(blob);
    if (!rc)
        rc = fol_h5_commit(&h, err);
    else
        fol_h5_abort(&h);
    x->last_ckpt = fol_wall_seconds();
    if (rc)
        return fol_error_prefix(err, "checkpoint not written (the previous one is kept): ");
    snprintf(x->sum->checkpoint, sizeof x->sum->checkpoint, "%s", x->ckpt_path);
    return FOL_OK;
}

static int checkpoint_due(const run_ctx *x)
{
    return x->p->out.checkpoint_min > 0 && fol_wall_seconds() - x->last_ckpt > 60 * x->p->out.checkpoint_min;
}

/* For a checkpoint, what it holds in a run's terms: finished clones per kappa and
 * whether a clone is in progress; as text lines, or (json) as `, "checkpoint": {...}`
 * to close the object of fol_h5_summary. */
/* One kappa's quality group: the flagged clones, one line (or JSON object) each. */
static void describe_quality_kappa(fol_h5 *h, int ki, FILE *f, int json)
{
    char g[96], path[160];
    snprintf(g, sizeof g, "/cells/kappa_%d", ki);
    static const char *const names[] = {"flags", "detached", "lost_markers", "capped", "max_move_step"};
    int32_t *v[5] = {0};
    double *move = NULL, kappa = NAN, excluded = -1.0;
    size_t n = 0, m;
    int ok = 1;
    for (int i = 0; i < 5; i++) {
        snprintf(path, sizeof path, "%s/quality/%s", g, names[i]);
        ok &= !fol_h5_read_array(h, path, 'i', (void **)&v[i], &m, NULL) && (i == 0 || m == n);
        if (i == 0)
            n = m;
    }
    snprintf(path, sizeof path, "%s/quality/max_move", g);
    ok &= !fol_h5_read_array(h, path, 'd', (void **)&move, &m, NULL) && m == n;
    fol_h5_read_attr_f64(h, g, "kappa", &kappa, NULL);
    snprintf(path, sizeof path, "/fit/kappa_%d", ki);
    if (fol_h5_exists(h, path))
        fol_h5_read_attr_f64(h, path, "clones_excluded", &excluded, NULL);
    if (ok) {
        int flagged = 0, by[FOL_QUALITY_NFLAGS] = {0};
        for (size_t c = 0; c < n; c++) {
            flagged += v[0][c] != 0;
            for (int i = 0; i < FOL_QUALITY_NFLAGS; i++)
                by[i] += (v[0][c] >> i) & 1;
        }
        if (json) {
            fprintf(f, "%s{\"kappa_index\": %d, \"kappa\": %.10g, \"clones\": %zu, \"flagged\": %d", ki ? ", " : "",
                    ki, kappa, n, flagged);
            for (int i = 0; i < FOL_QUALITY_NFLAGS; i++)
                fprintf(f, ", \"%s\": %d", fol_quality_flag_name(i), by[i]);
            if (excluded >= 0)
                fprintf(f, ", \"excluded_from_fit\": %.0f", excluded);
            fputs(", \"flagged_clones\": [", f);
        } else {
            fprintf(f, "  kappa %g: %zu clones, %d flagged", kappa, n, flagged);
            for (int i = 0, k = 0; i < FOL_QUALITY_NFLAGS; i++)
                if (by[i])
                    fprintf(f, "%s%s %d", k++ ? ", " : " (", fol_quality_flag_name(i), by[i]);
            fputs(flagged ? ")" : "", f);
            if (excluded >= 0)
                fprintf(f, "; left out of F: %.0f", excluded);
            fputc('\n', f);
        }
        for (size_t c = 0, k = 0; c < n; c++) {
            if (!v[0][c])
                continue;
            if (json) {
                fprintf(f, "%s{\"clone\": %zu, \"flags\": [", k++ ? ", " : "", c);
                for (int i = 0, q = 0; i < FOL_QUALITY_NFLAGS; i++)
                    if ((v[0][c] >> i) & 1)
                        fprintf(f, "%s\"%s\"", q++ ? ", " : "", fol_quality_flag_name(i));
                fprintf(f, "], \"detached\": %d, \"lost_markers\": %d, \"capped\": %d, \"max_move_r0\": %.4g, "
                        "\"max_move_step\": %d}", v[1][c], v[2][c], v[3][c], move[c], v[4][c]);
            } else {
                fprintf(f, "    clone %zu: detached cells %d, lost markers %d, capped relaxations %d, largest move "
                        "%.3g r0 (step %d)\n", c, v[1][c], v[2][c], v[3][c], move[c], v[4][c]);
            }
        }
        if (json)
            fputs("]}", f);
    }
    for (int i = 0; i < 5; i++)
        free(v[i]);
    free(move);
}

void fol_run_describe_quality(const char *path, FILE *f, int json)
{
    fol_h5 h;
    if (fol_h5_open_read(&h, path, NULL))
        return;
    char g[64];
    snprintf(g, sizeof g, "/cells/kappa_0/quality");
    if (fol_h5_exists(&h, g)) {
        fputs(json ? ", \"quality\": [" : "quality (doc/validity.md):\n", f);
        for (int ki = 0;; ki++) {
            snprintf(g, sizeof g, "/cells/kappa_%d/quality", ki);
            if (!fol_h5_exists(&h, g))
                break;
            describe_quality_kappa(&h, ki, f, json);
        }
        if (json)
            fputs("]", f);
    }
    fol_h5_close(&h);
}

void fol_run_describe_checkpoint(const char *path, FILE *f, int json)
{
    fol_h5 h;
    if (fol_h5_open_read(&h, path, NULL))
        return;
    char *kind = NULL;
    if (fol_h5_read_attr_text(&h, "/", "kind", &kind, NULL) || strcmp(kind, "checkpoint")) {
        free(kind);
        fol_h5_close(&h);
        return;
    }
    int64_t *index = NULL;
    size_t n = 0;
    int readable = !fol_h5_read_array(&h, CKPT_DONE_INDEX, 'l', (void **)&index, &n, NULL) && n % 3 == 0;
    int in_progress = fol_h5_exists(&h, CKPT_SIM);
    fputs(json ? ", \"checkpoint\": {\"finished_clones\": " : "checkpoint:\n  finished clones  ", f);
    if (!readable) {
        fputs(json ? "null" : "(unreadable)\n", f);
    } else {
        fprintf(f, "%zu%s", n / 3, json ? ", \"finished_by_kappa_index\": {" : "");
        /* counts per kappa index, in the order the index lists them (kappa ascending) */
        for (size_t k = 0; k < n / 3;) {
            size_t m = k;
            while (m < n / 3 && index[3 * m] == index[3 * k])
                m++;
            fprintf(f, json ? "%s\"%lld\": %zu" : "%skappa_%lld: %zu", k ? ", " : json ? "" : " (",
                    (long long)index[3 * k], m - k);
            k = m;
        }
        fputs(json ? "}" : n ? ")\n" : "\n", f);
    }
    if (json)
        fprintf(f, ", \"in_progress\": %s", in_progress ? "true" : "false");
    else
        fprintf(f, "  in progress      %s\n", in_progress ? "one clone (/checkpoint/sim)" : "none");
    size_t l = strlen(path);
    if (l > 5 && !strcmp(path + l - 5, ".ckpt")) {
        if (json) {
            char cmd[4200];
            snprintf(cmd, sizeof cmd, "folia run --resume %.*s", (int)(l - 5), path);
            fputs(", \"resume\": ", f);
            fol_json_string(f, cmd);
        } else
            fprintf(f, "  continue with    folia run --resume %.*s\n", (int)(l - 5), path);
    }
    if (json)
        fputs("}", f);
    free(index);
    free(kind);
    fol_h5_close(&h);
}

/* Progress measure of a single clone: cells towards the stop target, else steps. */
static double clone_target(const fol_params *p, size_t n0)
{
    double t = 0;
    if (p->cells.stop_cells > 0)
        t = (double)p->cells.stop_cells;
    if (p->cells.stop_factor > 0 && (t == 0 || p->cells.stop_factor * (double)n0 < t))
        t = p->cells.stop_factor * (double)n0;
    return t;
}

/* One clone, stepped here so it can write frames, checkpoint and stop on a signal. */
static int run_single(run_ctx *x, int ki, fol_sim *s, fol_error *err)
{
    const fol_params *p = x->p;
    int rc = FOL_OK;
    int resumed = s != NULL; /* its frames so far came with the checkpoint */
    if (!s) {
        rc = fol_sim_create(&s, p, ki, 0, err);
        if (rc)
            return rc;
    }
    x->sum->clones_run++;
    const fol_clone *c = fol_sim_clone(s);
    size_t n0 = fol_sim_history(s)[0].cells;
    double target = clone_target(p, n0);
    fol_progress pr;
    char label[64];
    snprintf(label, sizeof label, "kappa %g", p->cells.kappa[ki]);
    /* Counted in cells: a growing clone's cumulative work (cell-steps) is nearly
     * proportional to its cell count, so cells per second keeps the ETA honest; in
     * doublings it fell short by about the factor still to grow. */
    double origin = (double)n0; /* progress counts the cells added since the start */
    fol_progress_start(&pr, x->o->progress, label, target > 0 ? target - origin : p->cells.max_steps,
                       target > 0 ? "cells added" : "steps");
    pr.base = target > 0 ? (double)c->n - origin : (double)(fol_sim_history_len(s) - 1);
    if (!resumed && p->out.frame_every > 0)
        rc = frame_add(x, ki, 0, 0, c, err);
    while (!rc && !fol_sim_finished(s)) {
        if (x->o->stop && *x->o->stop) {
            rc = checkpoint(x, s, ki, err);
            if (!rc)
                rc = fol_error_set(err, FOL_EINTERRUPT, "interrupted at step %zu; checkpoint written to %s (continue with --resume)",
                                   fol_sim_history_len(s) - 1, x->ckpt_path);
            break;
        }
        fol_step_record rec;
        rc = fol_sim_step(s, &rec, err);
        if (rc)
            break;
        x->sum->warnings += count_capped(x, ki, 0, &rec);
        if (p->out.frame_every > 0 && rec.step % p->out.frame_every == 0)
            rc = frame_add(x, ki, 0, rec.step, fol_sim_clone(s), err);
        fol_progress_update(&pr, target > 0 ? (double)rec.cells - origin : rec.step);
        if (!rc && checkpoint_due(x))
            rc = checkpoint(x, s, ki, err);
    }
    if (!rc) {
        fol_progress_finish(&pr, target > 0 ? (double)fol_sim_clone(s)->n - origin : fol_sim_history_len(s) - 1);
        int last = (int)fol_sim_history_len(s) - 1;
        if (p->out.final_frame && !(p->out.frame_every > 0 && last % p->out.frame_every == 0))
            rc = frame_add(x, ki, 0, last, fol_sim_clone(s), err);
    }
    if (!rc)
        rc = keep_history(&x->kr[ki], 0, s, err);
    fol_sim_destroy(s);
    return rc;
}

typedef struct hook_ctx {
    run_ctx *x;
    int ki;
    fol_progress *pr;
    int done;
    int rc;
    fol_error err;
} hook_ctx;

static void on_clone_done(void *ctx, int ci, const fol_sim *s)
{
    hook_ctx *hc = ctx;
    run_ctx *x = hc->x;
    const fol_step_record *h = fol_sim_history(s);
    size_t n = fol_sim_history_len(s);
    for (size_t i = 1; i < n; i++)
        x->sum->warnings += count_capped(x, hc->ki, ci, &h[i]);
    if (!hc->rc && x->p->out.final_frame)
        hc->rc = frame_add(x, hc->ki, ci, (int)n - 1, fol_sim_clone(s), &hc->err);
    /* kept now, so a checkpoint (periodic, or on a signal) holds every finished clone */
    if (!hc->rc)
        hc->rc = keep_history(&x->kr[hc->ki], ci, s, &hc->err);
    if (!hc->rc && checkpoint_due(x))
        hc->rc = checkpoint(x, NULL, hc->ki, &hc->err);
    fol_progress_update(hc->pr, ++hc->done);
}

static int frame_order(const void *a, const void *b)
{
    const frame *fa = a, *fb = b;
    if (fa->kappa_index != fb->kappa_index)
        return fa->kappa_index - fb->kappa_index;
    if (fa->clone_index != fb->clone_index)
        return fa->clone_index - fb->clone_index;
    return fa->step - fb->step;
}

static int run_ensemble(run_ctx *x, int ki, fol_error *err)
{
    kappa_result *r = &x->kr[ki];
    fol_progress pr;
    char label[64];
    snprintf(label, sizeof label, "kappa %g", x->p->cells.kappa[ki]);
    fol_progress_start(&pr, x->o->progress, label, r->n_clones, "clones");
    int before = clones_done(r); /* finished before a checkpoint */
    pr.base = before;
    hook_ctx hc = {x, ki, &pr, before, FOL_OK, {0}};
    fol_ensemble_hooks hooks = {.ctx = &hc, .stop = x->o->stop, .on_clone_done = on_clone_done, .on_progress = NULL,
                                .have = (const fol_step_record *const *)r->hist, .have_len = r->len};
    fol_ensemble ens;
    int rc = fol_ensemble_run(x->p, ki, &hooks, &ens, err);
    x->sum->clones_run += r->n_clones - before;
    if (!rc && hc.rc)
        rc = fol_error_set(err, hc.rc, "%s", hc.err.msg);
    if (rc == FOL_EINTERRUPT) {
        int done = clones_done(r);
        fol_error ce;
        int crc = checkpoint(x, NULL, ki, &ce);
        rc = crc ? fol_error_set(err, crc, "interrupted (kappa %g, %d of %d clones finished); %s", x->p->cells.kappa[ki],
                                 done, r->n_clones, ce.msg)
                 : fol_error_set(err, FOL_EINTERRUPT,
                                 "interrupted (kappa %g, %d of %d clones finished); checkpoint written to %s (continue with --resume)",
                                 x->p->cells.kappa[ki], done, r->n_clones, x->ckpt_path);
    }
    for (int ci = 0; !rc && ci < r->n_clones; ci++) {
        if (r->hist[ci]) /* kept when it finished, or from the checkpoint */
            continue;
        r->len[ci] = ens.len[ci];
        r->hist[ci] = malloc((ens.len[ci] ? ens.len[ci] : 1) * sizeof(fol_step_record));
        if (!r->hist[ci])
            rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
        else
            memcpy(r->hist[ci], ens.hist[ci], ens.len[ci] * sizeof(fol_step_record));
    }
    if (!rc)
        fol_progress_finish(&pr, r->n_clones);
    fol_ensemble_free(&ens);
    /* clones finish in any order; frames are written in (kappa, clone, step) order */
    qsort(x->frames.v, x->frames.n, sizeof(frame), frame_order);
    return rc;
}

/* Per-clone series, concatenated over the clones of one kappa (column `clone`). */
static int write_series(fol_h5 *h, const run_ctx *x, int ki, fol_error *err)
{
    const kappa_result *r = &x->kr[ki];
    size_t total = 0;
    for (int c = 0; c < r->n_clones; c++)
        total += r->len[c];
    int fit = x->p->stages & FOL_STAGE_FIT;
    int32_t *clone = malloc(total * sizeof *clone + 1), *step = malloc(total * sizeof *step + 1);
    int32_t *div = malloc(total * sizeof *div + 1), *iters = malloc(2 * total * sizeof *iters + 1);
    int32_t *capped = malloc(2 * total * sizeof *capped + 1);
    int32_t *unb = malloc(2 * total * sizeof *unb + 1), *rem = malloc(2 * total * sizeof *rem + 1);
    double *move = malloc(2 * total * sizeof *move + 1);
    int64_t *cells = malloc(total * sizeof *cells + 1), *offs = malloc((r->n_clones + 1) * sizeof *offs);
    double *dcn = malloc(total * sizeof *dcn + 1), *mm = malloc(total * sizeof *mm + 1);
    double *res = malloc(2 * total * sizeof *res + 1), *F = malloc(9 * total * sizeof *F + 1);
    double *det = malloc(total * sizeof *det + 1), *cond = malloc(total * sizeof *cond + 1);
    int rc = FOL_OK;
    if (!clone || !step || !div || !iters || !capped || !unb || !rem || !move || !cells || !offs || !dcn || !mm || !res || !F || !det || !cond)
        rc = fol_error_set(err, FOL_ENOMEM, "out of memory writing series");
    size_t k = 0;
    int window = fol_dcn_window(&x->p->cells);
    for (int c = 0; !rc && c < r->n_clones; c++) {
        offs[c] = (int64_t)k;
        size_t k0 = k;
        for (size_t i = 0; i < r->len[c]; i++, k++) {
            const fol_step_record *s = &r->hist[c][i];
            clone[k] = c;
            step[k] = s->step;
            cells[k] = (int64_t)s->cells;
            div[k] = s->divisions;
            dcn[k] = s->dcn;
            iters[2 * k] = s->relax_growth.iterations;
            iters[2 * k + 1] = s->relax_division.iterations;
            res[2 * k] = s->relax_growth.residual;
            res[2 * k + 1] = s->relax_division.residual;
            capped[2 * k] = s->relax_growth.capped;
            capped[2 * k + 1] = s->relax_division.capped;
            rem[2 * k] = s->relax_growth.remasses;
            rem[2 * k + 1] = s->relax_division.remasses;
            unb[2 * k] = s->relax_growth.unbonded;
            unb[2 * k + 1] = s->relax_division.unbonded;
            move[2 * k] = s->relax_growth.max_move / x->p->mech.r0;
            move[2 * k + 1] = s->relax_division.max_move / x->p->mech.r0;
            memcpy(F + 9 * k, s->F, sizeof s->F);
            det[k] = s->detF;
            cond[k] = s->fit_cond;
        }
        rc = fol_dcn_moving_max(dcn + k0, r->len[c], window, mm + k0, err);
    }
    offs[r->n_clones] = (int64_t)k;
    char g[128], path[192];
    snprintf(g, sizeof g, "/cells/kappa_%d/series", ki);
    size_t d2[2] = {total, 2}, d9[2] = {total, 9}, no = (size_t)r->n_clones + 1;
#define W(kind, name, data, rank, dims) \
    if (!rc) { snprintf(path, sizeof path, "%s/%s", g, name); rc = fol_h5_write_##kind(h, path, data, rank, dims, err); }
    W(i32, "clone", clone, 1, &total)
    W(i64, "offsets", offs, 1, &no)
    W(i32, "step", step, 1, &total)
    W(i64, "cells", cells, 1, &total)
    W(i32, "divisions", div, 1, &total)
    W(f64, "dcn", dcn, 1, &total)
    W(f64, "dcn_moving_max", mm, 1, &total)
    W(i32, "relax_iterations", iters, 2, d2)
    W(f64, "relax_residual", res, 2, d2)
    W(i32, "relax_capped", capped, 2, d2)
    W(i32, "relax_unbonded", unb, 2, d2)
    W(i32, "relax_mass_updates", rem, 2, d2)
    W(f64, "relax_max_move", move, 2, d2)
    if (fit) {
        W(f64, "F", F, 2, d9)
        W(f64, "detF", det, 1, &total)
        W(f64, "fit_condition", cond, 1, &total)
    }
#undef W
    if (!rc)
        rc = fol_h5_attr_i64(h, g, "dcn_window", window, err);
    free(clone); free(step); free(div); free(iters); free(capped); free(unb); free(rem); free(move);
    free(cells); free(offs);
    free(dcn); free(mm); free(res); free(F); free(det); free(cond);
    return rc;
}

/* ---- clone quality (folia/quality.h) -------------------------------------------------------- */

static int compute_quality(run_ctx *x, fol_error *err)
{
    double max_move = x->p->relax.max_move * x->p->mech.r0;
    for (int ki = 0; ki < x->p->cells.n_kappa; ki++) {
        kappa_result *r = &x->kr[ki];
        r->quality = malloc((size_t)r->n_clones * sizeof *r->quality);
        if (!r->quality)
            return fol_error_set(err, FOL_ENOMEM, "out of memory for %d clones' quality", r->n_clones);
        for (int c = 0; c < r->n_clones; c++) {
            fol_clone_quality *q = &r->quality[c];
            fol_clone_quality_of(r->hist[c], r->len[c], max_move, q);
            r->n_flagged += q->flags != 0;
            for (int i = 0; i < FOL_QUALITY_NFLAGS; i++)
                r->flagged[i] += (q->flags >> i) & 1u;
        }
    }
    return FOL_OK;
}

/* "detached 3, capped 1" for the flags with clones */
static void flag_counts(const kappa_result *r, char *buf, size_t len)
{
    size_t k = 0;
    buf[0] = 0;
    for (int i = 0; i < FOL_QUALITY_NFLAGS && k < len; i++)
        if (r->flagged[i])
            k += (size_t)snprintf(buf + k, len - k, "%s%s %d", k ? ", " : "", fol_quality_flag_name(i),
                                  r->flagged[i]);
}

static int write_quality(fol_h5 *h, const run_ctx *x, int ki, fol_error *err)
{
    const kappa_result *r = &x->kr[ki];
    size_t nc = (size_t)r->n_clones;
    int32_t *iv = malloc(5 * nc * sizeof *iv + 1);
    double *mv = malloc(nc * sizeof *mv + 1);
    int rc = !iv || !mv ? fol_error_set(err, FOL_ENOMEM, "out of memory writing clone quality") : FOL_OK;
    for (size_t c = 0; !rc && c < nc; c++) {
        const fol_clone_quality *q = &r->quality[c];
        iv[c] = (int32_t)q->flags;
        iv[nc + c] = q->detached;
        iv[2 * nc + c] = q->lost_markers;
        iv[3 * nc + c] = q->capped;
        iv[4 * nc + c] = q->max_move_step;
        mv[c] = q->max_move / x->p->mech.r0;
    }
    char g[128], path[192];
    snprintf(g, sizeof g, "/cells/kappa_%d/quality", ki);
    if (!rc) rc = fol_h5_group(h, g, err);
#define W(kind, name, data)     if (!rc) { snprintf(path, sizeof path, "%s/%s", g, name); rc = fol_h5_write_##kind(h, path, data, 1, &nc, err); }
    W(i32, "flags", iv)
    W(i32, "detached", iv + nc)
    W(i32, "lost_markers", iv + 2 * nc)
    W(i32, "capped", iv + 3 * nc)
    W(f64, "max_move", mv)
    W(i32, "max_move_step", iv + 4 * nc)
#undef W
    if (!rc) rc = fol_h5_attr_i64(h, g, "clones_flagged", r->n_flagged, err);
    for (int i = 0; !rc && i < FOL_QUALITY_NFLAGS; i++) {
        char name[64];
        snprintf(name, sizeof name, "clones_%s", fol_quality_flag_name(i));
        rc = fol_h5_attr_i64(h, g, name, r->flagged[i], err);
    }
    if (!rc)
        rc = fol_h5_attr_text(h, g, "definitions",
                              "flags: bit 0 detached (a cell without a bond at the end), bit 1 capped (a "
                              "relaxation reached relax.max_iter), bit 2 moved (a cell moved more than "
                              "relax.max_move r0 in one relaxation), bit 3 lost_marker (a fiducial marker "
                              "without a bond at the end); max_move in r0. See doc/validity.md.", err);
    free(iv);
    free(mv);
    return rc;
}

static int write_cells(fol_h5 *h, const run_ctx *x, fol_error *err)
{
    int rc = FOL_OK;
    for (int ki = 0; !rc && ki < x->p->cells.n_kappa; ki++) {
        const kappa_result *r = &x->kr[ki];
        char g[128];
        snprintf(g, sizeof g, "/cells/kappa_%d", ki);
        rc = fol_h5_group(h, g, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "kappa", x->p->cells.kappa[ki], err);
        if (!rc) rc = fol_h5_attr_i64(h, g, "clones", r->n_clones, err);
        if (!rc && x->p->out.series)
            rc = write_series(h, x, ki, err);
        if (!rc)
            rc = write_quality(h, x, ki, err);
        /* per-clone summary: always written (small) */
        int64_t *fc = malloc(r->n_clones * sizeof *fc + 1), *st = malloc(r->n_clones * sizeof *st + 1);
        int64_t *it = malloc(r->n_clones * sizeof *it + 1);
        if (!fc || !st || !it)
            rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
        for (int c = 0; !rc && c < r->n_clones; c++) {
            const fol_step_record *last = &r->hist[c][r->len[c] - 1];
            fc[c] = (int64_t)last->cells;
            st[c] = last->step;
            it[c] = 0;
            for (size_t i = 0; i < r->len[c]; i++)
                it[c] += r->hist[c][i].relax_growth.iterations + r->hist[c][i].relax_division.iterations;
        }
        size_t nc = (size_t)r->n_clones;
        char path[192];
        if (!rc) { snprintf(path, sizeof path, "%s/final_cells", g); rc = fol_h5_write_i64(h, path, fc, 1, &nc, err); }
        if (!rc) { snprintf(path, sizeof path, "%s/final_step", g); rc = fol_h5_write_i64(h, path, st, 1, &nc, err); }
        if (!rc) { snprintf(path, sizeof path, "%s/relax_iterations_total", g); rc = fol_h5_write_i64(h, path, it, 1, &nc, err); }
        free(fc); free(st); free(it);
    }
    if (!rc)
        rc = write_frames(h, &x->frames, err);
    if (!rc && x->frames.n)
        rc = fol_h5_attr_text(h, "/cells", "position_unit", "um", err);
    return rc;
}

/* ---- fit stage ------------------------------------------------------------------------------ */

static int compute_fit(run_ctx *x, fol_error *err)
{
    for (int ki = 0; ki < x->p->cells.n_kappa; ki++) {
        kappa_result *r = &x->kr[ki];
        double kappa = x->p->cells.kappa[ki];
        uint8_t *keep = malloc((size_t)r->n_clones + 1);
        if (!keep)
            return fol_error_set(err, FOL_ENOMEM, "out of memory");
        for (int c = 0; c < r->n_clones; c++)
            keep[c] = x->p->fit.keep_flagged || r->quality[c].flags == 0;
        char why[256];
        flag_counts(r, why, sizeof why);
        int excluded = x->p->fit.keep_flagged ? 0 : r->n_flagged;
        int rc = FOL_OK;
        if (excluded == r->n_clones)
            rc = fol_error_set(err, FOL_ENUMERIC,
                               "every clone (%d) has a quality flag (%s): no admissible clone for the F "
                               "statistics (doc/validity.md; [fit] keep_flagged = true keeps them)",
                               r->n_clones, why);
        if (!rc)
            rc = fol_ensemble_compute_stats(r->n_clones, (const fol_step_record *const *)r->hist, r->len,
                                            keep, &r->stats, err);
        free(keep);
        if (rc)
            return fol_error_prefix(err, "fit statistics for kappa %g: ", kappa);
        r->have_stats = 1;
        /* More than a small share left out can bias F: say so. */
        if (excluded > 0 && 20 * excluded > r->n_clones && x->o->progress) {
            fprintf(x->o->progress, "warning: kappa %g: %d of %d clones left out of the F statistics (%s); "
                    "see `folia info`\n", kappa, excluded, r->n_clones, why);
            x->sum->warnings++;
        }
    }
    return FOL_OK;
}

static int write_fit(fol_h5 *h, const run_ctx *x, fol_error *err)
{
    int rc = FOL_OK;
    char g[128], path[192];
    for (int ki = 0; !rc && ki < x->p->cells.n_kappa; ki++) {
        const fol_ensemble_stats *st = &x->kr[ki].stats;
        snprintf(g, sizeof g, "/fit/kappa_%d", ki);
        size_t n = st->n_steps, d9[2] = {n, 9}, nine = 9, six = 6, three = 3;
        int32_t *cnt = malloc(2 * n * sizeof *cnt + 1);
        if (!cnt)
            return fol_error_set(err, FOL_ENOMEM, "out of memory");
        for (size_t k = 0; k < n; k++) {
            cnt[k] = st->n_running[k];
            cnt[n + k] = st->n_valid[k];
        }
        rc = fol_h5_group(h, g, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "kappa", x->p->cells.kappa[ki], err);
        if (!rc) rc = fol_h5_attr_i64(h, g, "clones", st->n_clones, err);
        if (!rc) rc = fol_h5_attr_i64(h, g, "clones_with_final_F", st->n_final, err);
        if (!rc) rc = fol_h5_attr_i64(h, g, "clones_excluded", st->n_excluded, err);
        if (!rc) rc = fol_h5_attr_i64(h, g, "keep_flagged", x->p->fit.keep_flagged, err);
#define W(kind, name, data, rank, dims) \
    if (!rc) { snprintf(path, sizeof path, "%s/%s", g, name); rc = fol_h5_write_##kind(h, path, data, rank, dims, err); }
        W(f64, "F_mean", st->F_mean, 2, d9)
        W(f64, "F_std", st->F_std, 2, d9)
        W(f64, "detF_mean", st->detF_mean, 1, &n)
        W(f64, "detF_std", st->detF_std, 1, &n)
        W(i32, "n_running", cnt, 1, &n)
        W(i32, "n_valid", cnt + n, 1, &n)
        W(f64, "final_F_mean", st->final_F_mean, 1, &nine)
        W(f64, "final_F_std", st->final_F_std, 1, &nine)
        W(f64, "final_F_sem", st->final_F_sem, 1, &nine)
        W(f64, "offdiag_mean", st->offdiag_mean, 1, &six)
        W(f64, "offdiag_sem", st->offdiag_sem, 1, &six)
        W(f64, "eps", st->eps, 1, &three)
#undef W
        if (!rc) rc = fol_h5_attr_f64(h, g, "final_detF_mean", st->final_detF_mean, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "final_detF_std", st->final_detF_std, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "aniso_ratio", st->aniso_ratio, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "aniso_ratio_xz", st->aniso_ratio_xz, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "strain_ratio", st->strain_ratio, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "strain_ratio_xz", st->strain_ratio_xz, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "final_cells_mean", st->final_cells_mean, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "final_step_mean", st->final_step_mean, err);
        free(cnt);
    }
    if (!rc)
        rc = fol_h5_attr_text(h, "/fit", "definitions",
                              "aniso_ratio = (F_xx - 1)/(F_yy - 1) of the mean final F; eps_i = 1 - 1/F_ii; "
                              "strain_ratio = eps_xx/eps_yy (what the stability stage takes). Per-step rows: a clone "
                              "that has stopped holds its final value.", err);
    return rc;
}

/* ---- stability stage ---------------------------------------------------------------------- */

static int write_onsets(fol_h5 *h, const char *g, const fol_onset *on, size_t n, fol_error *err)
{
    double *v = malloc(6 * n * sizeof *v + 1);
    int32_t *mode = malloc(2 * n * sizeof *mode + 1);
    if (!v || !mode) {
        free(v); free(mode);
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    }
    for (size_t i = 0; i < n; i++) {
        v[i] = on[i].eps_xx; v[n + i] = on[i].eps_yy; v[2 * n + i] = on[i].lambda;
        v[3 * n + i] = on[i].eta; v[4 * n + i] = on[i].kh; v[5 * n + i] = on[i].rho_h;
        mode[i] = on[i].mode; mode[n + i] = on[i].tie;
    }
    static const char *names[] = {"eps_xx", "eps_yy", "lambda", "eta", "kh", "rho_h"};
    char path[192];
    int rc = fol_h5_group(h, g, err);
    for (int k = 0; !rc && k < 6; k++) {
        snprintf(path, sizeof path, "%s/%s", g, names[k]);
        rc = fol_h5_write_f64(h, path, v + k * n, 1, &n, err);
    }
    if (!rc) { snprintf(path, sizeof path, "%s/mode", g); rc = fol_h5_write_i32(h, path, mode, 1, &n, err); }
    if (!rc) { snprintf(path, sizeof path, "%s/tie", g); rc = fol_h5_write_i32(h, path, mode + n, 1, &n, err); }
    if (!rc) rc = fol_h5_attr_text(h, g, "mode_names", "0 = uniaxial-x1, 1 = uniaxial-x2, 2 = checkerboard, 3 = oblique", err);
    free(v);
    free(mode);
    return rc;
}

static int run_stability(run_ctx *x, fol_h5 *h, fol_error *err)
{
    const fol_stab_params *sp = &x->p->stab;
    int rc = fol_h5_group(h, "/stability", err);
    if (!rc) rc = fol_h5_attr_f64(h, "/stability", "mu_ratio", sp->mu_ratio, err);
    if (rc)
        return rc;
    if (sp->path == FOL_PATH_ETA || sp->path == FOL_PATH_RATIO) {
        fol_onset on;
        rc = fol_stability_onset(sp, sp->path, sp->path == FOL_PATH_ETA ? sp->eta : sp->eps_ratio, &on, err);
        if (!rc) rc = write_onsets(h, "/stability/onset", &on, 1, err);
        if (!rc && x->o->progress)
            fprintf(x->o->progress, "onset: eps_xx = %.6g, eps_yy = %.6g, kh = %.4g, rho h = %.4g, mode %s%s\n", on.eps_xx,
                    on.eps_yy, on.kh, on.rho_h, fol_mode_name(on.mode), on.tie ? " (tie)" : "");
        return rc;
    }
    if (sp->path == FOL_PATH_CURVE) {
        fol_onset *on = calloc((size_t)sp->points, sizeof *on);
        if (!on)
            return fol_error_set(err, FOL_ENOMEM, "out of memory");
        double t0 = fol_wall_seconds();
        rc = fol_stability_curve(sp, sp->points, on, err);
        if (!rc) rc = write_onsets(h, "/stability/curve", on, (size_t)sp->points, err);
        if (!rc && x->o->progress)
            fprintf(x->o->progress, "onset curve: %d points in %.3g s\n", sp->points, fol_wall_seconds() - t0);
        free(on);
        return rc;
    }
    /* path = fit: the equivalent compressive strain ratio of each kappa's ensemble */
    int nk = x->p->cells.n_kappa;
    fol_onset *on = calloc((size_t)nk, sizeof *on);
    double *ratio = malloc(nk * sizeof *ratio + 1);
    if (!on || !ratio) {
        free(on); free(ratio);
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    }
    for (int ki = 0; !rc && ki < nk; ki++) {
        ratio[ki] = x->kr[ki].stats.strain_ratio; /* eps_xx / eps_yy */
        if (!(ratio[ki] > 0) || !isfinite(ratio[ki])) {
            rc = fol_error_set(err, FOL_ENUMERIC, "kappa %g: the fit gives no usable strain ratio eps_xx/eps_yy (%g)",
                               x->p->cells.kappa[ki], ratio[ki]);
            break;
        }
        rc = fol_stability_onset(sp, FOL_PATH_RATIO, 1.0 / ratio[ki], &on[ki], err);
        if (rc)
            fol_error_prefix(err, "kappa %g: ", x->p->cells.kappa[ki]);
        else if (x->o->progress)
            fprintf(x->o->progress,
                    "kappa %g: eps_xx/eps_yy = %.4g -> first mode %s%s at eps_xx = %.4g (kh = %.3g, rho h = %.3g)%s\n",
                    x->p->cells.kappa[ki], ratio[ki], fol_mode_name(on[ki].mode), on[ki].tie ? " (tie)" : "",
                    on[ki].eps_xx, on[ki].kh, on[ki].rho_h,
                    on[ki].mode == FOL_MODE_UNIAXIAL_X1
                        ? ": wave vector along X1, the dominant expansion direction; folds run perpendicular to it"
                        : "");
    }
    size_t n = (size_t)nk;
    if (!rc) rc = write_onsets(h, "/stability/fit", on, n, err);
    if (!rc) rc = fol_h5_write_f64(h, "/stability/fit/strain_ratio", ratio, 1, &n, err);
    if (!rc) rc = fol_h5_write_f64(h, "/stability/fit/kappa", x->p->cells.kappa, 1, &n, err);
    free(on);
    free(ratio);
    return rc;
}

/* ---- planes stage (Fig 4) ------------------------------------------------------------------- */

/* Stream purpose of the division-plane statistics: beyond those of a clone run. */
#define PLANES_STREAM 4

static int run_planes(run_ctx *x, fol_h5 *h, fol_error *err)
{
    const fol_params *p = x->p;
    fol_plane_stats *st = malloc(sizeof *st);
    if (!st)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    int rc = fol_h5_group(h, "/planes", err);
    if (!rc) rc = fol_h5_attr_text(h, "/planes", "cuts", "sagittal (X1-X3), transverse (X1-X2), coronal (X2-X3)", err);
    if (!rc) rc = fol_h5_attr_text(h, "/planes", "classes", "horizontal [0, 30), oblique [30, 60), vertical [60, 90] degrees", err);
    for (int ki = 0; !rc && ki < p->cells.n_kappa; ki++) {
        fol_rng r;
        rc = fol_rng_init(&r, p->seed, ki, 0, PLANES_STREAM, err);
        if (!rc)
            rc = fol_plane_stats_sample(&r, p->cells.mu, p->cells.kappa[ki], p->cells.sampler, (size_t)p->planes.samples,
                                        p->planes.bins, st, err);
        if (rc)
            break;
        char g[64], path[128];
        snprintf(g, sizeof g, "/planes/kappa_%d", ki);
        size_t nb = (size_t)st->bins, d3[2] = {3, 3}, dh[2] = {3, nb}, three = 3;
        int64_t *hist = malloc(3 * nb * sizeof *hist), deg[3];
        if (!hist) {
            rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
            break;
        }
        for (int c = 0; c < 3; c++) {
            deg[c] = (int64_t)st->degenerate[c];
            for (size_t b = 0; b < nb; b++)
                hist[c * nb + b] = (int64_t)st->hist[c][b];
        }
        rc = fol_h5_group(h, g, err);
        if (!rc) rc = fol_h5_attr_f64(h, g, "kappa", p->cells.kappa[ki], err);
        if (!rc) rc = fol_h5_attr_i64(h, g, "samples", (int64_t)st->samples, err);
        if (!rc) { snprintf(path, sizeof path, "%s/fractions", g); rc = fol_h5_write_f64(h, path, &st->fractions[0][0], 2, d3, err); }
        if (!rc) { snprintf(path, sizeof path, "%s/stderr", g); rc = fol_h5_write_f64(h, path, &st->stderr_[0][0], 2, d3, err); }
        if (!rc) { snprintf(path, sizeof path, "%s/histogram", g); rc = fol_h5_write_i64(h, path, hist, 2, dh, err); }
        if (!rc) { snprintf(path, sizeof path, "%s/degenerate", g); rc = fol_h5_write_i64(h, path, deg, 1, &three, err); }
        free(hist);
        if (!rc && x->o->progress)
            for (int c = 0; c < 3; c++)
                fprintf(x->o->progress, "kappa %g %-10s horizontal %.3f  oblique %.3f  vertical %.3f  (+- %.3f)\n",
                        p->cells.kappa[ki], fol_cut_name(c), st->fractions[c][0], st->fractions[c][1], st->fractions[c][2],
                        st->stderr_[c][1]);
    }
    free(st);
    return rc;
}

/* ---- the run ------------------------------------------------------------------------------ */

double fol_run_memory_estimate(const fol_params *p, int threads)
{
    if (!(p->stages & FOL_STAGE_CELLS))
        return 64e6;
    double n0 = p->cells.initial == FOL_INIT_BLOCK ? pow(p->cells.block_n, 3) : 1;
    double n = 0;
    if (p->cells.stop_cells > 0)
        n = (double)p->cells.stop_cells;
    if (p->cells.stop_factor > 0 && (n == 0 || p->cells.stop_factor * n0 < n))
        n = p->cells.stop_factor * n0;
    if (n == 0) /* only the step cap: growth doubles every cell cycle at most */
        n = n0 * pow(2.0, fmin(60.0, p->cells.max_steps * p->cells.r_mean / (cbrt(2.0) - 1)));
    double concurrent = fmin((double)(threads > 0 ? threads : 1), (double)p->cells.clones);
    /* ~1 KB per cell for mechanics and the clone, plus buffered frames */
    double frames = p->out.frame_every > 0 ? fmin(p->cells.max_steps / p->out.frame_every + 1.0, 1e4) : 1;
    return 64e6 + concurrent * n * 1200.0 + frames * n * 60.0;
}

static void free_results(run_ctx *x)
{
    if (x->kr) {
        for (int ki = 0; ki < x->p->cells.n_kappa; ki++) {
            kappa_result *r = &x->kr[ki];
            for (int c = 0; c < r->n_clones && r->hist; c++)
                free(r->hist[c]);
            free(r->hist);
            free(r->len);
            free(r->quality);
            if (r->have_stats)
                fol_ensemble_stats_free(&r->stats);
        }
        free(x->kr);
    }
    frames_free(&x->frames);
}

static int load_checkpoint(run_ctx *x, fol_sim **s, int *ki, fol_error *err)
{
    fol_h5 h;
    int rc = fol_h5_open_read(&h, x->o->resume, err);
    if (rc)
        return fol_error_prefix(err, "cannot resume: ");
    char *kind = NULL, *version = NULL, *resolved = NULL;
    rc = fol_h5_read_attr_text(&h, "/", "kind", &kind, err);
    if (!rc && strcmp(kind, "checkpoint"))
        rc = fol_error_set(err, FOL_EINPUT, "%s: is a %s file, not a checkpoint", x->o->resume, kind);
    if (!rc) rc = fol_h5_read_attr_text(&h, "/", "folia_version", &version, err);
    if (!rc && strcmp(version, FOL_VERSION))
        rc = fol_error_set(err, FOL_EINPUT, "%s: checkpoint written by folia %s; this is folia %s", x->o->resume, version,
                           FOL_VERSION);
    if (!rc) rc = fol_h5_read_text(&h, "/scene/resolved", &resolved, err);
    if (!rc) {
        /* the same scene, except perhaps its stopping rules (raise a target, go on) */
        fol_scene saved;
        rc = fol_scene_parse(&saved, resolved, "the checkpoint's scene", NULL, 0, err);
        if (!rc) {
            rc = fol_scene_check_resume(&saved, x->sc, err);
            fol_scene_free(&saved);
        }
        if (rc)
            fol_error_prefix(err, "%s: ", x->o->resume);
    }
    uint8_t *blob = NULL;
    size_t len = 0;
    *ki = -1;
    if (!rc) rc = read_done(x, &h, err);
    if (!rc && fol_h5_exists(&h, CKPT_SIM)) { /* a single clone in progress */
        rc = fol_h5_read_u8(&h, CKPT_SIM, &blob, &len, err);
        if (!rc) rc = fol_sim_deserialize(s, x->p, blob, len, err);
        if (!rc) {
            *ki = fol_sim_kappa_index(*s);
            if (x->p->cells.clones != 1 || x->kr[*ki].hist[0])
                rc = fol_error_set(err, FOL_EINPUT, "%s: the clone in progress does not fit the scene (or finished already)",
                                   x->o->resume);
        }
    }
    if (!rc) rc = read_frames(x, &h, err);
    if (rc && *s) {
        fol_sim_destroy(*s);
        *s = NULL;
    }
    free(blob);
    free(kind);
    free(version);
    free(resolved);
    fol_h5_close(&h);
    if (rc)
        fol_error_prefix(err, "cannot resume: ");
    return rc ? (rc == FOL_EIO ? FOL_EINPUT : rc) : FOL_OK;
}

int fol_run(const fol_scene *sc, const fol_run_options *o, fol_run_summary *sum, fol_error *err)
{
    fol_run_summary local;
    if (!sum)
        sum = &local;
    memset(sum, 0, sizeof *sum);
    double t0 = fol_wall_seconds();
    if (o->threads > 0)
        omp_set_num_threads(o->threads);
    run_ctx x = {.sc = sc, .p = &sc->p, .o = o, .sum = sum, .threads = omp_get_max_threads()};
    snprintf(x.ckpt_path, sizeof x.ckpt_path, "%s.ckpt", o->output);
    const fol_params *p = &sc->p;
    /* temp files of earlier runs killed mid-write (never a live run's) */
    fol_remove_stale_temps(o->output);
    fol_remove_stale_temps(x.ckpt_path);

    double need = fol_run_memory_estimate(p, x.threads);
    double have = (double)sysconf(_SC_PHYS_PAGES) * (double)sysconf(_SC_PAGE_SIZE);
    if (have > 0 && need > 0.8 * have)
        return fol_error_set(err, FOL_ENOMEM, "%s: this run would need about %.3g GB of memory; the machine has %.3g GB. Lower [cells] stop_cells / stop_factor or clones.",
                             sc->path, need / 1e9, have / 1e9);
    if (o->resume && !(p->stages & FOL_STAGE_CELLS))
        return fol_error_set(err, FOL_EINPUT, "--resume: only runs with the cells stage checkpoint (this scene runs %s)",
                             "no clone");
    x.last_ckpt = fol_wall_seconds();

    int rc = FOL_OK;
    if (p->stages & FOL_STAGE_CELLS) {
        x.kr = calloc((size_t)p->cells.n_kappa, sizeof *x.kr);
        if (!x.kr)
            return fol_error_set(err, FOL_ENOMEM, "out of memory");
        for (int ki = 0; ki < p->cells.n_kappa && !rc; ki++) {
            kappa_result *r = &x.kr[ki];
            r->n_clones = p->cells.clones;
            r->len = calloc((size_t)r->n_clones, sizeof *r->len);
            r->hist = calloc((size_t)r->n_clones, sizeof *r->hist);
            if (!r->len || !r->hist)
                rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
        }
        fol_sim *resumed = NULL;
        int rki = -1;
        if (!rc && o->resume)
            rc = load_checkpoint(&x, &resumed, &rki, err);
        for (int ki = 0; ki < p->cells.n_kappa && !rc; ki++) {
            if (clones_done(&x.kr[ki]) == x.kr[ki].n_clones)
                continue; /* all finished before a checkpoint */
            if (p->cells.clones == 1) {
                rc = run_single(&x, ki, ki == rki ? resumed : NULL, err);
                if (ki == rki)
                    resumed = NULL; /* run_single took it */
            } else {
                rc = run_ensemble(&x, ki, err);
            }
        }
        fol_sim_destroy(resumed);
        if (!rc)
            rc = compute_quality(&x, err);
        if (!rc && (p->stages & FOL_STAGE_FIT))
            rc = compute_fit(&x, err);
    }
    fol_h5 h = {.file = -1};
    if (!rc)
        rc = fol_h5_create(&h, o->output, err);
    if (!rc) rc = write_provenance(&x, &h, "result", err);
    if (!rc && (p->stages & FOL_STAGE_CELLS)) rc = write_cells(&h, &x, err);
    if (!rc && (p->stages & FOL_STAGE_FIT)) rc = write_fit(&h, &x, err);
    if (!rc && (p->stages & FOL_STAGE_STABILITY)) rc = run_stability(&x, &h, err);
    if (!rc && (p->stages & FOL_STAGE_PLANES)) rc = run_planes(&x, &h, err);
    sum->seconds = fol_wall_seconds() - t0;
    if (!rc) rc = fol_h5_attr_f64(&h, "/", "wall_seconds", sum->seconds, err);
    if (!rc) rc = fol_h5_attr_i64(&h, "/", "warnings", sum->warnings, err);
    if (!rc)
        rc = fol_h5_commit(&h, err);
    else
        fol_h5_abort(&h);
    if (!rc)
        rc = write_xdmf(&x, err);
    if (!rc) { /* finished: a checkpoint of this output is obsolete */
        unlink(x.ckpt_path);
        sum->checkpoint[0] = '\0';
    }
    free_results(&x);
    return rc;
}
