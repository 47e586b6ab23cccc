/* folia internal: one row of each force pass (eqns 21-34), for any stride through the
 * row's entries.  The reference passes of peri.c walk a CSR row (stride 1), the portable
 * kernel of peri_kernels.c a lane of a slice (stride FOL_SELL_LANES): the same code, so the
 * same results; the vector kernels in peri_kernels.c repeat these operations in the same
 * order and are tested bitwise against them. */
#ifndef FOLIA_PERI_ROWS_H
#define FOLIA_PERI_ROWS_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "cells/peri.h"

/* Horizon membership of a pair at squared distance d2 (eqn 21 and its dual, eqn 22):
 * bit 0 k in H_j, bit 1 j in H_k. */
static inline unsigned fol_peri_horizon_bits(double d2, double hzj2, double hzk)
{
    return (unsigned)(d2 < hzj2) | (unsigned)(d2 < hzk * hzk) << 1;
}

/* Sticky flags (see peri.h): bit 7 marks them initialised from the horizons; after that a
 * bond can enter a horizon (the bits of `now` that `join` lets through) but not leave it. */
static inline unsigned fol_peri_update_flags(unsigned f, unsigned now, unsigned join)
{
    return f & 0x80u ? f | (now & join) : 0x80u | now;
}

/* The horizon bits an initialised flag may gain at squared distance d2 (relax.joins, enum
 * fol_joins): all (horizon), both only while the pair is within its stretch-free distance
 * xi (contact: a pair that merely passes near another's horizon stays out), none (none:
 * the bond set of the relaxation's entry, a function of the state alone). */
static inline unsigned fol_peri_join_mask(int joins, double d2, double xi)
{
    return joins == FOL_JOINS_HORIZON ? 3u : joins == FOL_JOINS_CONTACT && d2 < xi * xi ? 3u : 0u;
}

/* End of pass 1 for row j (node nj) from its sums m (eqn 29) and w (eqn 31 numerator): m,
 * theta (eqn 31, n = 3) and the force-state coefficients, eqn 33 regrouped as
 * t = omega (alpha xi + beta e), e^d = e - theta xi / 3 (eqn 32). */
static inline void fol_peri_finish_row(fol_peri *p, fol_peri_node *nj, size_t j, double m,
                                       double w)
{
    double inv = m > 0.0 ? 1.0 / m : 0.0; /* one division: this runs per row and iteration */
    double theta = 3.0 * w * inv;
    p->m[j] = m;
    p->theta[j] = theta;
    nj->alpha = theta * (3.0 * p->K - 5.0 * p->mu) * inv;
    nj->beta = 15.0 * p->mu * inv;
}

/* Pass 1 for row j over its len entries k[t s], flags flag[t s] (NULL: eqn 21 as written):
 * weighted volume (eqn 29) and dilation (eqn 31) over H_j with bond damage (eqns 26-28,
 * 30); stores m, theta and the force-state coefficients of eqn 33.  The nodes are read
 * from `node`, which holds row j at index jl and the neighbours at their k (p->node with
 * jl = j, or a part's copy, see peri.h).  Returns the entries whose initialised flags
 * gained a horizon bit (bonds that joined a horizon: see fol_peri_bound_pass1). */
static inline unsigned fol_peri_pass1_row(fol_peri *p, fol_peri_node *node, size_t jl, size_t j,
                                          const int32_t *k, uint8_t *flag, size_t s, int64_t len)
{
    fol_peri_node *nj = &node[jl];
    double xj = nj->y[0], yj = nj->y[1], zj = nj->y[2];
    double hz2 = nj->hz * nj->hz, aj = nj->a, smax = p->s_max;
    double m = 0.0, w = 0.0;
    unsigned joined = 0;
    for (int64_t t = 0; t < len; t++) {
        const fol_peri_node *nk = &node[k[(size_t)t * s]];
        double dx = nk->y[0] - xj, dy = nk->y[1] - yj, dz = nk->y[2] - zj;
        double d2 = dx * dx + dy * dy + dz * dz;
        unsigned f = fol_peri_horizon_bits(d2, hz2, nk->hz);
        if (flag) {
            uint8_t *q = &flag[(size_t)t * s];
            unsigned g = fol_peri_update_flags(*q, f, fol_peri_join_mask(p->joins, d2, aj + nk->a));
            if (g != *q) {
                joined += *q >> 7; /* an initialised flag that changed gained a bit */
                *q = (uint8_t)g;
            }
            f = g;
        }
        if (!(f & 1))
            continue;                               /* k not in H_j (eqn 21) */
        double xi = aj + nk->a;                     /* eqn 25 */
        double e = sqrt(d2) - xi;                   /* eqn 30 */
        if (!(e < smax * xi))
            continue;                               /* eqns 26-28: omega = 0 */
        m += xi * xi * nk->dv;                      /* eqn 29 */
        w += xi * e * nk->dv;                       /* eqn 31 numerator */
    }
    fol_peri_finish_row(p, nj, j, m, w);            /* eqns 31, 33 */
    return joined;
}

/* Pass 2 for row j (pass 1 done on every node): the force on j, gathered by eqn 23 with
 * eqn 34 directions, into f[0..2].  Own bond states (k in H_j) and the reaction states of
 * neighbours (j in H_k) share e and omega, since xi and the distance are symmetric.  Nodes
 * as in pass 1: row j at index j of `node` (local indices keep the order of rows, which the
 * coincident case uses). */
static inline void fol_peri_pass2_row(const fol_peri *p, const fol_peri_node *node, size_t j,
                                      const int32_t *k, const uint8_t *flag, size_t s, int64_t len,
                                      double *f)
{
    const fol_peri_node *nj = &node[j];
    double xj = nj->y[0], yj = nj->y[1], zj = nj->y[2];
    double hz2 = nj->hz * nj->hz, aj = nj->a, smax = p->s_max;
    double alj = nj->alpha, bej = nj->beta;
    double fx = 0.0, fy = 0.0, fz = 0.0;
    for (int64_t t = 0; t < len; t++) {
        if (flag && !(flag[(size_t)t * s] & 3u))
            continue;
        int32_t kk = k[(size_t)t * s];
        const fol_peri_node *nk = &node[kk];
        double dx = nk->y[0] - xj, dy = nk->y[1] - yj, dz = nk->y[2] - zj;
        double d2 = dx * dx + dy * dy + dz * dz;
        unsigned fl = flag ? flag[(size_t)t * s] & 3u : fol_peri_horizon_bits(d2, hz2, nk->hz);
        if (!fl)
            continue;
        double xi = aj + nk->a;                                     /* eqn 25 */
        double d = sqrt(d2);
        double e = d - xi;                                          /* eqn 30 */
        if (!(e < smax * xi))
            continue;                                               /* eqns 26-28 */
        double tj = fl & 1 ? alj * xi + bej * e : 0.0;              /* t_j<jk>, eqn 33 */
        double tk = fl & 2 ? nk->alpha * xi + nk->beta * e : 0.0;   /* t_k<kj>, eqn 33 */
        double tt = (tj + tk) * nk->dv;                             /* eqn 23 */
        if (d > 0.0) {                                              /* eqn 34 */
            double q = tt / d;
            fx += q * dx;
            fy += q * dy;
            fz += q * dz;
        } else {
            fx += (size_t)kk > j ? tt : -tt;   /* coincident: fixed axis, see peri.h */
        }
    }
    f[0] = nj->dv * fx;
    f[1] = nj->dv * fy;
    f[2] = nj->dv * fz;
}

#endif
