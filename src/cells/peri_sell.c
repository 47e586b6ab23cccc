/* peri_sell: the force passes of peri.c in a sliced layout for the relaxation loop.
 *
 * The candidate list is copied into slices of FOL_SELL_LANES consecutive rows (sliced
 * ELLPACK): slot t of lane l of slice s is entry t of row 8 s + l, padded to the longest
 * row of the slice.  A slot of all lanes is then one vector: lanes are rows, so each
 * lane sums its row in list order, the same operations in the same order as the scalar
 * passes of peri.c (with -ffp-contract=off, see meson.build): the results are bitwise
 * those of fol_peri_forces, on every kernel and thread count.  Neighbour nodes are
 * fetched whole (one 64-byte line each) and transposed into field vectors, which is
 * cheaper than gathering field by field.
 *
 * Three kernels, chosen at run time: AVX-512 (8 lanes), AVX2 (two groups of 4 lanes) and
 * portable C (each row in turn); fol_peri.kernel chooses one the CPU can run (the
 * command fills it from FOLIA_KERNEL=portable|avx2|avx512). */
#include "cells/peri.h"
#include "core/par.h"
#include "cells/peri_bound.h"
#include "cells/peri_rows.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define L FOL_SELL_LANES
#define PAR_MIN 2048
#define CHUNK 256 /* rows per call of the passes in fol_peri_bound_forces (a multiple of L) */

#if defined(__x86_64__) && defined(__GNUC__)
#define HAVE_VECTOR_KERNELS 1
#include <immintrin.h>
#endif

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
#ifdef HAVE_VECTOR_KERNELS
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

int fol_peri_kernel(const fol_peri *p)
{
    static _Atomic int cached = -1; /* the CPU does not change under us; clones of an
                                       * ensemble bind on several threads at once */
    int best = cached;
    if (best < 0)
        cached = best = cpu_kernel();
    int want = p->kernel;
    /* kernels are ordered: a CPU that runs one runs those below it */
    return want == FOL_KERNEL_AUTO || want > best ? best : want;
}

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

/* Local index base of a part: local = row - koff for its own rows. */
static inline size_t part_koff(const fol_sell_part *q) { return q->r0 - q->nbefore; }

/* The nodes the passes of part q read: its copy, or p->node with one part. */
static inline fol_peri_node *part_nodes(const fol_peri *p, const fol_sell_part *q)
{
    return q->node ? q->node : p->node;
}

/* The part holding row j. */
static const fol_sell_part *part_of(const fol_sell *s, size_t j)
{
    int lo = 0, hi = s->nparts - 1;
    while (lo < hi) {
        int mid = (lo + hi + 1) / 2;
        if (s->part[mid].r0 <= j)
            lo = mid;
        else
            hi = mid - 1;
    }
    return &s->part[lo];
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
    size_t koff = part_koff(q);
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
                fol_sell_part *o = (fol_sell_part *)part_of(s, (size_t)q->ghost[i]);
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
            o->exp[i] = o->node[(size_t)o->exp_row[i] - part_koff(o)];
    }
    for (int t = 0; t < nparts; t++) { /* where each ghost is published */
        fol_sell_part *q = &s->part[t];
        for (size_t i = 0; i < q->nbefore + q->nafter; i++) {
            const fol_sell_part *o = part_of(s, (size_t)q->ghost[i]);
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

void fol_peri_part_rows(const fol_peri *p, int t, size_t *j0, size_t *j1)
{
    *j0 = p->sell->part[t].r0;
    *j1 = p->sell->part[t].r1;
}

fol_peri_node *fol_peri_part_node(fol_peri *p, int t, size_t j)
{
    fol_sell_part *q = &p->sell->part[t];
    return part_nodes(p, q) + (j - part_koff(q));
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
    const fol_sell_part *q = part_of(p->sell, j0);
    if (!q->node)
        return;
    size_t e0, e1, koff = part_koff(q);
    exports_in(q, j0, j1, &e0, &e1);
    for (size_t e = e0; e < e1; e++)
        memcpy(q->exp[e].y, q->node[(size_t)q->exp_row[e] - koff].y, 3 * sizeof(double));
}

/* Pass 1's coefficients of rows [j0, j1) of part q to its exports. */
static void publish_coefficients(const fol_sell_part *q, size_t j0, size_t j1)
{
    size_t e0, e1, koff = part_koff(q);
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
        return kk + part_koff(q);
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
        const fol_sell_part *q = part_of(s, (size_t)j);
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

/* ---- portable kernel: each row in turn along its lane (peri_rows.h) --------------------
 * The slice's few hundred bytes of k and flags stay cached while its L rows are done. */

static size_t pass1_slice_portable(fol_peri *p, fol_peri_node *node, size_t koff, size_t sl)
{
    fol_sell *s = p->sell;
    size_t joined = 0;
    for (size_t l = 0; l < L && sl * L + l < s->n; l++) {
        size_t j = sl * L + l;
        unsigned row = fol_peri_pass1_row(p, node, j - koff, j, s->k + s->off[sl] + l,
                                          s->flag + s->off[sl] + l, L, s->len[j]);
        if (row)
            s->joined[j] = 1;
        joined += row;
    }
    return joined;
}

static void pass2_slice_portable(const fol_peri *p, const fol_peri_node *node, size_t koff,
                                 size_t sl, double *force)
{
    const fol_sell *s = p->sell;
    for (size_t l = 0; l < L && sl * L + l < s->n; l++) {
        size_t j = sl * L + l;
        fol_peri_pass2_row(p, node, j - koff, s->k + s->off[sl] + l, s->flag + s->off[sl] + l, L,
                           s->len[j], force + 3 * j);
    }
}

/* ---- AVX-512 kernel: the same lanes as vectors ---------------------------------------- */

#ifdef HAVE_VECTOR_KERNELS
/* The rows of slice j0 / L as lane indices (past n: row j0, a valid node), local to the
 * part (koff, see part_koff). */
static inline void rows_of(size_t n, size_t j0, size_t koff, int32_t jl[L])
{
    for (int l = 0; l < L; l++)
        jl[l] = (int32_t)((j0 + (size_t)l < n ? j0 + (size_t)l : j0) - koff);
}

/* Pass 1's results of `lanes` lanes from row j0 (past n: none) back to the rows: what
 * fol_peri_finish_row stores, computed by the vector kernels' finish. */
static void store_finished(fol_peri *p, fol_peri_node *node, size_t koff, size_t j0,
                           size_t lanes, const double *m, const double *theta,
                           const double *alpha, const double *beta)
{
    for (size_t l = 0; l < lanes && j0 + l < p->sell->n; l++) {
        p->m[j0 + l] = m[l];
        p->theta[j0 + l] = theta[l];
        node[j0 + l - koff].alpha = alpha[l];
        node[j0 + l - koff].beta = beta[l];
    }
}

/* Pass 2's forces of a slice's lanes (past n: none) back to the rows (per axis, lane
 * order). */
static void store_slice_forces(size_t n, size_t j0, const double v[3][L], double *force)
{
    for (size_t l = 0; l < L && j0 + l < n; l++)
        for (int q = 0; q < 3; q++)
            force[3 * (j0 + l) + q] = v[q][l];
}

#define AVX512 __attribute__((target("avx512f,avx512bw,avx512vl,avx512dq")))

/* Fields of 8 cache-line records base[k[l]] (8 doubles each) as vectors c[field] (8x8
 * transpose); mask selects the fields read. */
AVX512 static inline void load_lines(const double *base, const int32_t *k, __mmask8 mask,
                                     __m512d c[8])
{
    __m512d r[8], t[8], u[8];
    for (int l = 0; l < 8; l++)
        r[l] = _mm512_maskz_load_pd(mask, base + 8 * (size_t)k[l]);
    for (int l = 0; l < 8; l += 2) {
        t[l] = _mm512_unpacklo_pd(r[l], r[l + 1]);     /* fields 0 2 4 6 of rows l, l+1 */
        t[l + 1] = _mm512_unpackhi_pd(r[l], r[l + 1]); /* fields 1 3 5 7 */
    }
    const __m512i lo = _mm512_set_epi64(13, 12, 5, 4, 9, 8, 1, 0);
    const __m512i hi = _mm512_set_epi64(15, 14, 7, 6, 11, 10, 3, 2);
    /* u[0]: field 0|4 rows 0-3, u[1]: 2|6, u[2]: 1|5, u[3]: 3|7; u[4..7] rows 4-7 */
    for (int h = 0; h < 2; h++) {
        u[4 * h + 0] = _mm512_permutex2var_pd(t[4 * h + 0], lo, t[4 * h + 2]);
        u[4 * h + 1] = _mm512_permutex2var_pd(t[4 * h + 0], hi, t[4 * h + 2]);
        u[4 * h + 2] = _mm512_permutex2var_pd(t[4 * h + 1], lo, t[4 * h + 3]);
        u[4 * h + 3] = _mm512_permutex2var_pd(t[4 * h + 1], hi, t[4 * h + 3]);
    }
    c[0] = _mm512_shuffle_f64x2(u[0], u[4], 0x44);
    c[4] = _mm512_shuffle_f64x2(u[0], u[4], 0xEE);
    c[2] = _mm512_shuffle_f64x2(u[1], u[5], 0x44);
    c[6] = _mm512_shuffle_f64x2(u[1], u[5], 0xEE);
    c[1] = _mm512_shuffle_f64x2(u[2], u[6], 0x44);
    c[5] = _mm512_shuffle_f64x2(u[2], u[6], 0xEE);
    c[3] = _mm512_shuffle_f64x2(u[3], u[7], 0x44);
    c[7] = _mm512_shuffle_f64x2(u[3], u[7], 0xEE);
}

/* Node fields as vector indices (fol_peri_node order). */
enum { FX = 0, FY = 1, FZ = 2, FA = 3, FHZ = 4, FDV = 5, FALPHA = 6, FBETA = 7 };

/* Pass 1 reads 6 fields (not alpha, beta, which it writes), pass 2 all 8. */
AVX512 static inline void load_nodes(const fol_peri_node *node, const int32_t *k, int all8,
                                     __m512d c[8])
{
    load_lines((const double *)node, k, all8 ? 0xFF : 0x3F, c);
}

/* fol_peri_finish_row for a slice's lanes at once, with the same operations per lane
 * (one division per lane; the scalar finish was a quarter of this kernel's time). */
AVX512 static void finish_slice_avx512(fol_peri *p, fol_peri_node *node, size_t koff, size_t j0,
                                       __m512d m, __m512d w)
{
    const __m512d c1 = _mm512_set1_pd(3.0 * p->K - 5.0 * p->mu), c2 = _mm512_set1_pd(15.0 * p->mu);
    __mmask8 has = _mm512_cmp_pd_mask(m, _mm512_setzero_pd(), _CMP_GT_OQ);
    __m512d inv = _mm512_maskz_div_pd(has, _mm512_set1_pd(1.0), m);
    __m512d theta = _mm512_mul_pd(_mm512_mul_pd(_mm512_set1_pd(3.0), w), inv);
    double mv[8], tv[8], av[8], bv[8];
    _mm512_storeu_pd(mv, m);
    _mm512_storeu_pd(tv, theta);
    _mm512_storeu_pd(av, _mm512_mul_pd(_mm512_mul_pd(theta, c1), inv));
    _mm512_storeu_pd(bv, _mm512_mul_pd(c2, inv));
    store_finished(p, node, koff, j0, L, mv, tv, av, bv);
}

AVX512 static size_t pass1_slice_avx512(fol_peri *p, fol_peri_node *node, size_t koff, size_t sl)
{
    fol_sell *s = p->sell;
    size_t n = s->n, j0 = sl * L;
    int32_t jl[8];
    rows_of(n, j0, koff, jl);
    __m512d cj[8], ck[8];
    load_nodes(node, jl, 0, cj);
    const __m512d hz2 = _mm512_mul_pd(cj[FHZ], cj[FHZ]), smax = _mm512_set1_pd(p->s_max);
    const __m256i lenv = _mm256_loadu_si256((const __m256i *)(s->len + j0));
    const __m128i one = _mm_set1_epi8(1), two = _mm_set1_epi8(2), top = _mm_set1_epi8((char)0x80);
    __m512d m = _mm512_setzero_pd(), w = _mm512_setzero_pd();
    size_t joined = 0;
    unsigned rows = 0; /* lanes with a joined bond */
    for (int32_t t = 0; t < s->slen[sl]; t++) {
        int64_t e0 = s->off[sl] + (int64_t)t * L;
        __mmask8 valid = _mm256_cmpgt_epi32_mask(lenv, _mm256_set1_epi32(t));
        load_nodes(node, s->k + e0, 0, ck);
        __m512d dx = _mm512_sub_pd(ck[FX], cj[FX]);
        __m512d dy = _mm512_sub_pd(ck[FY], cj[FY]);
        __m512d dz = _mm512_sub_pd(ck[FZ], cj[FZ]);
        __m512d d2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                                   _mm512_mul_pd(dz, dz));
        __mmask8 b0 = _mm512_cmp_pd_mask(d2, hz2, _CMP_LT_OQ);
        __mmask8 b1 = _mm512_cmp_pd_mask(d2, _mm512_mul_pd(ck[FHZ], ck[FHZ]), _CMP_LT_OQ);
        __m512d xi = _mm512_add_pd(cj[FA], ck[FA]);                  /* eqn 25 */
        __m128i fv = _mm_loadl_epi64((const __m128i *)(s->flag + e0));
        __mmask8 ini = (__mmask8)_mm_test_epi8_mask(fv, top);
        __mmask8 jm = p->joins == FOL_JOINS_HORIZON ? (__mmask8)0xff
                      : p->joins == FOL_JOINS_CONTACT ? _mm512_cmp_pd_mask(d2, _mm512_mul_pd(xi, xi), _CMP_LT_OQ)
                                                      : (__mmask8)0; /* fol_peri_join_mask */
        __mmask8 let = (__mmask8)(~ini | jm);
        __mmask8 g0 = (__mmask8)(((ini & _mm_test_epi8_mask(fv, one)) | (b0 & let)) & valid);
        __mmask8 g1 = (__mmask8)(((ini & _mm_test_epi8_mask(fv, two)) | (b1 & let)) & valid);
        __m128i nf = _mm_or_si128(_mm_maskz_mov_epi8(valid, top),
                                  _mm_or_si128(_mm_maskz_mov_epi8(g0, one), _mm_maskz_mov_epi8(g1, two)));
        _mm_storel_epi64((__m128i *)(s->flag + e0), nf);
        unsigned chg = (unsigned)(_mm_cmpneq_epi8_mask(nf, fv) & ini & valid);
        joined += (size_t)__builtin_popcount(chg);
        rows |= chg;
        if (!(g0 | g1))
            continue; /* no lane in a horizon: a row's tail after bonded_first_row */
        __m512d d = _mm512_sqrt_pd(d2);
        __m512d e = _mm512_sub_pd(d, xi);                            /* eqn 30 */
        __mmask8 keep = (__mmask8)((g0 | g1) & _mm512_cmp_pd_mask(e, _mm512_mul_pd(smax, xi), _CMP_LT_OQ));
        __mmask8 own = keep & g0;
        m = _mm512_mask_add_pd(m, own, m, _mm512_mul_pd(_mm512_mul_pd(xi, xi), ck[FDV])); /* eqn 29 */
        w = _mm512_mask_add_pd(w, own, w, _mm512_mul_pd(_mm512_mul_pd(xi, e), ck[FDV]));  /* eqn 31 */
    }
    finish_slice_avx512(p, node, koff, j0, m, w);
    for (int l = 0; rows; l++, rows >>= 1)
        if (rows & 1u)
            s->joined[j0 + (size_t)l] = 1;
    return joined;
}

AVX512 static void pass2_slice_avx512(const fol_peri *p, const fol_peri_node *node, size_t koff,
                                      size_t sl, double *force)
{
    const fol_sell *s = p->sell;
    size_t n = s->n, j0 = sl * L;
    int32_t jl[8];
    rows_of(n, j0, koff, jl);
    __m512d cj[8], ck[8];
    load_nodes(node, jl, 1, cj);
    const __m128i one = _mm_set1_epi8(1), two = _mm_set1_epi8(2);
    const __m512d smax = _mm512_set1_pd(p->s_max);
    const __m256i jv = _mm256_loadu_si256((const __m256i *)jl);
    __m512d fx = _mm512_setzero_pd(), fy = _mm512_setzero_pd(), fz = _mm512_setzero_pd();
    for (int32_t t = 0; t < s->slen[sl]; t++) {
        int64_t e0 = s->off[sl] + (int64_t)t * L;
        __m128i fv = _mm_loadl_epi64((const __m128i *)(s->flag + e0));
        __mmask8 h0 = (__mmask8)_mm_test_epi8_mask(fv, one), h1 = (__mmask8)_mm_test_epi8_mask(fv, two);
        if (!(h0 | h1))
            continue; /* no horizon bit in any lane */
        load_nodes(node, s->k + e0, 1, ck);
        __m512d rx = _mm512_sub_pd(ck[FX], cj[FX]);
        __m512d ry = _mm512_sub_pd(ck[FY], cj[FY]);
        __m512d rz = _mm512_sub_pd(ck[FZ], cj[FZ]);
        __m512d d = _mm512_sqrt_pd(_mm512_add_pd(
            _mm512_add_pd(_mm512_mul_pd(rx, rx), _mm512_mul_pd(ry, ry)), _mm512_mul_pd(rz, rz)));
        __m512d xi = _mm512_add_pd(cj[FA], ck[FA]);                  /* eqn 25 */
        __m512d e = _mm512_sub_pd(d, xi);                            /* eqn 30 */
        __mmask8 keep = (__mmask8)((h0 | h1) & _mm512_cmp_pd_mask(e, _mm512_mul_pd(smax, xi), _CMP_LT_OQ));
        __mmask8 b0 = keep & h0, b1 = keep & h1;                     /* eqns 21-22, 26-28 */
        __m512d tj = _mm512_maskz_mov_pd(b0, _mm512_add_pd(_mm512_mul_pd(cj[FALPHA], xi), _mm512_mul_pd(cj[FBETA], e)));
        __m512d tk = _mm512_maskz_mov_pd(b1, _mm512_add_pd(_mm512_mul_pd(ck[FALPHA], xi), _mm512_mul_pd(ck[FBETA], e)));
        __m512d tt = _mm512_mul_pd(_mm512_add_pd(tj, tk), ck[FDV]);  /* eqns 23, 33 */
        __mmask8 pos = keep & _mm512_cmp_pd_mask(d, _mm512_setzero_pd(), _CMP_GT_OQ);
        __m512d q = _mm512_div_pd(tt, d);                            /* eqn 34 */
        fx = _mm512_mask_add_pd(fx, pos, fx, _mm512_mul_pd(q, rx));
        fy = _mm512_mask_add_pd(fy, pos, fy, _mm512_mul_pd(q, ry));
        fz = _mm512_mask_add_pd(fz, pos, fz, _mm512_mul_pd(q, rz));
        __mmask8 coin = keep & (__mmask8)~pos;
        if (coin) { /* coincident: fixed axis by index, see peri.h */
            __mmask8 up = _mm256_cmpgt_epi32_mask(_mm256_loadu_si256((const __m256i *)(s->k + e0)), jv);
            fx = _mm512_mask_add_pd(fx, coin & up, fx, tt);
            fx = _mm512_mask_sub_pd(fx, coin & (__mmask8)~up, fx, tt);
        }
    }
    double v[3][8];
    _mm512_storeu_pd(v[0], _mm512_mul_pd(cj[FDV], fx));
    _mm512_storeu_pd(v[1], _mm512_mul_pd(cj[FDV], fy));
    _mm512_storeu_pd(v[2], _mm512_mul_pd(cj[FDV], fz));
    store_slice_forces(n, j0, v, force);
}
#endif

/* ---- AVX2 kernel: the slice as two groups of 4 lanes -----------------------------------
 * Without mask registers, a lane's "no contribution" is an added +0.0, which leaves a sum
 * unchanged: the sums start at +0.0 and can never become -0.0. */

#ifdef HAVE_VECTOR_KERNELS
#define AVX2 __attribute__((target("avx2")))

/* 4x4 transpose: c[f][l] = r[l][f]. */
AVX2 static inline void transpose4(const __m256d r[4], __m256d c[4])
{
    __m256d t0 = _mm256_unpacklo_pd(r[0], r[1]), t1 = _mm256_unpackhi_pd(r[0], r[1]);
    __m256d t2 = _mm256_unpacklo_pd(r[2], r[3]), t3 = _mm256_unpackhi_pd(r[2], r[3]);
    c[0] = _mm256_permute2f128_pd(t0, t2, 0x20);
    c[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
    c[2] = _mm256_permute2f128_pd(t0, t2, 0x31);
    c[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}

/* Fields of 4 cache-line records base[k[l]] as vectors c[field]; all8 = 0 reads fields
 * 0-5 only (pass 1's nodes). */
AVX2 static inline void load_lines4(const double *base, const int32_t *k, int all8, __m256d c[8])
{
    __m256d lo[4], hi[4];
    for (int l = 0; l < 4; l++) {
        const double *q = base + 8 * (size_t)k[l];
        lo[l] = _mm256_load_pd(q);
        hi[l] = all8 ? _mm256_load_pd(q + 4) : _mm256_zextpd128_pd256(_mm_load_pd(q + 4));
    }
    transpose4(lo, c);
    transpose4(hi, c + 4);
}

/* 4 flag bytes as 64-bit lanes, and back. */
AVX2 static inline __m256i bytes_to_lanes(const uint8_t *b)
{
    int32_t v;
    memcpy(&v, b, 4);
    return _mm256_cvtepu8_epi64(_mm_cvtsi32_si128(v));
}

AVX2 static inline void lanes_to_bytes(__m256i x, uint8_t *b)
{
    __m128i lo = _mm256_castsi256_si128(x), hi = _mm256_extracti128_si256(x, 1);
    __m128i pk = _mm_packus_epi32(lo, hi);   /* 64-bit lanes hold values < 256 */
    pk = _mm_packus_epi32(pk, pk);
    pk = _mm_packus_epi16(pk, pk);
    int32_t v = _mm_cvtsi128_si32(pk);
    memcpy(b, &v, 4);
}

AVX2 static inline __m256d bits_set(__m256i x, __m256i bit)
{
    return _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(x, bit), bit));
}

/* fol_peri_finish_row for 4 lanes at once (rows j0 .. j0 + 3, those below n), with the
 * same operations per lane; rows without bonds get +0.0 like the scalar code. */
AVX2 static void finish_lanes_avx2(fol_peri *p, fol_peri_node *node, size_t koff, size_t j0,
                                   __m256d m, __m256d w)
{
    const __m256d c1 = _mm256_set1_pd(3.0 * p->K - 5.0 * p->mu), c2 = _mm256_set1_pd(15.0 * p->mu);
    __m256d has = _mm256_cmp_pd(m, _mm256_setzero_pd(), _CMP_GT_OQ);
    __m256d inv = _mm256_and_pd(has, _mm256_div_pd(_mm256_set1_pd(1.0), m));
    __m256d theta = _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(3.0), w), inv);
    double mv[4], tv[4], av[4], bv[4];
    _mm256_storeu_pd(mv, m);
    _mm256_storeu_pd(tv, theta);
    _mm256_storeu_pd(av, _mm256_mul_pd(_mm256_mul_pd(theta, c1), inv));
    _mm256_storeu_pd(bv, _mm256_mul_pd(c2, inv));
    store_finished(p, node, koff, j0, 4, mv, tv, av, bv);
}

AVX2 static size_t pass1_slice_avx2(fol_peri *p, fol_peri_node *node, size_t koff, size_t sl)
{
    fol_sell *s = p->sell;
    size_t n = s->n, j0 = sl * L;
    int32_t jl[8];
    rows_of(n, j0, koff, jl);
    const __m256d smax = _mm256_set1_pd(p->s_max);
    const __m256i one = _mm256_set1_epi64x(1), two = _mm256_set1_epi64x(2), top = _mm256_set1_epi64x(0x80);
    const __m256i three = _mm256_set1_epi64x(3);
    size_t joined = 0;
    unsigned rows = 0; /* lanes with a joined bond */
    for (int g = 0; g < 2; g++) {
        __m256d cj[8], ck[8];
        load_lines4((const double *)node, jl + 4 * g, 0, cj);
        const __m256d hz2 = _mm256_mul_pd(cj[FHZ], cj[FHZ]);
        const __m128i len4 = _mm_loadu_si128((const __m128i *)(s->len + j0 + 4 * g));
        __m256d m = _mm256_setzero_pd(), w = _mm256_setzero_pd();
        for (int32_t t = 0; t < s->slen[sl]; t++) {
            int64_t e0 = s->off[sl] + (int64_t)t * L + 4 * g;
            __m256i valid = _mm256_cvtepi32_epi64(_mm_cmpgt_epi32(len4, _mm_set1_epi32(t)));
            load_lines4((const double *)node, s->k + e0, 0, ck);
            __m256d dx = _mm256_sub_pd(ck[FX], cj[FX]);
            __m256d dy = _mm256_sub_pd(ck[FY], cj[FY]);
            __m256d dz = _mm256_sub_pd(ck[FZ], cj[FZ]);
            __m256d d2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
                                       _mm256_mul_pd(dz, dz));
            __m256i b0 = _mm256_castpd_si256(_mm256_cmp_pd(d2, hz2, _CMP_LT_OQ));
            __m256i b1 = _mm256_castpd_si256(_mm256_cmp_pd(d2, _mm256_mul_pd(ck[FHZ], ck[FHZ]), _CMP_LT_OQ));
            __m256i fv = bytes_to_lanes(s->flag + e0);
            __m256i now = _mm256_or_si256(_mm256_and_si256(b0, one), _mm256_and_si256(b1, two));
            __m256i ini = _mm256_cmpeq_epi64(_mm256_and_si256(fv, top), top);
            __m256d xi = _mm256_add_pd(cj[FA], ck[FA]);                  /* eqn 25 */
            if (p->joins != FOL_JOINS_HORIZON) { /* fol_peri_join_mask */
                __m256i jm = p->joins == FOL_JOINS_CONTACT
                                 ? _mm256_castpd_si256(_mm256_cmp_pd(d2, _mm256_mul_pd(xi, xi), _CMP_LT_OQ))
                                 : _mm256_setzero_si256();
                now = _mm256_and_si256(now, _mm256_or_si256(_mm256_andnot_si256(ini, _mm256_set1_epi64x(-1)), jm));
            }
            __m256i nf = _mm256_or_si256(_mm256_or_si256(_mm256_and_si256(ini, fv), top), now);
            nf = _mm256_and_si256(nf, valid);      /* sticky horizons, see peri.h */
            lanes_to_bytes(nf, s->flag + e0);
            __m256i chg = _mm256_andnot_si256(_mm256_cmpeq_epi64(nf, fv), _mm256_and_si256(ini, valid));
            unsigned cm = (unsigned)_mm256_movemask_pd(_mm256_castsi256_pd(chg));
            joined += (size_t)__builtin_popcount(cm);
            rows |= cm << (4 * g);
            if (_mm256_testz_si256(nf, three))
                continue; /* no lane in a horizon: a row's tail after bonded_first_row */
            __m256d g0 = bits_set(nf, one), g1 = bits_set(nf, two);
            __m256d e = _mm256_sub_pd(_mm256_sqrt_pd(d2), xi);           /* eqn 30 */
            __m256d keep = _mm256_and_pd(_mm256_or_pd(g0, g1),
                                         _mm256_cmp_pd(e, _mm256_mul_pd(smax, xi), _CMP_LT_OQ));
            __m256d own = _mm256_and_pd(keep, g0);
            m = _mm256_add_pd(m, _mm256_and_pd(own, _mm256_mul_pd(_mm256_mul_pd(xi, xi), ck[FDV]))); /* eqn 29 */
            w = _mm256_add_pd(w, _mm256_and_pd(own, _mm256_mul_pd(_mm256_mul_pd(xi, e), ck[FDV])));  /* eqn 31 */
        }
        finish_lanes_avx2(p, node, koff, j0 + 4 * (size_t)g, m, w);
    }
    for (int l = 0; rows; l++, rows >>= 1)
        if (rows & 1u)
            s->joined[j0 + (size_t)l] = 1;
    return joined;
}

AVX2 static void pass2_slice_avx2(const fol_peri *p, const fol_peri_node *node, size_t koff,
                                  size_t sl, double *force)
{
    const fol_sell *s = p->sell;
    size_t n = s->n, j0 = sl * L;
    int32_t jl[8];
    rows_of(n, j0, koff, jl);
    const __m256d smax = _mm256_set1_pd(p->s_max), zero = _mm256_setzero_pd();
    const __m256i one = _mm256_set1_epi64x(1), two = _mm256_set1_epi64x(2);
    double v[3][8];
    for (int g = 0; g < 2; g++) {
        __m256d cj[8], ck[8];
        load_lines4((const double *)node, jl + 4 * g, 1, cj);
        const __m256i jv = _mm256_cvtepi32_epi64(_mm_loadu_si128((const __m128i *)(jl + 4 * g)));
        __m256d fx = zero, fy = zero, fz = zero;
        for (int32_t t = 0; t < s->slen[sl]; t++) {
            int64_t e0 = s->off[sl] + (int64_t)t * L + 4 * g;
            int32_t any;
            memcpy(&any, s->flag + e0, 4);
            if (!(any & 0x03030303))
                continue; /* no horizon bit in any lane */
            __m256i fv = bytes_to_lanes(s->flag + e0);
            __m256d h0 = bits_set(fv, one), h1 = bits_set(fv, two);
            load_lines4((const double *)node, s->k + e0, 1, ck);
            __m256d rx = _mm256_sub_pd(ck[FX], cj[FX]);
            __m256d ry = _mm256_sub_pd(ck[FY], cj[FY]);
            __m256d rz = _mm256_sub_pd(ck[FZ], cj[FZ]);
            __m256d d = _mm256_sqrt_pd(_mm256_add_pd(
                _mm256_add_pd(_mm256_mul_pd(rx, rx), _mm256_mul_pd(ry, ry)), _mm256_mul_pd(rz, rz)));
            __m256d xi = _mm256_add_pd(cj[FA], ck[FA]);                  /* eqn 25 */
            __m256d e = _mm256_sub_pd(d, xi);                            /* eqn 30 */
            __m256d keep = _mm256_and_pd(_mm256_or_pd(h0, h1),
                                         _mm256_cmp_pd(e, _mm256_mul_pd(smax, xi), _CMP_LT_OQ));
            __m256d tj = _mm256_and_pd(_mm256_and_pd(keep, h0),
                                       _mm256_add_pd(_mm256_mul_pd(cj[FALPHA], xi), _mm256_mul_pd(cj[FBETA], e)));
            __m256d tk = _mm256_and_pd(_mm256_and_pd(keep, h1),
                                       _mm256_add_pd(_mm256_mul_pd(ck[FALPHA], xi), _mm256_mul_pd(ck[FBETA], e)));
            __m256d tt = _mm256_mul_pd(_mm256_add_pd(tj, tk), ck[FDV]);  /* eqns 23, 33 */
            __m256d pos = _mm256_and_pd(keep, _mm256_cmp_pd(d, zero, _CMP_GT_OQ));
            __m256d q = _mm256_div_pd(tt, d);                            /* eqn 34 */
            fx = _mm256_add_pd(fx, _mm256_and_pd(pos, _mm256_mul_pd(q, rx)));
            fy = _mm256_add_pd(fy, _mm256_and_pd(pos, _mm256_mul_pd(q, ry)));
            fz = _mm256_add_pd(fz, _mm256_and_pd(pos, _mm256_mul_pd(q, rz)));
            __m256d coin = _mm256_andnot_pd(pos, keep);
            if (_mm256_movemask_pd(coin)) { /* coincident: fixed axis by index, see peri.h */
                __m256i kv = _mm256_cvtepi32_epi64(_mm_loadu_si128((const __m128i *)(s->k + e0)));
                __m256d up = _mm256_castsi256_pd(_mm256_cmpgt_epi64(kv, jv));
                fx = _mm256_add_pd(fx, _mm256_and_pd(_mm256_and_pd(coin, up), tt));
                fx = _mm256_sub_pd(fx, _mm256_and_pd(_mm256_andnot_pd(up, coin), tt));
            }
        }
        _mm256_storeu_pd(v[0] + 4 * g, _mm256_mul_pd(cj[FDV], fx));
        _mm256_storeu_pd(v[1] + 4 * g, _mm256_mul_pd(cj[FDV], fy));
        _mm256_storeu_pd(v[2] + 4 * g, _mm256_mul_pd(cj[FDV], fz));
    }
    store_slice_forces(n, j0, v, force);
}
#endif

size_t fol_peri_bound_pass1(fol_peri *p, size_t j0, size_t j1)
{
    const fol_sell_part *q = part_of(p->sell, j0);
    fol_peri_node *node = part_nodes(p, q);
    size_t koff = part_koff(q), joined = 0;
    for (size_t sl = j0 / L; sl * L < j1; sl++)
        switch (p->sell->kernel) {
#ifdef HAVE_VECTOR_KERNELS
        case FOL_KERNEL_AVX512: joined += pass1_slice_avx512(p, node, koff, sl); break;
        case FOL_KERNEL_AVX2: joined += pass1_slice_avx2(p, node, koff, sl); break;
#endif
        default: joined += pass1_slice_portable(p, node, koff, sl);
        }
    if (q->node)
        publish_coefficients(q, j0, j1);
    return joined;
}

void fol_peri_bound_pass2(const fol_peri *p, size_t j0, size_t j1, double *force)
{
    const fol_sell_part *q = part_of(p->sell, j0);
    const fol_peri_node *node = part_nodes(p, q);
    size_t koff = part_koff(q);
    for (size_t sl = j0 / L; sl * L < j1; sl++)
        switch (p->sell->kernel) {
#ifdef HAVE_VECTOR_KERNELS
        case FOL_KERNEL_AVX512: pass2_slice_avx512(p, node, koff, sl, force); break;
        case FOL_KERNEL_AVX2: pass2_slice_avx2(p, node, koff, sl, force); break;
#endif
        default: pass2_slice_portable(p, node, koff, sl, force);
        }
}

void fol_peri_bound_sweep(fol_peri *p, const fol_peri_sweep *sw, int id, int nt)
{
    int np = p->sell->nparts;
    for (int t = id; t < np; t += nt) {
        fol_peri_bound_ghost_positions(p, t);
        sw->pass1(sw->ctx, t);
    }
    fol_par_sync(nt);
    for (int t = id; t < np; t += nt) {
        fol_peri_bound_ghost_coefficients(p, t);
        sw->pass2(sw->ctx, t);
    }
}

/* The whole parts in one pass each, for fol_peri_bound_forces. */
typedef struct whole_parts {
    fol_peri *p;
    double *force;
} whole_parts;

static void whole_pass1(void *ctx, int t)
{
    whole_parts *w = ctx;
    fol_peri_bound_pass1(w->p, w->p->sell->part[t].r0, w->p->sell->part[t].r1);
}

static void whole_pass2(void *ctx, int t)
{
    whole_parts *w = ctx;
    fol_peri_bound_pass2(w->p, w->p->sell->part[t].r0, w->p->sell->part[t].r1, w->force);
}

/* fol_peri_bound_forces on a bind of several parts: thread id of nt runs parts id,
 * id + nt, ... */
static void bound_forces_parts(fol_peri *p, const double *pos, double *force, int id, int nt)
{
    const fol_sell *s = p->sell;
    for (int t = id; t < s->nparts; t += nt) {
        size_t j0 = s->part[t].r0, j1 = s->part[t].r1;
        fol_peri_node *own = fol_peri_part_node(p, t, j0);
        for (size_t j = j0; j < j1; j++)
            memcpy(own[j - j0].y, pos + 3 * j, 3 * sizeof(double));
        fol_peri_bound_publish_positions(p, j0, j1);
    }
    fol_par_sync(nt);
    whole_parts w = {p, force};
    fol_peri_sweep sw = {&w, whole_pass1, whole_pass2};
    fol_peri_bound_sweep(p, &sw, id, nt);
}

void fol_peri_bound_forces(fol_peri *p, const double *pos, double *force)
{
    long n = (long)p->n, nchunk = (n + CHUNK - 1) / CHUNK;
    if (p->sell->nparts > 1) {
        if (fol_par_worth(n, PAR_MIN)) {
#pragma omp parallel
            bound_forces_parts(p, pos, force, omp_get_thread_num(), omp_get_num_threads());
        } else {
            bound_forces_parts(p, pos, force, 0, 1);
        }
        return;
    }
    fol_peri_load_positions(p, pos);
    FOL_FOR(c, nchunk, n >= PAR_MIN,
            size_t j1 = (size_t)(c + 1) * CHUNK;
            fol_peri_bound_pass1(p, (size_t)c * CHUNK, j1 < (size_t)n ? j1 : (size_t)n););
    FOL_FOR(c, nchunk, n >= PAR_MIN,
            size_t j1 = (size_t)(c + 1) * CHUNK;
            fol_peri_bound_pass2(p, (size_t)c * CHUNK, j1 < (size_t)n ? j1 : (size_t)n, force););
}
