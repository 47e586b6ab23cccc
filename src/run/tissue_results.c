/* tissue_results: what the tissue stage leaves: its points' /tissue group in the result
 * (and /checkpoint/tissue in a checkpoint, read back on resume), the XDMF sidecars of their
 * control nets and post-buckling frames (doc/results.md). */
#include "run/tissue_results.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "folia/stability.h"

#include "run/run_state.h"
#include "tissue/tissue_record.h"

/* the checkpoint's point in progress (doc/results.md) */
#define IN_PROGRESS "/checkpoint/tissue/in_progress"

void fol_tissue_results_free(tissue_results *t)
{
    for (int i = 0; t->field && i < t->n; i++)
        fol_tissue_field_free(&t->field[i]);
    for (int i = 0; t->post && i < t->n; i++) {
        free(t->post[i].steps);
        free(t->post[i].X);
        free(t->post[i].x);
    }
    tissue_snapshot_free(&t->resume);
    free(t->resume_steps);
    free(t->pt);
    free(t->res);
    free(t->field);
    free(t->post);
    free(t->done);
    memset(t, 0, sizeof *t);
}

/* "case 1 (film-growth, e3 growth), eps_ratio 0.5" and the like *//* ---- the checkpoint's finished points ------------------------------------------------------ */

static int read_field(fol_h5 *h, const char *g, fol_tissue_field *f, fol_error *err)
{
    double n[3];
    char path[192];
    static const char *names[] = {"X", "u", "x", "mode"};
    double **dst[] = {&f->X, &f->u, &f->x, &f->mode};
    int rc = FOL_OK;
    for (int i = 0; !rc && i < 3; i++)
        rc = fol_h5_read_attr_f64(h, g, i == 0 ? "n1" : i == 1 ? "n2" : "n3", &n[i], err);
    if (rc)
        return rc;
    f->n1 = (int)n[0], f->n2 = (int)n[1], f->n3 = (int)n[2];
    for (int i = 0; !rc && i < 4; i++) {
        size_t m = 0;
        snprintf(path, sizeof path, "%s/%s", g, names[i]);
        rc = fol_h5_read_array(h, path, 'd', (void **)dst[i], &m, err);
        if (!rc && m != 3 * (size_t)(f->n1 * f->n2 * f->n3))
            rc = fol_error_set(err, FOL_EINPUT, "%s: %s has %zu numbers, not 3 per control point", h->path, path, m);
    }
    return rc;
}

/* a checkpoint's point_I/post group back into pp (the steps table and the frames) */
static int read_post(fol_h5 *h, const char *g, tissue_post *pp, fol_error *err)
{
    double s1 = 0, s2 = 1, s3 = 0, *col[5] = {0};
    int32_t *icol[2] = {0};
    static const char *dn[] = {"t", "factor", "amplitude", "alignment", "g"}, *in[] = {"newton_its", "n_neg"};
    size_t n = 0, m = 0;
    char path[192];
    int rc = fol_h5_read_attr_f64(h, g, "s1", &s1, err);
    if (!rc) rc = fol_h5_read_attr_f64(h, g, "s3", &s3, err);
    fol_error e2;
    if (!rc && fol_h5_read_attr_f64(h, g, "s2", &s2, &e2)) /* a plane-strain record from before 3-D frames */
        s2 = 1;
    for (int c = 0; !rc && c < 5; c++) {
        snprintf(path, sizeof path, "%s/%s", g, dn[c]);
        rc = fol_h5_read_array(h, path, 'd', (void **)&col[c], c ? &m : &n, err);
        if (!rc && c && m != (c == 4 ? 3 * n : n))
            rc = fol_error_set(err, FOL_EINPUT, "%s: %s has %zu numbers for %zu steps", h->path, path, m, n);
    }
    for (int c = 0; !rc && c < 2; c++) {
        snprintf(path, sizeof path, "%s/%s", g, in[c]);
        rc = fol_h5_read_array(h, path, 'i', (void **)&icol[c], &m, err);
        if (!rc && m != n)
            rc = fol_error_set(err, FOL_EINPUT, "%s: %s has %zu numbers for %zu steps", h->path, path, m, n);
    }
    const size_t ns = (size_t)s1 * (size_t)s2 * (size_t)s3;
    pp->s1 = (int)s1, pp->s2 = (int)s2, pp->s3 = (int)s3;
    pp->steps = rc ? NULL : calloc(n + 1, sizeof *pp->steps);
    pp->x = rc ? NULL : malloc((3 * ns * n + 1) * sizeof *pp->x);
    if (!rc && (!pp->steps || !pp->x))
        rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
    for (size_t k = 0; !rc && k < n; k++) {
        fol_tissue_post_step *st = &pp->steps[k];
        st->t = col[0][k], st->factor = col[1][k], st->amplitude = col[2][k], st->alignment = col[3][k];
        memcpy(st->g, &col[4][3 * k], sizeof st->g);
        st->newton_its = icol[0][k], st->n_neg = icol[1][k];
    }
    for (size_t k = 0; !rc && k <= n; k++) { /* X, then x_0 .. x_{n-1} */
        double *a = NULL;
        if (k)
            snprintf(path, sizeof path, "%s/x_%zu", g, k - 1);
        else
            snprintf(path, sizeof path, "%s/X", g);
        rc = fol_h5_read_array(h, path, 'd', (void **)&a, &m, err);
        if (!rc && m != 3 * ns)
            rc = fol_error_set(err, FOL_EINPUT, "%s: %s has %zu numbers, not 3 per sample", h->path, path, m);
        if (!rc && k)
            memcpy(pp->x + 3 * ns * (k - 1), a, 3 * ns * sizeof *a);
        if (!rc && !k)
            pp->X = a, a = NULL;
        free(a);
    }
    for (int c = 0; c < 5; c++)
        free(col[c]);
    free(icol[0]);
    free(icol[1]);
    pp->n = rc ? 0 : (int)n;
    return rc;
}

/* the points a checkpoint holds (its records: every field of each point's result) */
static int read_records(run_ctx *x, fol_h5 *h, fol_error *err)
{
    tissue_results *t = &x->tissue;
    int32_t *idx = NULL;
    uint8_t *blob = NULL;
    fol_tissue_result *res = NULL;
    size_t ni = 0, bytes = 0;
    int rc = fol_h5_read_array(h, "/checkpoint/tissue/point", 'i', (void **)&idx, &ni, err);
    if (!rc) rc = fol_h5_read_u8(h, "/checkpoint/tissue/records", &blob, &bytes, err);
    if (!rc && !(res = malloc((ni + 1) * sizeof *res)))
        rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
    if (!rc) rc = fol_tissue_records_get(blob, bytes, ni, res, h->path, err);
    for (size_t k = 0; !rc && k < ni; k++) {
        int i = idx[k];
        char g[96];
        if (i < 0 || i >= t->n || t->done[i]) {
            rc = fol_error_set(err, FOL_EINPUT, "%s: tissue point %d does not fit the scene", h->path, i);
            break;
        }
        t->res[i] = res[k];
        snprintf(g, sizeof g, "/checkpoint/tissue/point_%d/mesh", i);
        if (fol_h5_exists(h, g)) /* (a point of the reduced model has none) */
            rc = read_field(h, g, &t->field[i], err);
        snprintf(g, sizeof g, "/checkpoint/tissue/point_%d/post", i);
        if (!rc && fol_h5_exists(h, g))
            rc = read_post(h, g, &t->post[i], err);
        if (!rc && t->post[i].n != x->p->tissue.post_steps)
            rc = fol_error_set(err, FOL_EINPUT, "%s: tissue point %d has %d post-buckling steps, the scene %d", h->path, i,
                               t->post[i].n, x->p->tissue.post_steps);
        t->done[i] = !rc;
    }
    free(idx);
    free(blob);
    free(res);
    return rc;
}

/* the continuation's steps so far as the point's record has them and as its post group */
static int same_steps(const fol_tissue_post_step *a, const fol_tissue_post_step *b, int n)
{
    for (int k = 0; k < n; k++)
        if (a[k].t != b[k].t || a[k].factor != b[k].factor || memcmp(a[k].g, b[k].g, sizeof a[k].g) ||
            a[k].amplitude != b[k].amplitude || a[k].alignment != b[k].alignment ||
            a[k].newton_its != b[k].newton_its || a[k].n_neg != b[k].n_neg)
            return 0;
    return 1;
}

/* A checkpoint's point in progress (IN_PROGRESS/record, checksummed) into t->resume; in
 * the continuation also the onset's control net and the frames so far. */
static int read_in_progress(run_ctx *x, fol_h5 *h, fol_error *err)
{
    tissue_results *t = &x->tissue;
    uint8_t *blob = NULL;
    size_t bytes = 0;
    int i = -1, rc = fol_h5_read_u8(h, IN_PROGRESS "/record", &blob, &bytes, err);
    if (!rc) rc = fol_tissue_snapshot_get(blob, bytes, &i, &t->resume, &t->resume_steps, h->path, err);
    free(blob);
    if (rc)
        return rc;
    const tissue_snapshot *r = &t->resume;
    const int post = r->phase == TISSUE_SNAP_POST, nsteps = x->p->tissue.post_steps;
    if (i >= t->n || t->done[i] || (post && (nsteps == 0 || r->next >= nsteps)))
        return fol_error_set(err, FOL_EINPUT, "%s: the tissue point in progress (%d, %s step %d) does not fit the scene",
                             h->path, i, post ? "post-buckling" : "load", r->next);
    char g[128];
    snprintf(g, sizeof g, IN_PROGRESS "/point_%d/mesh", i);
    if (post) rc = read_field(h, g, &t->field[i], err);
    snprintf(g, sizeof g, IN_PROGRESS "/point_%d/post", i);
    if (!rc && post) rc = read_post(h, g, &t->post[i], err);
    if (!rc && post && (t->post[i].n != r->next || !same_steps(t->post[i].steps, t->resume_steps, r->next)))
        rc = fol_error_set(err, FOL_EINPUT, "%s: the tissue point in progress: its frames' steps table disagrees with its record",
                           h->path);
    t->post[i].n = 0; /* not finished: the frames so far only */
    t->resume_point = rc ? -1 : i;
    return rc;
}

int fol_tissue_results_read_checkpoint(run_ctx *x, int *from_ckpt, fol_error *err)
{
    fol_h5 h;
    *from_ckpt = 0;
    int rc = fol_h5_open_read(&h, x->o->resume, err);
    if (rc)
        return fol_error_prefix(err, "cannot resume: ");
    if (fol_h5_exists(&h, "/checkpoint/tissue/records"))
        rc = read_records(x, &h, err);
    if (!rc && fol_h5_exists(&h, IN_PROGRESS "/record"))
        rc = read_in_progress(x, &h, err);
    fol_h5_close(&h);
    for (int i = 0; i < x->tissue.n; i++)
        *from_ckpt += x->tissue.done[i];
    return rc ? fol_error_prefix(err, "cannot resume: ") : FOL_OK;
}
/* ---- the /tissue group ----------------------------------------------------------------------- */

/* the per-point columns: one dataset each, over the finished points */
typedef struct column {
    const char *name;
    char type;  /* 'd' double, 'i' int, 'l' long */
    int of_pt;  /* 1: a field of fol_tissue_stage_point, 0: of fol_tissue_result */
    size_t off;
} column;

#define R(name, type, f) {name, type, 0, offsetof(fol_tissue_result, f)}
#define P(name, type, f) {name, type, 1, offsetof(fol_tissue_stage_point, f)}
static const column COLUMNS[] = {
    P("loading", 'i', par.loading), P("e3_growth", 'i', par.e3_growth), P("case", 'i', case_id),
    P("path", 'i', par.path), P("path_value", 'd', par.path_value), P("kappa_index", 'i', kappa_index), P("swapped", 'i', swapped),
    P("mu_ratio", 'd', par.mu_ratio),
    R("eps_xx", 'd', eps_xx), R("eps_yy", 'd', eps_yy), R("t_lo", 'd', t_lo), R("t_hi", 'd', t_hi),
    R("eig_lo", 'd', eig_lo), R("eig_hi", 'd', eig_hi), R("kh", 'd', kh), R("rho_h", 'd', rho_h),
    R("mode", 'i', mode), R("wave_m", 'i', wave_m), R("wave_m2", 'i', wave_m2), R("mode_fraction", 'd', mode_fraction),
    R("n_neg", 'i', n_neg), R("tie", 'i', tie), R("kh_cell", 'd', kh_cell), R("eps_analytic", 'd', eps_analytic),
    R("kh_analytic", 'd', kh_analytic), R("mode_analytic", 'i', mode_analytic), R("el_x", 'i', el_x),
    R("el_y", 'i', el_y), R("el_z", 'i', el_z), R("dofs", 'l', dofs), R("steps", 'i', steps),
    R("newton_its", 'i', newton_its), R("ranks", 'i', ranks), R("seconds", 'd', seconds),
    R("model", 'i', model), R("evals", 'l', evals), R("mirrored", 'i', mirrored), R("unresolved", 'i', unresolved),
};
#undef R
#undef P
#define N_COLUMNS (sizeof COLUMNS / sizeof COLUMNS[0])

static int write_column(fol_h5 *h, const char *root, const tissue_results *t, const int *rows, size_t n,
                        const column *c, fol_error *err)
{
    double *v = malloc((n + 1) * sizeof *v);
    int32_t *iv = malloc((n + 1) * sizeof *iv);
    int64_t *lv = malloc((n + 1) * sizeof *lv);
    int rc = !v || !iv || !lv ? fol_error_set(err, FOL_ENOMEM, "out of memory") : FOL_OK;
    for (size_t k = 0; !rc && k < n; k++) {
        const char *b = c->of_pt ? (const char *)&t->pt[rows[k]] : (const char *)&t->res[rows[k]];
        if (c->type == 'd') v[k] = *(const double *)(b + c->off);
        else if (c->type == 'i') iv[k] = *(const int *)(b + c->off);
        else lv[k] = *(const long *)(b + c->off);
    }
    char path[192];
    snprintf(path, sizeof path, "%s/%s", root, c->name);
    if (!rc)
        rc = c->type == 'd' ? fol_h5_write_f64(h, path, v, 1, &n, err)
             : c->type == 'i' ? fol_h5_write_i32(h, path, iv, 1, &n, err) : fol_h5_write_i64(h, path, lv, 1, &n, err);
    free(v);
    free(iv);
    free(lv);
    return rc;
}

/* the n x 3 arrays g and growth_given */
static int write_vectors(fol_h5 *h, const char *root, const tissue_results *t, const int *rows, size_t n,
                         fol_error *err)
{
    double *g = malloc((3 * n + 1) * sizeof *g), *r = malloc((3 * n + 1) * sizeof *r);
    int rc = !g || !r ? fol_error_set(err, FOL_ENOMEM, "out of memory") : FOL_OK;
    for (size_t k = 0; !rc && k < n; k++)
        for (int i = 0; i < 3; i++) {
            g[3 * k + i] = t->res[rows[k]].g[i];
            r[3 * k + i] = i == 0 ? t->pt[rows[k]].par.g1 : i == 1 ? t->pt[rows[k]].par.g2 : t->pt[rows[k]].par.g3;
        }
    char path[192];
    size_t d[2] = {n, 3};
    if (!rc) { snprintf(path, sizeof path, "%s/g", root); rc = fol_h5_write_f64(h, path, g, 2, d, err); }
    if (!rc) { snprintf(path, sizeof path, "%s/growth_given", root); rc = fol_h5_write_f64(h, path, r, 2, d, err); }
    free(g);
    free(r);
    return rc;
}

/* the control net's quadrilaterals (2-D) or hexahedra (3-D) over n1 x n2 x n3 points:
 * explicit connectivity, which every XDMF reader takes (meshio has no structured
 * topologies); *nv nodes each, *ncell of them */
static int64_t *net_cells(const fol_tissue_field *f, size_t *ncell, int *nv)
{
    const int n1 = f->n1, n2 = f->n2, n3 = f->n3, three = n2 > 1;
    *nv = three ? 8 : 4;
    *ncell = (size_t)(n1 - 1) * (three ? n2 - 1 : 1) * (n3 - 1);
    int64_t *c = malloc((*ncell * *nv + 1) * sizeof *c), *q = c;
    for (int k = 0; c && k < n3 - 1; k++)
        for (int j = 0; j < (three ? n2 - 1 : 1); j++)
            for (int i = 0; i < n1 - 1; i++) {
                static const int di[4] = {0, 1, 1, 0}, dk[4] = {0, 0, 1, 1};
                for (int layer = 0; layer < (three ? 2 : 1); layer++) /* hexahedron: bottom face, then top */
                    for (int v = 0; v < 4; v++) {
                        /* 2-D: (i, k) faces; 3-D: the face at X3 index k + layer over (i, j) */
                        int ii = i + di[v], jj = three ? j + dk[v] : 0, kk = three ? k + layer : k + dk[v];
                        *q++ = ((int64_t)kk * n2 + jj) * n1 + ii;
                    }
            }
    return c;
}

/* root/point_I: the load steps' history and the control net */
static int write_point_group(fol_h5 *h, const char *root, const tissue_results *t, int i, fol_error *err)
{
    const fol_tissue_result *r = &t->res[i];
    const fol_tissue_field *f = &t->field[i];
    size_t n = (size_t)r->n_history, nc = (size_t)f->n1 * f->n2 * f->n3, d[2] = {nc, 3};
    double *tv = malloc((2 * n + 1) * sizeof *tv);
    int32_t *iv = malloc((2 * n + 1) * sizeof *iv);
    int rc = !tv || !iv ? fol_error_set(err, FOL_ENOMEM, "out of memory") : FOL_OK;
    for (size_t k = 0; !rc && k < n; k++) {
        tv[k] = r->history[k].t;
        tv[n + k] = r->history[k].eig;
        iv[k] = r->history[k].n_neg;
        iv[n + k] = r->history[k].newton_its;
    }
    char g[128], path[192];
#define W(kind, sub, name, data, rank, dims) \
    if (!rc) { snprintf(path, sizeof path, "%s/%s/%s", root, sub, name); rc = fol_h5_write_##kind(h, path, data, rank, dims, err); }
    char sub[64];
    snprintf(sub, sizeof sub, "point_%d/history", i);
    W(f64, sub, "t", tv, 1, &n)
    W(i32, sub, "n_neg", iv, 1, &n)
    W(i32, sub, "newton_its", iv + n, 1, &n)
    W(f64, sub, "eig", tv + n, 1, &n)
    snprintf(g, sizeof g, "%s/point_%d", root, i);
    if (!rc) rc = fol_h5_attr_text(h, g, "model", fol_tissue_model_name(r->model), err);
    if (!f->n1) { /* the reduced model: no cell, no control net */
        free(tv);
        free(iv);
        return rc;
    }
    snprintf(sub, sizeof sub, "point_%d/mesh", i);
    W(f64, sub, "X", f->X, 2, d)
    W(f64, sub, "u", f->u, 2, d)
    W(f64, sub, "x", f->x, 2, d)
    W(f64, sub, "mode", f->mode, 2, d)
    size_t ncell = 0;
    int nv = 0;
    int64_t *cells = rc ? NULL : net_cells(f, &ncell, &nv);
    size_t dc[2] = {ncell, (size_t)nv};
    if (!rc && !cells)
        rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
    W(i64, sub, "cells", cells, 2, dc)
    free(cells);
#undef W
    snprintf(g, sizeof g, "%s/point_%d/mesh", root, i);
    if (!rc) rc = fol_h5_attr_i64(h, g, "n1", f->n1, err);
    if (!rc) rc = fol_h5_attr_i64(h, g, "n2", f->n2, err);
    if (!rc) rc = fol_h5_attr_i64(h, g, "n3", f->n3, err);
    free(tv);
    free(iv);
    return rc;
}

/* root/point_I/post: the continuation's steps table, the sample grid (X, its
 * quadrilaterals) and the deformed positions x_K of each step */
static int write_post_group(fol_h5 *h, const char *root, const tissue_post *pp, int i, fol_error *err)
{
    const size_t n = (size_t)pp->n, ns = (size_t)pp->s1 * pp->s2 * pp->s3, dg[2] = {n, 3}, dx[2] = {ns, 3};
    double *v = malloc((5 * n + 1) * sizeof *v);
    int32_t *iv = malloc((2 * n + 1) * sizeof *iv);
    int rc = !v || !iv ? fol_error_set(err, FOL_ENOMEM, "out of memory") : FOL_OK;
    for (size_t k = 0; !rc && k < n; k++) {
        const fol_tissue_post_step *st = &pp->steps[k];
        v[k] = st->t, v[n + k] = st->factor, v[2 * n + k] = st->amplitude, v[3 * n + k] = st->alignment;
        iv[k] = st->newton_its, iv[n + k] = st->n_neg;
    }
    double *g = rc ? NULL : malloc((3 * n + 1) * sizeof *g);
    for (size_t k = 0; g && k < n; k++)
        memcpy(&g[3 * k], pp->steps[k].g, sizeof pp->steps[k].g);
    if (!rc && !g)
        rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
    char path[192];
#define W(kind, name, data, rank, dims) \
    if (!rc) { snprintf(path, sizeof path, "%s/point_%d/post/%s", root, i, name); rc = fol_h5_write_##kind(h, path, data, rank, dims, err); }
    W(f64, "t", v, 1, &n)
    W(f64, "factor", v + n, 1, &n)
    W(f64, "g", g, 2, dg)
    W(f64, "amplitude", v + 2 * n, 1, &n)
    W(i32, "newton_its", iv, 1, &n)
    W(i32, "n_neg", iv + n, 1, &n)
    W(f64, "alignment", v + 3 * n, 1, &n)
    W(f64, "X", pp->X, 2, dx)
    const fol_tissue_field grid = {.n1 = pp->s1, .n2 = pp->s2, .n3 = pp->s3}; /* quadrilaterals or hexahedra */
    size_t ncell = 0;
    int nv = 0;
    int64_t *cells = rc ? NULL : net_cells(&grid, &ncell, &nv);
    const size_t dc[2] = {ncell, (size_t)nv};
    if (!rc && !cells)
        rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
    W(i64, "cells", cells, 2, dc)
    for (size_t k = 0; k < n; k++) {
        char name[32];
        snprintf(name, sizeof name, "x_%zu", k);
        W(f64, name, pp->x + 3 * ns * k, 2, dx)
    }
#undef W
    snprintf(path, sizeof path, "%s/point_%d/post", root, i);
    if (!rc) rc = fol_h5_attr_i64(h, path, "s1", pp->s1, err);
    if (!rc) rc = fol_h5_attr_i64(h, path, "s2", pp->s2, err);
    if (!rc) rc = fol_h5_attr_i64(h, path, "s3", pp->s3, err);
    free(cells);
    free(g);
    free(v);
    free(iv);
    return rc;
}

/* root/records: the finished points' results, every field (for a resumed run) */
static int write_records(fol_h5 *h, const char *root, const tissue_results *t, const int *rows, size_t n,
                         fol_error *err)
{
    fol_wbuf b = {0};
    fol_tissue_records_put(&b, t->res, rows, n);
    char path[192];
    snprintf(path, sizeof path, "%s/records", root);
    int rc = b.oom ? fol_error_set(err, FOL_ENOMEM, "out of memory") : fol_h5_write_u8(h, path, b.p, b.len, err);
    free(b.p);
    return rc;
}

/* IN_PROGRESS: the point in progress (t->cur_snap of point t->cur): its record (the
 * snapshot, checksummed), what it is as attributes (point, phase, step) for `folia
 * info`, and in the continuation the onset's control net and the frames so far. */
static int write_in_progress(fol_h5 *h, const tissue_results *t, fol_error *err)
{
    const tissue_snapshot *snap = t->cur_snap;
    const int i = t->cur, post = snap->phase == TISSUE_SNAP_POST;
    fol_wbuf b = {0};
    fol_tissue_snapshot_put(&b, i, snap, t->post[i].steps);
    int rc = b.oom ? fol_error_set(err, FOL_ENOMEM, "out of memory") : fol_h5_group(h, IN_PROGRESS, err);
    if (!rc) rc = fol_h5_write_u8(h, IN_PROGRESS "/record", b.p, b.len, err);
    free(b.p);
    if (!rc) rc = fol_h5_attr_i64(h, IN_PROGRESS, "point", i, err);
    if (!rc) rc = fol_h5_attr_text(h, IN_PROGRESS, "phase", post ? "post-buckling" : "onset search", err);
    if (!rc) rc = fol_h5_attr_i64(h, IN_PROGRESS, "step", post ? snap->next : snap->steps, err);
    if (rc || !post)
        return rc;
    tissue_post pp = t->post[i];
    pp.n = snap->next; /* the frames so far */
    rc = write_point_group(h, IN_PROGRESS, t, i, err);
    return rc ? rc : write_post_group(h, IN_PROGRESS, &pp, i, err);
}

int fol_results_write_tissue(fol_h5 *h, const run_ctx *x, const char *root, fol_error *err)
{
    const tissue_results *t = &x->tissue;
    int *rows = malloc(((size_t)t->n + 1) * sizeof *rows);
    if (!rows)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    size_t n = 0;
    for (int i = 0; i < t->n; i++)
        if (t->done[i])
            rows[n++] = i;
    int32_t *pi = malloc((n + 1) * sizeof *pi);
    int rc = pi ? fol_h5_group(h, root, err) : fol_error_set(err, FOL_ENOMEM, "out of memory");
    for (size_t k = 0; pi && k < n; k++)
        pi[k] = rows[k];
    char path[192];
    snprintf(path, sizeof path, "%s/point", root);
    if (!rc) rc = fol_h5_write_i32(h, path, pi, 1, &n, err);
    for (size_t c = 0; !rc && c < N_COLUMNS; c++)
        rc = write_column(h, root, t, rows, n, &COLUMNS[c], err);
    if (!rc) rc = write_vectors(h, root, t, rows, n, err);
    for (size_t k = 0; !rc && k < n; k++) {
        rc = write_point_group(h, root, t, rows[k], err);
        if (!rc && t->post[rows[k]].n)
            rc = write_post_group(h, root, &t->post[rows[k]], rows[k], err);
    }
    if (!rc && strncmp(root, "/checkpoint", 11) == 0)
        rc = write_records(h, root, t, rows, n, err);
    if (!rc && strncmp(root, "/checkpoint", 11) == 0 && t->cur_snap)
        rc = write_in_progress(h, t, err);
    if (!rc) rc = fol_h5_attr_i64(h, root, "points", t->n, err);
    if (!rc) rc = fol_h5_attr_text(h, root, "mode_names", "-1 = unknown, 0 = uniaxial-x1, 1 = uniaxial-x2, 2 = checkerboard, 3 = oblique", err);
    if (!rc)
        rc = fol_h5_attr_text(h, root, "definitions",
                              "one entry per onset point (point: its index in the scene's list): loading 0 compression, "
                              "1 film-growth, 2 bilayer-growth; case the Fig 8 case (-1: none); path 0 eta, 1 ratio, "
                              "path_value eta or eps_yy/eps_xx; kappa_index the fit's kappa (growth = fit, -1: none), "
                              "growth_given the given F^g = diag(g1, g2, g3) in the cell's frame (0 0 0: the path's growth; the "
                              "load follows g1(t) = 1/(1 - t), g_i = g_i^s, s = ln g1(t) / ln g1, so the given growth is "
                              "t = 1 - 1/g1; model 1 the reduced model (one Fourier mode at a time: no history, no mesh; "
                              "evals its determinants), 2 the cell (point_I has the attribute model too); mirrored = 1: a "
                              "plane-strain cell ran the mirror image (eps_yy > eps_xx or swapped); unresolved = 1: a plane-strain "
                              "cell whose analytical onset is no wave along its X1 (near equi-biaxial), mode -1 as it cannot "
                              "compare the competing modes; swapped = 1: the "
                              "plane-strain cell's X1 is the fit's X2, the larger in-plane growth; the strains, g, kh, rho_h "
                              "and mode are in the fit's frame, the control net in the cell's); eps_xx, eps_yy the (equivalent) "
                              "strains at onset, g the growth there; [t_lo, t_hi] the final load bracket; point_I/history "
                              "per converged load step t, n_neg, newton_its, eig (NaN where not computed); point_I/mesh "
                              "the control net (n1 x n2 x n3, X1 fastest): X reference, u displacement and x deformed at "
                              "t_hi, mode the eigenvector (max |component| 1); point_I/post (post_steps > 0) the "
                              "post-buckling: per load step t, factor t/t_c, g (n x 3), amplitude (in h), newton_its, n_neg, "
                              "alignment, and the sample grid (s1 x s2 x s3, X1 fastest, s2 = 1 in plane strain): X reference, "
                              "cells its quadrilaterals (hexahedra in 3-D), "
                              "x_K deformed at step K. See doc/tissue.md.", err);
    free(rows);
    free(pi);
    return rc;
}

/* ---- the XDMF sidecar ------------------------------------------------------------------------ */

int fol_tissue_write_xdmf(const run_ctx *x, const char *output, char *written, size_t len, fol_error *err)
{
    const tissue_results *t = &x->tissue;
    written[0] = '\0';
    int meshes = 0;
    for (int i = 0; i < t->n; i++)
        meshes += t->field[i].n1 > 0;
    if (!meshes) /* no point has a control net (none, or all by the reduced model) */
        return FOL_OK;
    const char *base = strrchr(output, '/');
    base = base ? base + 1 : output;
    size_t cap = 1024 + (size_t)t->n * (2048 + 8 * strlen(base)), used = 0;
    char *s = malloc(cap);
    if (!s)
        return fol_error_set(err, FOL_ENOMEM, "out of memory writing the tissue XDMF sidecar");
#define PUT(...) used += (size_t)snprintf(s + used, cap - used, __VA_ARGS__)
    PUT("<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n");
    PUT("  <Grid Name=\"tissue\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
    for (int i = 0; i < t->n; i++) {
        const fol_tissue_field *f = &t->field[i];
        size_t n = (size_t)f->n1 * f->n2 * f->n3;
        if (!f->n1)
            continue; /* the reduced model's points have no mesh */
        PUT("   <Grid Name=\"point_%d\" GridType=\"Uniform\">\n    <Time Value=\"%d\"/>\n", i, i);
        const int three = f->n2 > 1, nv = three ? 8 : 4;
        size_t nc = (size_t)(f->n1 - 1) * (three ? f->n2 - 1 : 1) * (f->n3 - 1);
        PUT("    <Topology TopologyType=\"%s\" NumberOfElements=\"%zu\" NodesPerElement=\"%d\">\n     <DataItem "
            "Dimensions=\"%zu %d\" NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">%s:/tissue/point_%d/mesh/cells</DataItem>\n"
            "    </Topology>\n", three ? "Hexahedron" : "Quadrilateral", nc, nv, nc, nv, base, i);
        PUT("    <Geometry GeometryType=\"XYZ\">\n     <DataItem Dimensions=\"%zu 3\" NumberType=\"Float\" Precision=\"8\" "
            "Format=\"HDF\">%s:/tissue/point_%d/mesh/x</DataItem>\n    </Geometry>\n", n, base, i);
        static const char *at[] = {"mode", "u", "X"};
        for (int a = 0; a < 3; a++)
            PUT("    <Attribute Name=\"%s\" AttributeType=\"Vector\" Center=\"Node\">\n     <DataItem Dimensions=\"%zu 3\" "
                "NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">%s:/tissue/point_%d/mesh/%s</DataItem>\n    </Attribute>\n",
                at[a], n, base, i, at[a]);
        PUT("   </Grid>\n");
    }
    PUT("  </Grid>\n </Domain>\n</Xdmf>\n");
#undef PUT
    char path[4200];
    size_t l = strlen(output);
    snprintf(path, sizeof path, "%.*s.tissue.xmf", (int)(l > 3 && !strcmp(output + l - 3, ".h5") ? l - 3 : l), output);
    int rc = fol_write_file_atomic(path, s, used, err);
    free(s);
    if (!rc)
        snprintf(written, len, "%s", path);
    return rc;
}

/* OUT.h5 -> OUT.SUFFIX.xmf */
static void sidecar_path(const char *output, const char *suffix, char *path, size_t len)
{
    size_t l = strlen(output);
    snprintf(path, len, "%.*s.%s.xmf", (int)(l > 3 && !strcmp(output + l - 3, ".h5") ? l - 3 : l), output, suffix);
}

/* one point's continuation: a temporal collection, a step's time its load factor t/t_c */
static size_t post_collection(char *s, size_t cap, const tissue_post *pp, int i, const char *base)
{
    const int three = pp->s2 > 1, nv = three ? 8 : 4;
    const size_t ns = (size_t)pp->s1 * pp->s2 * pp->s3;
    const size_t nc = (size_t)(pp->s1 - 1) * (three ? pp->s2 - 1 : 1) * (pp->s3 - 1);
    size_t used = 0;
#define PUT(...) used += (size_t)snprintf(s + used, cap > used ? cap - used : 0, __VA_ARGS__)
    PUT("  <Grid Name=\"point_%d\" GridType=\"Collection\" CollectionType=\"Temporal\">\n", i);
    for (int k = 0; k < pp->n; k++) {
        PUT("   <Grid Name=\"point_%d_step_%d\" GridType=\"Uniform\">\n    <Time Value=\"%.12g\"/>\n", i, k,
            pp->steps[k].factor);
        PUT("    <Topology TopologyType=\"%s\" NumberOfElements=\"%zu\" NodesPerElement=\"%d\">\n     <DataItem "
            "Dimensions=\"%zu %d\" NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">%s:/tissue/point_%d/post/cells</DataItem>\n"
            "    </Topology>\n", three ? "Hexahedron" : "Quadrilateral", nc, nv, nc, nv, base, i);
        PUT("    <Geometry GeometryType=\"XYZ\">\n     <DataItem Dimensions=\"%zu 3\" NumberType=\"Float\" Precision=\"8\" "
            "Format=\"HDF\">%s:/tissue/point_%d/post/x_%d</DataItem>\n    </Geometry>\n", ns, base, i, k);
        PUT("    <Attribute Name=\"X\" AttributeType=\"Vector\" Center=\"Node\">\n     <DataItem Dimensions=\"%zu 3\" "
            "NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">%s:/tissue/point_%d/post/X</DataItem>\n    </Attribute>\n"
            "   </Grid>\n", ns, base, i);
    }
    PUT("  </Grid>\n");
#undef PUT
    return used;
}

int fol_tissue_write_post_xdmf(const run_ctx *x, const char *output, char *written, size_t len, fol_error *err)
{
    const tissue_results *t = &x->tissue;
    written[0] = '\0';
    const char *base = strrchr(output, '/');
    base = base ? base + 1 : output;
    size_t cap = 256, used = 0;
    for (int i = 0; i < t->n; i++)
        cap += t->post[i].n ? 256 + (size_t)t->post[i].n * (1200 + 4 * strlen(base)) : 0;
    if (cap == 256)
        return FOL_OK; /* no point has post-buckling */
    char *s = malloc(cap);
    if (!s)
        return fol_error_set(err, FOL_ENOMEM, "out of memory writing the post-buckling XDMF sidecar");
    used += (size_t)snprintf(s, cap, "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n");
    for (int i = 0; i < t->n; i++)
        if (t->done[i] && t->post[i].n)
            used += post_collection(s + used, cap - used, &t->post[i], i, base);
    used += (size_t)snprintf(s + used, cap > used ? cap - used : 0, " </Domain>\n</Xdmf>\n");
    char path[4200];
    sidecar_path(output, "post", path, sizeof path);
    int rc = used < cap ? fol_write_file_atomic(path, s, used, err)
                        : fol_error_set(err, FOL_ENOMEM, "the post-buckling XDMF sidecar outgrew its buffer");
    free(s);
    if (!rc)
        snprintf(written, len, "%s", path);
    return rc;
}
