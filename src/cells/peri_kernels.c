/* peri_kernels: the force passes of peri.c over the bound list (cells/peri_bound.c).
 *
 * Slot t of lane l of slice s is entry t of row 8 s + l.  A slot of all lanes is then one
 * vector: lanes are rows, so each lane sums its row in list order, the same operations in the same order as the scalar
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

#ifdef FOL_HAVE_VECTOR_KERNELS
#include <immintrin.h>
#endif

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

#ifdef FOL_HAVE_VECTOR_KERNELS
/* The rows of slice j0 / L as lane indices (past n: row j0, a valid node), local to the
 * part (koff, see fol_sell_part_koff). */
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

#ifdef FOL_HAVE_VECTOR_KERNELS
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
    const fol_sell_part *q = fol_sell_part_of(p->sell, j0);
    fol_peri_node *node = fol_sell_part_nodes(p, q);
    size_t koff = fol_sell_part_koff(q), joined = 0;
    for (size_t sl = j0 / L; sl * L < j1; sl++)
        switch (p->sell->kernel) {
#ifdef FOL_HAVE_VECTOR_KERNELS
        case FOL_KERNEL_AVX512: joined += pass1_slice_avx512(p, node, koff, sl); break;
        case FOL_KERNEL_AVX2: joined += pass1_slice_avx2(p, node, koff, sl); break;
#endif
        default: joined += pass1_slice_portable(p, node, koff, sl);
        }
    if (q->node)
        fol_sell_publish_coefficients(q, j0, j1);
    return joined;
}

void fol_peri_bound_pass2(const fol_peri *p, size_t j0, size_t j1, double *force)
{
    const fol_sell_part *q = fol_sell_part_of(p->sell, j0);
    const fol_peri_node *node = fol_sell_part_nodes(p, q);
    size_t koff = fol_sell_part_koff(q);
    for (size_t sl = j0 / L; sl * L < j1; sl++)
        switch (p->sell->kernel) {
#ifdef FOL_HAVE_VECTOR_KERNELS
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
