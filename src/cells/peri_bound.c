/* peri_bound: the bound list of peri.c's forces in its sliced layout (cells/peri_bound.h),
 * built by fol_peri_bind for the relaxation loop, and the force kernel this CPU runs.
 *
 * The candidate list is copied into slices of FOL_SELL_LANES consecutive rows (sliced
 * ELLPACK): slot t of lane l of slice s is entry t of row 8 s + l, padded to the longest
 * row of the slice; the passes over it are cells/peri_kernels.c.  With several threads
 * the rows are split into parts, each with its own copy of the nodes it reads (its rows
 * and their ghosts), published between the passes. */
#include "cells/peri.h"
#include "core/par.h"
#include "cells/peri_bound.h"
#include "cells/peri_rows.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define L FOL_SELL_LANES
#define PAR_MIN 2048

static void free_part_copies(fol_sell_part *q)
{
    free(q->node);
    free(q->ghost);
    free(q->src);
    free(q->exp_row);
    free(q->exp);
    q->node = NULL;
    q->ghost = NULL;
    q->src = NULL;
    q->exp_row = NULL;
    q->exp = NULL;
    q->cap_node = q->cap_ghost = q->cap_exp = 0;
}

void fol_sell_free(fol_sell *s)
{
    if (!s)
        return;
    for (int t = 0; t < s->cap_parts; t++)
        free_part_copies(&s->part[t]);
    free(s->part);
    free(s->len);
    free(s->off);
    free(s->slen);
    free(s->k);
    free(s->flag);
    free(s->joined);
    free(s->carry);
    memset(s, 0, sizeof *s);
}

size_t fol_sell_bytes(const fol_sell *s)
{
    size_t b = s->cap_rows * (sizeof(int32_t) + 1) + s->cap_slices * (sizeof(int64_t) + sizeof(int32_t)) +
               s->cap_slots * (sizeof(int32_t) + 1) + (size_t)s->cap_parts * sizeof(fol_sell_part) +
               s->cap_carry;
    for (int t = 0; t < s->cap_parts; t++)
        b += s->part[t].cap_node * sizeof(fol_peri_node) +
             s->part[t].cap_ghost * (sizeof(int32_t) + sizeof(fol_peri_node *)) +
             s->part[t].cap_exp * (sizeof(int32_t) + sizeof(fol_peri_node));
    return b;
}

static int grow(void **ptr, size_t bytes)
{
    void *q = realloc(*ptr, bytes ? bytes : 1);
    if (!q)
        return -1;
    *ptr = q;
    return 0;
}

static int reserve(fol_sell *s, size_t rows, size_t slices, size_t slots)
{
    if (rows > s->cap_rows) {
        size_t cap = rows + rows / 4 + 64;
        if (grow((void **)&s->len, cap * sizeof(int32_t)) || grow((void **)&s->joined, cap))
            return -1;
        s->cap_rows = cap;
    }
    if (slices + 1 > s->cap_slices) {
        size_t cap = slices + slices / 4 + 16;
        if (grow((void **)&s->off, cap * sizeof(int64_t)) ||
            grow((void **)&s->slen, cap * sizeof(int32_t)))
            return -1;
        s->cap_slices = cap;
    }
    if (slots > s->cap_slots) {
        size_t cap = slots + slots / 8 + 64 * L;
        if (grow((void **)&s->k, cap * sizeof(int32_t)) || grow((void **)&s->flag, cap))
            return -1;
        s->cap_slots = cap;
    }
    return 0;
}

/* The best kernel this CPU runs. */
static int cpu_kernel(void)
{
#ifdef FOL_HAVE_VECTOR_KERNELS
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
        __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq"))
        return FOL_KERNEL_AVX512;
    if (__builtin_cpu_supports("avx2"))
        return FOL_KERNEL_AVX2;
#endif
    return FOL_KERNEL_PORTABLE;
}

int fol_peri_kernel_from_name(const char *name)
{
    for (int k = FOL_KERNEL_PORTABLE; k <= FOL_KERNEL_AVX512; k++)
        if (strcmp(name, fol_peri_kernel_name(k)) == 0)
            return k;
    return FOL_KERNEL_AUTO;
}

int fol_peri_kernel_resolve(int want)
{
    static _Atomic int cached = -1; /* the CPU does not change under us; clones of an
                                       * ensemble bind on several threads at once */
    int best = cached;
    if (best < 0)
        cached = best = cpu_kernel();
    /* kernels are ordered: a CPU that runs one runs those below it */
    return want == FOL_KERNEL_AUTO || want > best ? best : want;
}

int fol_peri_kernel(const fol_peri *p) { return fol_peri_kernel_resolve(p->kernel); }

const char *fol_peri_kernel_name(int kernel)
{
    return kernel == FOL_KERNEL_AVX512 ? "avx512" : kernel == FOL_KERNEL_AVX2 ? "avx2" : "portable";
}

/* Entry (j, k) with flag f is in a horizon after the next pass 1 at the nodes'
 * positions: its flag updated by eqn 21 there (sticky: an initialised flag keeps its
 * bits), so a bind before or after a pass 1 at these positions orders rows alike. */
static inline int bonded(const fol_peri *p, size_t j, int32_t k, uint8_t f)
{
    if ((f & 0x83u) > 0x80u)
        return 1;
    const fol_peri_node *a = &p->node[j], *b = &p->node[k];
    double dx = b->y[0] - a->y[0], dy = b->y[1] - a->y[1], dz = b->y[2] - a->y[2];
    double d2 = dx * dx + dy * dy + dz * dz;
    unsigned now = fol_peri_horizon_bits(d2, a->hz * a->hz, b->hz);
    return (f & 0x80u ? now & fol_peri_join_mask(p->joins, d2, a->a + b->a) : now) != 0;
}

#define ROW_BUF 256 /* entries of a row partitioned through a stack buffer */

/* Row j of nl (and its flags) with the entries in a horizon first, both parts in their
 * previous order. */
static void bonded_first_row(const fol_peri *p, fol_nlist *nl, uint8_t *flag, size_t j)
{
    int64_t q0 = nl->start[j], len = nl->start[j + 1] - q0, w = 0;
    int32_t *k = nl->idx + q0;
    uint8_t *f = flag ? flag + q0 : NULL;
    if (len <= ROW_BUF) {
        int32_t kt[ROW_BUF];
        uint8_t ft[ROW_BUF];
        int64_t nt = 0;
        for (int64_t t = 0; t < len; t++) {
            uint8_t ff = f ? f[t] : 0;
            if (bonded(p, j, k[t], ff)) {
                k[w] = k[t];
                if (f)
                    f[w] = ff;
                w++;
            } else {
                kt[nt] = k[t];
                ft[nt++] = ff;
            }
        }
        memcpy(k + w, kt, (size_t)nt * sizeof *k);
        if (f)
            memcpy(f + w, ft, (size_t)nt);
        return;
    }
    for (int64_t t = 0; t < len; t++) { /* long rows (dense clusters): rotate in place */
        uint8_t ff = f ? f[t] : 0;
        if (!bonded(p, j, k[t], ff))
            continue;
        int32_t kk = k[t];
        memmove(k + w + 1, k + w, (size_t)(t - w) * sizeof *k);
        k[w] = kk;
        if (f) {
            memmove(f + w + 1, f + w, (size_t)(t - w));
            f[w] = ff;
        }
        w++;
    }
}

static int cmp_i32(const void *a, const void *b)
{
    int32_t x = *(const int32_t *)a, y = *(const int32_t *)b;
    return (x > y) - (x < y);
}

/* Part q's ghosts: the other parts' rows its slots name, ascending, in a new array
 * (*out, *count).  -1: out of memory. */
static int find_ghosts(const fol_peri *p, const fol_sell_part *q, int32_t **out, size_t *count)
{
    const fol_sell *s = p->sell;
    int64_t e0 = s->off[q->r0 / L], e1 = s->off[(q->r1 + L - 1) / L];
    size_t nforeign = 0;
    for (int64_t e = e0; e < e1; e++)
        nforeign += (size_t)s->k[e] < q->r0 || (size_t)s->k[e] >= q->r1;
    int32_t *g = malloc((nforeign ? nforeign : 1) * sizeof *g);
    if (!g)
        return -1;
    size_t ng = 0;
    for (int64_t e = e0; e < e1; e++)
        if ((size_t)s->k[e] < q->r0 || (size_t)s->k[e] >= q->r1)
            g[ng++] = s->k[e];
    qsort(g, ng, sizeof *g, cmp_i32);
    size_t u = 0;
    for (size_t i = 0; i < ng; i++)
        if (!u || g[i] != g[u - 1])
            g[u++] = g[i];
    *out = g;
    *count = u;
    return 0;
}

/* Room in part q for ng ghosts, on the calling thread: allocated by the worker threads
 * (their own malloc arenas) these long-lived arrays made a growing clone's peak RSS 20 %
 * larger.  -1: out of memory. */
static int reserve_part(fol_sell_part *q, size_t ng)
{
    size_t nnode = ng + (q->r1 - q->r0);
    if (nnode > q->cap_node || !q->node) {
        free(q->node);
        size_t cap = nnode + nnode / 16 + 64;
        q->node = aligned_alloc(64, cap * sizeof(fol_peri_node));
        q->cap_node = q->node ? cap : 0;
    }
    if (ng > q->cap_ghost || !q->ghost) {
        size_t cap = ng + ng / 4 + 64;
        free(q->ghost);
        free(q->src);
        q->ghost = malloc(cap * sizeof *q->ghost);
        q->src = malloc(cap * sizeof *q->src);
        q->cap_ghost = q->ghost && q->src ? cap : 0;
    }
    return q->node && q->cap_ghost ? 0 : -1;
}

/* Part q's ghosts (g, ng: find_ghosts), its copy of the nodes, and its slots rewritten
 * to local indices. */
static void fill_part(fol_peri *p, fol_sell_part *q, const int32_t *g, size_t ng)
{
    fol_sell *s = p->sell;
    size_t nown = q->r1 - q->r0;
    int64_t e0 = s->off[q->r0 / L], e1 = s->off[(q->r1 + L - 1) / L];
    memcpy(q->ghost, g, ng * sizeof *g);
    size_t nb = 0;
    while (nb < ng && (size_t)q->ghost[nb] < q->r0)
        nb++;
    q->nbefore = nb;
    q->nafter = ng - nb;
    size_t koff = fol_sell_part_koff(q);
    for (int64_t e = e0; e < e1; e++) {
        size_t k = (size_t)s->k[e];
        if (k >= q->r0 && k < q->r1) {
            s->k[e] = (int32_t)(k - koff);
        } else {
            const int32_t *hit = bsearch(&s->k[e], q->ghost, ng, sizeof *q->ghost, cmp_i32);
            size_t rank = (size_t)(hit - q->ghost);
            s->k[e] = (int32_t)(rank < nb ? rank : rank + nown);
        }
    }
    memcpy(q->node + nb, p->node + q->r0, nown * sizeof(fol_peri_node));
    for (size_t i = 0; i < ng; i++)
        q->node[i < nb ? i : i + nown] = p->node[q->ghost[i]];
}

/* Split the bound rows into nparts parts (fol_sell_part). */
/* Each part's exports: its rows that are ghosts of other parts (ghost lists are
 * ascending, and ghosts of part t lie in parts u != t), sorted and unique, and for each
 * ghost where it is published. */
static int link_exports(fol_sell *s, int nparts)
{
    for (int u = 0; u < nparts; u++)
        s->part[u].nexp = 0;
    for (int pass = 0; pass < 2; pass++) { /* count, then fill */
        for (int t = 0; t < nparts; t++) {
            const fol_sell_part *q = &s->part[t];
            for (size_t i = 0; i < q->nbefore + q->nafter; i++) {
                fol_sell_part *o = (fol_sell_part *)fol_sell_part_of(s, (size_t)q->ghost[i]);
                if (pass)
                    o->exp_row[o->nexp] = q->ghost[i];
                o->nexp++;
            }
        }
        if (pass)
            break;
        for (int u = 0; u < nparts; u++) {
            fol_sell_part *o = &s->part[u];
            if (o->nexp > o->cap_exp || !o->exp) {
                size_t cap = o->nexp + o->nexp / 4 + 64;
                free(o->exp_row);
                free(o->exp);
                o->exp_row = malloc(cap * sizeof *o->exp_row);
                o->exp = aligned_alloc(64, cap * sizeof *o->exp);
                o->cap_exp = o->exp_row && o->exp ? cap : 0;
                if (!o->cap_exp)
                    return -1;
            }
            o->nexp = 0;
        }
    }
    for (int u = 0; u < nparts; u++) {
        fol_sell_part *o = &s->part[u];
        qsort(o->exp_row, o->nexp, sizeof *o->exp_row, cmp_i32);
        size_t w = 0;
        for (size_t i = 0; i < o->nexp; i++)
            if (!w || o->exp_row[i] != o->exp_row[w - 1])
                o->exp_row[w++] = o->exp_row[i];
        o->nexp = w;
        for (size_t i = 0; i < w; i++) /* coefficients are published by pass 1 */
            o->exp[i] = o->node[(size_t)o->exp_row[i] - fol_sell_part_koff(o)];
    }
    for (int t = 0; t < nparts; t++) { /* where each ghost is published */
        fol_sell_part *q = &s->part[t];
        for (size_t i = 0; i < q->nbefore + q->nafter; i++) {
            const fol_sell_part *o = fol_sell_part_of(s, (size_t)q->ghost[i]);
            const int32_t *hit = bsearch(&q->ghost[i], o->exp_row, o->nexp, sizeof *o->exp_row, cmp_i32);
            q->src[i] = o->exp + (hit - o->exp_row);
        }
    }
    return 0;
}

static int bind_parts(fol_peri *p, int nparts)
{
    fol_sell *s = p->sell;
    size_t n = s->n, nb = (n + FOL_SELL_PART_ROWS - 1) / FOL_SELL_PART_ROWS;
    if (nparts < 1)
        nparts = 1;
    if ((size_t)nparts > nb)
        nparts = nb ? (int)nb : 1; /* no empty parts */
    if (nparts > s->cap_parts) {
        fol_sell_part *q = realloc(s->part, (size_t)nparts * sizeof *q);
        if (!q)
            return -1;
        memset(q + s->cap_parts, 0, (size_t)(nparts - s->cap_parts) * sizeof *q);
        s->part = q;
        s->cap_parts = nparts;
    }
    s->nparts = nparts;
    for (int t = 0; t < nparts; t++) {
        fol_sell_part *q = &s->part[t];
        size_t b0 = nb * (size_t)t / (size_t)nparts, b1 = nb * (size_t)(t + 1) / (size_t)nparts;
        q->r0 = b0 * FOL_SELL_PART_ROWS;
        q->r1 = b1 * FOL_SELL_PART_ROWS < n ? b1 * FOL_SELL_PART_ROWS : n;
        q->nbefore = q->nafter = 0;
    }
    if (nparts == 1) { /* the slots keep their rows, the passes use p->node */
        free_part_copies(&s->part[0]);
        return 0;
    }
    int32_t **g = calloc((size_t)nparts, sizeof *g);
    size_t *ng = calloc((size_t)nparts, sizeof *ng);
    int fail = !g || !ng;
    if (!fail)
        FOL_FOR(t, nparts, n >= PAR_MIN, find_ghosts(p, &s->part[t], &g[t], &ng[t]););
    for (int t = 0; t < nparts && !fail; t++)
        fail = !g[t] || reserve_part(&s->part[t], ng[t]);
    if (!fail)
        FOL_FOR(t, nparts, n >= PAR_MIN, fill_part(p, &s->part[t], g[t], ng[t]););
    for (int t = 0; g && t < nparts; t++)
        free(g[t]);
    free(g);
    free(ng);
    if (fail)
        return -1;
    return link_exports(s, nparts);
}

void fol_peri_load_positions(fol_peri *p, const double *pos)
{
    long n = (long)p->n;
    FOL_FOR(j, n, n >= PAR_MIN, memcpy(p->node[j].y, pos + 3 * j, 3 * sizeof(double)););
}

void fol_peri_part_rows(const fol_peri *p, int t, size_t *j0, size_t *j1)
{
    *j0 = p->sell->part[t].r0;
    *j1 = p->sell->part[t].r1;
}

fol_peri_node *fol_peri_part_node(fol_peri *p, int t, size_t j)
{
    fol_sell_part *q = &p->sell->part[t];
    return fol_sell_part_nodes(p, q) + (j - fol_sell_part_koff(q));
}

/* The exports of part q among rows [j0, j1): [*e0, *e1). */
static void exports_in(const fol_sell_part *q, size_t j0, size_t j1, size_t *e0, size_t *e1)
{
    size_t lo = 0, hi = q->nexp;
    while (lo < hi) { /* first export >= j0 */
        size_t mid = (lo + hi) / 2;
        if ((size_t)q->exp_row[mid] < j0)
            lo = mid + 1;
        else
            hi = mid;
    }
    *e0 = lo;
    while (lo < q->nexp && (size_t)q->exp_row[lo] < j1)
        lo++;
    *e1 = lo;
}

void fol_peri_bound_publish_positions(fol_peri *p, size_t j0, size_t j1)
{
    const fol_sell_part *q = fol_sell_part_of(p->sell, j0);
    if (!q->node)
        return;
    size_t e0, e1, koff = fol_sell_part_koff(q);
    exports_in(q, j0, j1, &e0, &e1);
    for (size_t e = e0; e < e1; e++)
        memcpy(q->exp[e].y, q->node[(size_t)q->exp_row[e] - koff].y, 3 * sizeof(double));
}

/* Pass 1's coefficients of rows [j0, j1) of part q to its exports. */
void fol_sell_publish_coefficients(const fol_sell_part *q, size_t j0, size_t j1)
{
    size_t e0, e1, koff = fol_sell_part_koff(q);
    exports_in(q, j0, j1, &e0, &e1);
    for (size_t e = e0; e < e1; e++) {
        const fol_peri_node *a = &q->node[(size_t)q->exp_row[e] - koff];
        q->exp[e].alpha = a->alpha;
        q->exp[e].beta = a->beta;
    }
}

void fol_peri_bound_ghost_positions(fol_peri *p, int t)
{
    fol_sell_part *q = &p->sell->part[t];
    size_t nb = q->nbefore, ng = nb + q->nafter, nown = q->r1 - q->r0;
    if (!q->node)
        return;
    for (size_t i = 0; i < ng; i++)
        memcpy(q->node[i < nb ? i : i + nown].y, q->src[i]->y, 3 * sizeof(double));
}

void fol_peri_bound_ghost_coefficients(fol_peri *p, int t)
{
    fol_sell_part *q = &p->sell->part[t];
    size_t nb = q->nbefore, ng = nb + q->nafter, nown = q->r1 - q->r0;
    if (!q->node)
        return;
    for (size_t i = 0; i < ng; i++) {
        fol_peri_node *d = &q->node[i < nb ? i : i + nown];
        d->alpha = q->src[i]->alpha;
        d->beta = q->src[i]->beta;
    }
}

int fol_peri_bind(fol_peri *p, fol_nlist *nl, uint8_t *flag, int nparts, fol_error *err)
{
    if (!p->sell && !(p->sell = calloc(1, sizeof *p->sell)))
        return fol_error_set(err, FOL_ENOMEM, "out of memory for the sliced list of %zu cells", p->n);
    fol_sell *s = p->sell;
    size_t n = p->n, nslice = (n + L - 1) / L;
    FOL_FOR(j, n, n >= PAR_MIN, bonded_first_row(p, nl, flag, (size_t)j););
    if (reserve(s, nslice * L, nslice, 0))
        goto nomem;
    s->n = n;
    s->nslice = nslice;
    s->kernel = fol_peri_kernel(p);
    for (size_t j = 0; j < nslice * L; j++)
        s->len[j] = j < n ? (int32_t)(nl->start[j + 1] - nl->start[j]) : 0;
    memset(s->joined, 0, nslice * L);
    int64_t off = 0;
    for (size_t sl = 0; sl < nslice; sl++) {
        int32_t m = 0;
        for (int l = 0; l < L; l++)
            m = s->len[sl * L + l] > m ? s->len[sl * L + l] : m;
        s->off[sl] = off;
        s->slen[sl] = m;
        off += (int64_t)m * L;
    }
    s->off[nslice] = off;
    if (reserve(s, 0, 0, (size_t)off))
        goto nomem;
    FOL_FOR(sl, nslice, n >= PAR_MIN,
        for (int l = 0; l < L; l++) {
            size_t j = (size_t)sl * L + (size_t)l;
            int32_t self = (int32_t)(j < n ? j : (size_t)sl * L); /* padding: a valid node */
            int64_t q0 = j < n ? nl->start[j] : 0;
            for (int32_t t = 0; t < s->slen[sl]; t++) {
                int64_t e = s->off[sl] + (int64_t)t * L + l;
                int real = t < s->len[j];
                s->k[e] = real ? nl->idx[q0 + t] : self;
                s->flag[e] = real && flag ? flag[q0 + t] : 0;
            }
        }
    );
    if (bind_parts(p, nparts))
        goto nomem;
    return FOL_OK;
nomem:
    fol_sell_free(s);
    return fol_error_set(err, FOL_ENOMEM, "out of memory for the sliced list of %zu cells", n);
}

static void unbind_row_flags(const fol_peri *p, const fol_nlist *nl, uint8_t *flag, size_t j)
{
    const fol_sell *s = p->sell;
    size_t sl = j / L, l = j % L;
    for (int32_t t = 0; t < s->len[j]; t++)
        flag[nl->start[j] + t] = s->flag[s->off[sl] + (int64_t)t * L + (int64_t)l];
}

void fol_peri_unbind_flags(const fol_peri *p, const fol_nlist *nl, uint8_t *flag)
{
    long n = (long)p->sell->n;
    FOL_FOR(j, n, n >= PAR_MIN, unbind_row_flags(p, nl, flag, (size_t)j););
}

void fol_peri_clear_joined(fol_peri *p)
{
    if (p->sell && p->sell->joined)
        memset(p->sell->joined, 0, p->sell->n);
}

int fol_peri_bound_parts(const fol_peri *p) { return p->sell ? p->sell->nparts : 1; }

/* The row of local index k of part q. */
static inline size_t row_of_local(const fol_sell_part *q, int32_t k)
{
    size_t kk = (size_t)k, nown = q->r1 - q->r0;
    if (!q->node)
        return kk;
    if (kk < q->nbefore)
        return (size_t)q->ghost[kk];
    if (kk < q->nbefore + nown)
        return kk + fol_sell_part_koff(q);
    return (size_t)q->ghost[kk - nown];
}

/* The bound flags carried over to the entries of nl (fol_peri_rebind): each row's set
 * flags are marked in a per-thread array indexed by neighbour, read back for the new
 * entries, then cleared: O(row length). */
static int carry_bound_flags(const fol_peri *p, const fol_nlist *nl, uint8_t *flag, fol_error *err)
{
    const fol_sell *s = p->sell;
    long n = (long)nl->n;
    int nt = fol_par_worth(n, PAR_MIN) ? omp_get_max_threads() : 1;
    uint8_t *mark = calloc((size_t)nt * (size_t)n + 1, 1);
    if (!mark)
        return fol_error_set(err, FOL_ENOMEM, "out of memory carrying the bond flags of %ld cells", n);
    FOL_FOR(j, n, n >= PAR_MIN,
        const fol_sell_part *q = fol_sell_part_of(s, (size_t)j);
        size_t sl = (size_t)j / L, l = (size_t)j % L;
        const int32_t *k = s->k + s->off[sl] + l;
        const uint8_t *f = s->flag + s->off[sl] + l;
        int32_t len = s->len[j];
        uint8_t *mk = mark + (size_t)(nt > 1 ? omp_get_thread_num() : 0) * (size_t)n;
        for (int32_t t = 0; t < len; t++)
            if (f[(size_t)t * L])
                mk[row_of_local(q, k[(size_t)t * L])] = f[(size_t)t * L];
        for (int64_t e = nl->start[j]; e < nl->start[j + 1]; e++)
            flag[e] = mk[nl->idx[e]];
        for (int32_t t = 0; t < len; t++)
            mk[row_of_local(q, k[(size_t)t * L])] = 0;
    );
    free(mark);
    return FOL_OK;
}

int fol_peri_rebind(fol_peri *p, fol_nlist *nl, int nparts, fol_error *err)
{
    fol_sell *s = p->sell;
    if (!s) /* nothing bound yet: nothing to carry */
        return fol_peri_bind(p, nl, NULL, nparts, err);
    size_t entries = (size_t)nl->start[nl->n];
    if (entries > s->cap_carry) {
        size_t cap = entries + entries / 4 + 64;
        if (grow((void **)&s->carry, cap))
            return fol_error_set(err, FOL_ENOMEM, "out of memory for %zu bond flags", cap);
        s->cap_carry = cap;
    }
    int rc = carry_bound_flags(p, nl, s->carry, err);
    return rc ? rc : fol_peri_bind(p, nl, s->carry, nparts, err);
}
