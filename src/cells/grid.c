/* grid: cell-list neighbour search over a hashed grid, Morton order, Verlet lists. */
#include "cells/grid.h"
#include "core/par.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifdef _OPENMP
#include <omp.h>
#endif

/* Cells per axis are kept below 2^20 so that x +- 1 still fits in 21 Morton bits. */
#define GRID_MAX_AXIS ((double)((1u << 20) - 4))
/* Cells are made this much larger than the cutoff so that rounding in the binning
 * (relative error ~ 2^20 * 2^-52) can never put two points closer than the cutoff two
 * cells apart. */
#define GRID_MARGIN 1e-8
#define PAR_MIN 2048 /* below this many points, loops run serially */

#if defined(__x86_64__) && defined(__GNUC__)
#define HAVE_VECTOR_SCAN 1
#include <immintrin.h>
#define AVX512 __attribute__((target("avx512f,avx512vl")))
#endif
#define FOL_GRID_CHUNKS 64 /* most threads that scan cells at once */

struct fol_grid {
    size_t n, cap;
    double h;            /* cell side used */
    double cut;          /* the h asked for: the default cutoff */
    double inv_h;
    double lo[3];        /* bounding-box minimum */
    uint64_t *key;       /* Morton key of each slot (sorted) */
    uint64_t *key_tmp;
    size_t *order;       /* slot -> original point (Morton order) */
    size_t *order_tmp;
    size_t *slot_of;     /* point -> slot (identity after reindex) */
    int32_t *cell_of;    /* slot -> occupied-cell index */
    size_t ncell, cap_cell;
    uint64_t *cell_key;  /* occupied cells, ascending key */
    size_t *cell_start;  /* ncell+1 slot offsets */
    int32_t *table;      /* hash table of occupied cells (-1 empty) */
    size_t table_size;   /* power of two */
    int reindexed;
    int vector_scan;     /* scan candidates 8 at a time (AVX-512) */
    /* The points in slot order for the scan (fol_grid_neighbours): x, y, z and cutoff
     * blocks of cap doubles, and the point of each slot. */
    double *sxyzr;
    int32_t *spoint;
    /* One buffer of neighbour indices per chunk of cells (fol_grid_neighbours). */
    struct row_buf { int32_t *idx; size_t cap, len; int failed; } buf[FOL_GRID_CHUNKS];
};

void fol_nlist_init(fol_nlist *nl) { memset(nl, 0, sizeof *nl); }

void fol_nlist_free(fol_nlist *nl)
{
    free(nl->start);
    free(nl->idx);
    memset(nl, 0, sizeof *nl);
}

size_t fol_nlist_bytes(const fol_nlist *nl)
{
    return nl->cap_rows * sizeof(int64_t) + nl->cap_idx * sizeof(int32_t);
}

int fol_grid_create(fol_grid **out, fol_error *err)
{
    *out = calloc(1, sizeof **out);
    if (!*out)
        return fol_error_set(err, FOL_ENOMEM, "out of memory for the neighbour grid");
    fol_grid_set_vector_scan(*out, 1);
    return FOL_OK;
}

int fol_grid_set_vector_scan(fol_grid *g, int on)
{
    int can = 0;
#ifdef HAVE_VECTOR_SCAN
    __builtin_cpu_init();
    can = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl");
#endif
    g->vector_scan = on && can;
    return g->vector_scan;
}

void fol_grid_destroy(fol_grid *g)
{
    if (!g)
        return;
    free(g->key); free(g->key_tmp); free(g->order); free(g->order_tmp); free(g->slot_of);
    free(g->cell_of); free(g->cell_key); free(g->cell_start); free(g->table);
    free(g->sxyzr); free(g->spoint);
    for (int b = 0; b < FOL_GRID_CHUNKS; b++)
        free(g->buf[b].idx);
    free(g);
}

size_t fol_grid_bytes(const fol_grid *g)
{
    if (!g)
        return 0;
    size_t bytes = sizeof *g + g->cap * (2 * sizeof(uint64_t) + 3 * sizeof(size_t) + 2 * sizeof(int32_t) +
                                         4 * sizeof(double)) +
                   g->cap_cell * (sizeof(uint64_t) + sizeof(size_t)) + g->table_size * sizeof(int32_t);
    for (int b = 0; b < FOL_GRID_CHUNKS; b++)
        bytes += g->buf[b].cap * sizeof(int32_t);
    return bytes;
}

const size_t *fol_grid_order(const fol_grid *g) { return g->order; }
double fol_grid_cell(const fol_grid *g) { return g->h; }

void fol_grid_reindex(fol_grid *g)
{
    for (size_t s = 0; s < g->n; s++) {
        g->order[s] = s;
        g->slot_of[s] = s;
    }
    g->reindexed = 1;
}

/* Spread the low 21 bits of v to every third bit. */
static uint64_t spread3(uint64_t v)
{
    v &= 0x1fffff;
    v = (v | v << 32) & 0x1f00000000ffffULL;
    v = (v | v << 16) & 0x1f0000ff0000ffULL;
    v = (v | v << 8) & 0x100f00f00f00f00fULL;
    v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
    v = (v | v << 2) & 0x1249249249249249ULL;
    return v;
}

static uint64_t morton(uint64_t x, uint64_t y, uint64_t z)
{
    return spread3(x) | spread3(y) << 1 | spread3(z) << 2;
}

static size_t hash_slot(uint64_t key, size_t mask)
{
    return (size_t)((key * 0x9E3779B97F4A7C15ULL) >> 17) & mask;
}

static int32_t find_cell(const fol_grid *g, uint64_t key)
{
    size_t mask = g->table_size - 1;
    for (size_t s = hash_slot(key, mask);; s = (s + 1) & mask) {
        int32_t c = g->table[s];
        if (c < 0 || g->cell_key[c] == key)
            return c < 0 ? -1 : c;
    }
}

#define REALLOC(ptr, count, what)                                                      \
    do {                                                                               \
        void *p_ = realloc((ptr), (count) * sizeof *(ptr));                            \
        if (!p_)                                                                       \
            return fol_error_set(err, FOL_ENOMEM, "out of memory for %s (%zu)", what,  \
                                 (size_t)(count));                                    \
        (ptr) = p_;                                                                    \
    } while (0)

static int reserve(fol_grid *g, size_t n, fol_error *err)
{
    if (n <= g->cap)
        return FOL_OK;
    size_t cap = n + n / 4 + 16;
    REALLOC(g->key, cap, "grid keys");
    REALLOC(g->key_tmp, cap, "grid keys");
    REALLOC(g->order, cap, "grid order");
    REALLOC(g->order_tmp, cap, "grid order");
    REALLOC(g->slot_of, cap, "grid slots");
    REALLOC(g->cell_of, cap, "grid cells");
    REALLOC(g->cell_key, cap, "grid cells");
    REALLOC(g->cell_start, cap + 1, "grid cells");
    REALLOC(g->sxyzr, 4 * cap, "grid points");
    REALLOC(g->spoint, cap, "grid points");
    g->cap = cap;
    g->cap_cell = cap;
    return FOL_OK;
}

/* The bounding box of the points (checked finite) and the cell size: h with a margin,
 * or larger where an axis would need more than GRID_MAX_AXIS cells. */
static int grid_box(fol_grid *g, const double *pos, size_t n, double h, fol_error *err)
{
    double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    for (size_t i = 0; i < n; i++)
        for (int a = 0; a < 3; a++) {
            double x = pos[3 * i + a];
            if (!isfinite(x))
                return fol_error_set(err, FOL_ENUMERIC,
                                     "non-finite coordinate %g of point %zu in the grid", x, i);
            if (i == 0 || x < lo[a])
                lo[a] = x;
            if (i == 0 || x > hi[a])
                hi[a] = x;
        }
    double cell = h * (1.0 + GRID_MARGIN);
    for (int a = 0; a < 3; a++)
        if ((hi[a] - lo[a]) / cell > GRID_MAX_AXIS)
            cell = (hi[a] - lo[a]) / GRID_MAX_AXIS;
    g->h = cell;
    g->cut = h;
    g->inv_h = 1.0 / cell;
    memcpy(g->lo, lo, sizeof lo);
    return FOL_OK;
}

/* Morton keys of the points' cells, then a stable LSD radix sort on the bits in use
 * (ties keep index order): g->order, g->slot_of. */
static void sort_by_cell(fol_grid *g, const double *pos, size_t n)
{
    uint64_t maxc = 0;
    for (size_t i = 0; i < n; i++) {
        uint64_t c[3];
        for (int a = 0; a < 3; a++) {
            double t = floor((pos[3 * i + a] - g->lo[a]) * g->inv_h);
            c[a] = (uint64_t)t + 1; /* +1: a neighbour cell coordinate is never negative */
            if (c[a] > maxc)
                maxc = c[a];
        }
        g->key[i] = morton(c[0], c[1], c[2]);
        g->order[i] = i;
    }
    int bits = 0;
    while (bits < 21 && (maxc + 1) >> bits)
        bits++;
    int total = 3 * bits;
    enum { RB = 11, RN = 1 << RB };
    size_t count[RN];
    for (int shift = 0; shift < total; shift += RB) {
        memset(count, 0, sizeof count);
        for (size_t i = 0; i < n; i++)
            count[(g->key[i] >> shift) & (RN - 1)]++;
        size_t sum = 0;
        for (int b = 0; b < RN; b++) {
            size_t t = count[b];
            count[b] = sum;
            sum += t;
        }
        for (size_t i = 0; i < n; i++) {
            size_t d = count[(g->key[i] >> shift) & (RN - 1)]++;
            g->key_tmp[d] = g->key[i];
            g->order_tmp[d] = g->order[i];
        }
        uint64_t *tk = g->key; g->key = g->key_tmp; g->key_tmp = tk;
        size_t *to = g->order; g->order = g->order_tmp; g->order_tmp = to;
    }
    for (size_t s = 0; s < n; s++)
        g->slot_of[g->order[s]] = s;
}

/* Occupied cells (runs of equal keys) and their open-addressing hash table. */
static int index_cells(fol_grid *g, size_t n, fol_error *err)
{
    size_t nc = 0;
    for (size_t s = 0; s < n; s++) {
        if (s == 0 || g->key[s] != g->key[s - 1]) {
            g->cell_key[nc] = g->key[s];
            g->cell_start[nc] = s;
            nc++;
        }
        g->cell_of[s] = (int32_t)(nc - 1);
    }
    g->cell_start[nc] = n;
    g->ncell = nc;
    size_t ts = 16;
    while (ts < 2 * nc)
        ts <<= 1;
    if (ts > g->table_size) {
        REALLOC(g->table, ts, "grid hash table");
        g->table_size = ts;
    }
    ts = g->table_size;
    for (size_t s = 0; s < ts; s++)
        g->table[s] = -1;
    for (size_t c = 0; c < nc; c++) {
        size_t s = hash_slot(g->cell_key[c], ts - 1);
        while (g->table[s] >= 0)
            s = (s + 1) & (ts - 1);
        g->table[s] = (int32_t)c;
    }
    return FOL_OK;
}

int fol_grid_build(fol_grid *g, const double *pos, size_t n, double h, fol_error *err)
{
    if (!(h > 0.0) || !isfinite(h))
        return fol_error_set(err, FOL_EINPUT, "grid cell size must be positive and finite (got %g)", h);
    if (n > (size_t)INT32_MAX)
        return fol_error_set(err, FOL_EINPUT, "too many points for the grid (%zu)", n);
    int rc = reserve(g, n + 1, err);
    if (rc)
        return rc;
    g->n = n;
    g->reindexed = 0;
    if ((rc = grid_box(g, pos, n, h, err)))
        return rc;
    sort_by_cell(g, pos, n);
    return index_cells(g, n, err);
}

/* Occupied neighbour cells (up to 27, fixed order) of the cell holding point p. */
static int neighbour_cells(const fol_grid *g, const double *p, int32_t out[27])
{
    int64_t c[3];
    for (int a = 0; a < 3; a++)
        c[a] = (int64_t)floor((p[a] - g->lo[a]) * g->inv_h) + 1;
    uint64_t sp[3][3]; /* each axis' three coordinates spread once: morton() of the 27 */
    for (int a = 0; a < 3; a++)
        for (int d = 0; d < 3; d++)
            sp[a][d] = spread3((uint64_t)(c[a] + d - 1)) << a;
    int m = 0;
    for (int dz = 0; dz < 3; dz++)
        for (int dy = 0; dy < 3; dy++)
            for (int dx = 0; dx < 3; dx++) {
                int32_t cc = find_cell(g, sp[0][dx] | sp[1][dy] | sp[2][dz]);
                if (cc >= 0)
                    out[m++] = cc;
            }
    return m;
}

/* Scan point i against the given cells: write its neighbours to out, return how many. */
static int64_t scan_row(const fol_grid *g, const double *pos, const double *rc, size_t i,
                        const int32_t *cells, int m, int32_t *out)
{
    const double *pi = pos + 3 * i;
    double xi = pi[0], yi = pi[1], zi = pi[2];
    double rci = rc ? rc[i] : g->cut;
    int64_t cnt = 0;
    for (int q = 0; q < m; q++) {
        size_t s0 = g->cell_start[cells[q]], s1 = g->cell_start[cells[q] + 1];
        for (size_t s = s0; s < s1; s++) {
            size_t j = g->order[s];
            double dx = pos[3 * j] - xi, dy = pos[3 * j + 1] - yi, dz = pos[3 * j + 2] - zi;
            double r = rc ? (rc[j] > rci ? rc[j] : rci) : rci;
            /* branch-free: whether a candidate is kept is unpredictable (1 in 6 on a
             * packed clone); out has room for every candidate (scan_cells) */
            out[cnt] = (int32_t)j;
            cnt += (dx * dx + dy * dy + dz * dz < r * r) & (j != i);
        }
    }
    return cnt;
}

#ifdef HAVE_VECTOR_SCAN
/* scan_row for the point in slot si, 8 candidates at a time from the slot-ordered copy:
 * the same tests in the same order, the kept ones compressed into out. */
AVX512 static int64_t scan_row_avx512(const fol_grid *g, size_t si, const int32_t *cells, int m,
                                      int32_t *out)
{
    const double *X = g->sxyzr, *Y = X + g->cap, *Z = Y + g->cap, *R = Z + g->cap;
    const __m512d xi = _mm512_set1_pd(X[si]), yi = _mm512_set1_pd(Y[si]), zi = _mm512_set1_pd(Z[si]);
    const __m512d rci = _mm512_set1_pd(R[si]);
    const __m256i self = _mm256_set1_epi32(g->spoint[si]);
    int64_t cnt = 0;
    for (int q = 0; q < m; q++) {
        size_t s1 = g->cell_start[cells[q] + 1];
        for (size_t s = g->cell_start[cells[q]]; s < s1; s += 8) {
            __mmask8 lane = s1 - s >= 8 ? 0xFF : (__mmask8)((1u << (s1 - s)) - 1);
            __m512d dx = _mm512_sub_pd(_mm512_maskz_loadu_pd(lane, X + s), xi);
            __m512d dy = _mm512_sub_pd(_mm512_maskz_loadu_pd(lane, Y + s), yi);
            __m512d dz = _mm512_sub_pd(_mm512_maskz_loadu_pd(lane, Z + s), zi);
            __m512d d2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                                       _mm512_mul_pd(dz, dz));
            __m512d r = _mm512_max_pd(_mm512_maskz_loadu_pd(lane, R + s), rci);
            __m256i j = _mm256_maskz_loadu_epi32(lane, g->spoint + s);
            __mmask8 keep = _mm512_mask_cmp_pd_mask(lane, d2, _mm512_mul_pd(r, r), _CMP_LT_OQ) &
                            _mm256_cmpneq_epi32_mask(j, self);
            /* compress in a register, then store all 8 lanes (out has 8 spare entries;
             * a compressing store to memory is slow on AMD cores) */
            _mm256_storeu_si256((__m256i *)(out + cnt), _mm256_maskz_compress_epi32(keep, j));
            cnt += __builtin_popcount(keep);
        }
    }
    return cnt;
}
#endif

/* Rows of the points of occupied cells [c0, c1), in slot order, appended to buffer b;
 * each row's length goes to nl->start[i + 1]. */
static void scan_cells(const fol_grid *g, const double *pos, const double *rc, size_t c0,
                       size_t c1, struct row_buf *b, fol_nlist *nl)
{
    b->len = 0;
    b->failed = 0;
    for (size_t c = c0; c < c1; c++) {
        int32_t cells[27];
        size_t s0 = g->cell_start[c], s1 = g->cell_start[c + 1], most = 0;
        int m = neighbour_cells(g, pos + 3 * g->order[s0], cells);
        for (int q = 0; q < m; q++)
            most += g->cell_start[cells[q] + 1] - g->cell_start[cells[q]];
        for (size_t s = s0; s < s1; s++) {
            if (b->len + most + 8 > b->cap) { /* room for the longest possible row + 8 */
                size_t cap = 2 * (b->len + most + 8) + 1024;
                int32_t *q = realloc(b->idx, cap * sizeof *q);
                if (!q) {
                    b->failed = 1;
                    return;
                }
                b->idx = q;
                b->cap = cap;
            }
            size_t i = g->order[s];
#ifdef HAVE_VECTOR_SCAN
            int64_t cnt = g->vector_scan ? scan_row_avx512(g, s, cells, m, b->idx + b->len)
                                         : scan_row(g, pos, rc, i, cells, m, b->idx + b->len);
#else
            int64_t cnt = scan_row(g, pos, rc, i, cells, m, b->idx + b->len);
#endif
            nl->start[i + 1] = cnt;
            b->len += (size_t)cnt;
        }
    }
}

/* Copy buffer b of cells [c0, c1) to the rows of nl (starts final). */
static void copy_cells(const fol_grid *g, size_t c0, size_t c1, const struct row_buf *b,
                       fol_nlist *nl)
{
    size_t at = 0;
    for (size_t s = g->cell_start[c0]; s < g->cell_start[c1]; s++) {
        size_t i = g->order[s], len = (size_t)(nl->start[i + 1] - nl->start[i]);
        memcpy(nl->idx + nl->start[i], b->idx + at, len * sizeof(int32_t));
        at += len;
    }
}

/* Cells of chunk t of nt (contiguous ranges in key order). */
static void chunk(size_t nc, int t, int nt, size_t *c0, size_t *c1)
{
    *c0 = nc * (size_t)t / (size_t)nt;
    *c1 = nc * (size_t)(t + 1) / (size_t)nt;
}

int fol_grid_neighbours(const fol_grid *g, const double *pos, const double *rc,
                        fol_nlist *nl, fol_error *err)
{
    size_t n = g->n;
    if (rc)
        for (size_t i = 0; i < n; i++)
            if (!(rc[i] <= g->cut))
                return fol_error_set(err, FOL_EINPUT,
                                     "neighbour cutoff %g of point %zu exceeds the grid cell %g",
                                     rc[i], i, g->cut);
    if (n + 1 > nl->cap_rows) {
        size_t cap = n + n / 4 + 16;
        REALLOC(nl->start, cap, "neighbour list rows");
        nl->cap_rows = cap;
    }
    nl->n = n;
    nl->start[0] = 0;
    /* One scan of the points into per-chunk buffers, then the row offsets, then a copy:
     * rows hold the same neighbours in the same order whatever the chunks. */
    struct row_buf *buf = ((fol_grid *)g)->buf;
    size_t nc = g->ncell;
    if (g->vector_scan) { /* the points in slot order (the grid's arrays, not const) */
        double *X = g->sxyzr, *Y = X + g->cap, *Z = Y + g->cap, *R = Z + g->cap;
        int32_t *sp = g->spoint;
        FOL_FOR(s, n, n >= PAR_MIN,
            size_t j = g->order[s];
            X[s] = pos[3 * j];
            Y[s] = pos[3 * j + 1];
            Z[s] = pos[3 * j + 2];
            R[s] = rc ? rc[j] : g->cut;
            sp[s] = (int32_t)j;
        );
    }
    int nt = fol_par_worth((long)n, PAR_MIN) ? omp_get_max_threads() : 1;
    nt = nt < FOL_GRID_CHUNKS ? nt : FOL_GRID_CHUNKS;
    FOL_FOR(c, nt, nt > 1,
        size_t c0, c1;
        chunk(nc, (int)c, nt, &c0, &c1);
        scan_cells(g, pos, rc, c0, c1, &buf[c], nl);
    );
    for (int c = 0; c < nt; c++)
        if (buf[c].failed)
            return fol_error_set(err, FOL_ENOMEM, "out of memory for the neighbours of %zu points", n);
    for (size_t i = 0; i < n; i++)
        nl->start[i + 1] += nl->start[i];
    size_t total = (size_t)nl->start[n];
    if (total + 1 > nl->cap_idx) {
        size_t cap = total + total / 4 + 64;
        REALLOC(nl->idx, cap, "neighbour list");
        nl->cap_idx = cap;
    }
    FOL_FOR(c, nt, nt > 1,
        size_t c0, c1;
        chunk(nc, (int)c, nt, &c0, &c1);
        copy_cells(g, c0, c1, &buf[c], nl);
    );
    return FOL_OK;
}
