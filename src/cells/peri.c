/* peri: linear peridynamic solid forces between cells (eqns 20-34). */
#include "cells/peri.h"
#include "core/par.h"
#include "cells/peri_bound.h"
#include "cells/peri_rows.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PAR_MIN 2048 /* below this many nodes, loops run serially */
#define FOL_PI 3.14159265358979323846

void fol_peri_init(fol_peri *p) { memset(p, 0, sizeof *p); }

void fol_peri_free(fol_peri *p)
{
    free(p->node);
    free(p->m);
    free(p->theta);
    free(p->S);
    free(p->PQ);
    free(p->mark);
    fol_sell_free(p->sell);
    free(p->sell);
    memset(p, 0, sizeof *p);
}

size_t fol_peri_bytes(const fol_peri *p)
{
    return p->cap * (sizeof(fol_peri_node) + 7 * sizeof(double) + 1) +
           (p->sell ? sizeof *p->sell + fol_sell_bytes(p->sell) : 0);
}

int fol_peri_check_params(const fol_mech_params *mp, fol_error *err)
{
    if (!(mp->E > 0.0) || !isfinite(mp->E))
        return fol_error_set(err, FOL_EINPUT, "mech.E must be positive (got %g Pa)", mp->E);
    /* the scene table's range: the relaxation is stable down to nu -> -1, but an auxetic
     * clone settles with nearly coincident cells (doc/tradeoff.md) */
    if (!(mp->nu >= 0.0 && mp->nu <= 0.499))
        return fol_error_set(err, FOL_EINPUT, "mech.nu must lie in [0, 0.499] (got %g)", mp->nu);
    if (!(mp->r0 > 0.0) || !isfinite(mp->r0))
        return fol_error_set(err, FOL_EINPUT, "mech.r0 must be positive (got %g m)", mp->r0);
    if (!(mp->delta0 > 0.0) || !isfinite(mp->delta0))
        return fol_error_set(err, FOL_EINPUT, "mech.delta0 must be positive (got %g)", mp->delta0);
    if (!(mp->s_max > 0.0))
        return fol_error_set(err, FOL_EINPUT, "mech.s_max must be positive (got %g)", mp->s_max);
    return FOL_OK;
}

int fol_peri_setup(fol_peri *p, const fol_clone *c, const fol_mech_params *mp, fol_error *err)
{
    int rc = fol_peri_check_params(mp, err);
    if (rc)
        return rc;
    size_t n = c->n;
    if (n > p->cap) {
        size_t cap = n + n / 4 + 16;
        free(p->node);
        free(p->m);
        free(p->theta);
        free(p->S);
        free(p->PQ);
        free(p->mark);
        p->node = aligned_alloc(64, cap * sizeof(fol_peri_node));
        p->S = malloc(cap * sizeof(double));
        p->PQ = malloc(4 * cap * sizeof(double));
        p->mark = calloc(cap, 1);
        p->m = malloc(cap * sizeof(double));
        p->theta = malloc(cap * sizeof(double));
        if (!p->node || !p->m || !p->theta || !p->S || !p->PQ || !p->mark) {
            fol_peri_free(p);
            return fol_error_set(err, FOL_ENOMEM, "out of memory for %zu peridynamic nodes", n);
        }
        p->cap = cap;
    }
    p->n = n;
    p->K = mp->E / (3.0 * (1.0 - 2.0 * mp->nu));
    p->mu = mp->E / (2.0 * (1.0 + mp->nu));
    p->s_max = mp->s_max;
    p->hz_max = 0.0;
    for (size_t j = 0; j < n; j++) {
        double g1 = 1.0 + c->g[j], r = c->radius[j];
        if (!isfinite(g1) || !(g1 > 0.0) || !(r > 0.0) || !isfinite(r))
            return fol_error_set(err, FOL_EINPUT,
                                 "cell %lld has invalid growth g = %g or radius %g m",
                                 (long long)c->id[j], c->g[j], r);
        fol_peri_node *q = &p->node[j];
        memcpy(q->y, c->pos + 3 * j, sizeof q->y);
        q->a = g1 * r;                                           /* eqn 25 */
        q->hz = 2.0 * g1 * mp->delta0 * mp->r0;                  /* eqn 20 */
        q->dv = g1 * g1 * g1 * (4.0 / 3.0) * FOL_PI * r * r * r;   /* eqn 24, n = 3 */
        q->alpha = q->beta = 0.0;
        p->m[j] = p->theta[j] = 0.0;
        if (q->hz > p->hz_max)
            p->hz_max = q->hz;
    }
    return FOL_OK;
}

/* Where row j's flags are: its entries of a caller's array (stride 1), a lane of the
 * bound list (stride FOL_SELL_LANES), or none (f NULL: eqn 21 as written). */
typedef struct row_flags {
    const uint8_t *f;
    size_t stride;
} row_flags;

static inline row_flags csr_flags(const uint8_t *flag, const fol_nlist *nl, size_t j)
{
    return (row_flags){flag ? flag + nl->start[j] : NULL, 1};
}

static inline row_flags bound_flags(const fol_peri *p, size_t j)
{
    return (row_flags){fol_sell_row_flags(p->sell, j), FOL_SELL_LANES};
}

/* Membership without updating: the flags' state if initialised, else the horizons. */
static inline unsigned horizon_flags(row_flags rf, int64_t t, double d2, double hzj2, double hzk)
{
    unsigned f = rf.f ? rf.f[(size_t)t * rf.stride] : 0u;
    if (f & 0x80u)
        return f & 3u;
    return fol_peri_horizon_bits(d2, hzj2, hzk);
}

/* Entry t (neighbour k) of row j outside the hot passes: its horizon bits (the flags'
 * state, or eqn 21 without flags), kept only for an unbroken bond (eqns 26-28, 30), with
 * its stretch-free length xi, distance d and elongation e.  0: no bond. */
static inline unsigned bond_at(const fol_peri *p, row_flags rf, int64_t t,
                               const fol_peri_node *nj, const double *yj,
                               const fol_peri_node *nk, const double *yk, double *xi, double *d,
                               double *e)
{
    double dx = yk[0] - yj[0], dy = yk[1] - yj[1], dz = yk[2] - yj[2];
    double d2 = dx * dx + dy * dy + dz * dz;
    unsigned fl = horizon_flags(rf, t, d2, nj->hz * nj->hz, nk->hz);
    *xi = nj->a + nk->a;                 /* eqn 25 */
    *d = sqrt(d2);
    *e = *d - *xi;                       /* eqn 30 */
    return fl && *e < p->s_max * *xi ? fl : 0u;
}

/* The reference passes over CSR rows (peri_rows.h). */
static void pass1(fol_peri *p, const fol_nlist *nl, uint8_t *flag, size_t j)
{
    int64_t q0 = nl->start[j];
    fol_peri_pass1_row(p, p->node, j, j, nl->idx + q0, flag ? flag + q0 : NULL, 1, nl->start[j + 1] - q0);
}

static void all_pass1(fol_peri *p, const double *pos, const fol_nlist *nl, uint8_t *flag)
{
    fol_peri_load_positions(p, pos);
    long n = (long)p->n;
    FOL_FOR(j, n, n >= PAR_MIN, pass1(p, nl, flag, (size_t)j););
}

static void pass2(const fol_peri *p, const fol_nlist *nl, const uint8_t *flag, size_t j,
                  double *f)
{
    int64_t q0 = nl->start[j];
    fol_peri_pass2_row(p, p->node, j, nl->idx + q0, flag ? flag + q0 : NULL, 1, nl->start[j + 1] - q0, f);
}

void fol_peri_forces(fol_peri *p, const double *pos, const fol_nlist *nl, uint8_t *flag,
                     double *force)
{
    all_pass1(p, pos, nl, flag);
    long n = (long)p->n;
    FOL_FOR(j, n, n >= PAR_MIN, pass2(p, nl, flag, (size_t)j, force + 3 * j););
}

double fol_peri_energy(fol_peri *p, const double *pos, const fol_nlist *nl, const uint8_t *flag)
{
    fol_peri_load_positions(p, pos);
    for (size_t j = 0; j < p->n; j++) /* pass 1 without touching the caller's flags */
        pass1(p, nl, NULL, j);
    if (flag)
        for (size_t j = 0; j < p->n; j++) {
            /* sticky flags may hold bonds outside the current horizons: redo m, theta */
            const fol_peri_node *nj = &p->node[j];
            double m = 0.0, w = 0.0;
            row_flags rf = csr_flags(flag, nl, j);
            for (int64_t q = nl->start[j]; q < nl->start[j + 1]; q++) {
                const fol_peri_node *nk = &p->node[nl->idx[q]];
                double xi, d, e;
                if (!(bond_at(p, rf, q - nl->start[j], nj, nj->y, nk, nk->y, &xi, &d, &e) & 1))
                    continue;
                m += xi * xi * nk->dv;
                w += xi * e * nk->dv;
            }
            p->m[j] = m;
            p->theta[j] = m > 0.0 ? 3.0 * w / m : 0.0;
        }
    double total = 0.0;
    for (size_t j = 0; j < p->n; j++) {
        const fol_peri_node *nj = &p->node[j];
        double m = p->m[j], th = p->theta[j];
        if (!(m > 0.0))
            continue;
        double dev = 0.0;
        row_flags rf = csr_flags(flag, nl, j);
        for (int64_t q = nl->start[j]; q < nl->start[j + 1]; q++) {
            const fol_peri_node *nk = &p->node[nl->idx[q]];
            double xi, d, e;
            if (!(bond_at(p, rf, q - nl->start[j], nj, nj->y, nk, nk->y, &xi, &d, &e) & 1))
                continue;
            double ed = e - th * xi / 3.0;            /* eqn 32 */
            dev += ed * ed * nk->dv;
        }
        /* W_j = (K/2) theta^2 + (15 mu / (2 m)) sum omega e^d^2 dV */
        total += nj->dv * (0.5 * p->K * th * th + 7.5 * p->mu / m * dev);
    }
    return total;
}

/* Row sums of |d F / d y| bounded bond by bond.  The Hessian of W_j in the bond
 * elongations is beta_j diag(dV) + ((9K - 15 mu)/m_j^2) v v^T with v_k = xi_k dV_k, so its
 * absolute row sums are beta_j dV_k + |9K - 15 mu| v_k S_j / m_j^2, S_j = sum v; each
 * elongation couples two nodes (factor 2), and a bond under force t adds the geometric
 * stiffness |t| / d across it (d floored at xi/4 so near-coincident cells stay finite). */
/* Eqn 33's coefficients of node j from pass 1's m and theta (fol_peri_finish_row). */
static inline void coefficients(const fol_peri *p, size_t j, double *alpha, double *beta)
{
    double m = p->m[j], inv = m > 0.0 ? 1.0 / m : 0.0;
    *alpha = p->theta[j] * (3.0 * p->K - 5.0 * p->mu) * inv;
    *beta = 15.0 * p->mu * inv;
}

/* S_j = sum of xi dV over j's own bonds (the v of the comment above), positions at y[ys j];
 * with tangent masses also P_j and Q_j (fol_peri.PQ) into pq. */
static double row_S(const fol_peri *p, const fol_nlist *nl, row_flags rf, size_t j,
                    const double *y, size_t ys, double *pq)
{
    const fol_peri_node *nj = &p->node[j];
    const double *yj = y + ys * j;
    double s = 0.0, P[3] = {0.0, 0.0, 0.0}, Q = 0.0;
    for (int64_t q = nl->start[j]; q < nl->start[j + 1]; q++) {
        size_t k = (size_t)nl->idx[q];
        const fol_peri_node *nk = &p->node[k];
        const double *yk = y + ys * k;
        double xi, d, e;
        if (!(bond_at(p, rf, q - nl->start[j], nj, yj, nk, yk, &xi, &d, &e) & 1))
            continue;
        double v = xi * nk->dv;
        s += v;
        if (p->masses == FOL_MASSES_TANGENT && d > 0.0) {
            double w = v / d, u0 = yk[0] - yj[0], u1 = yk[1] - yj[1], u2 = yk[2] - yj[2];
            P[0] += w * u0;
            P[1] += w * u1;
            P[2] += w * u2;
            Q += w * (fabs(u0) + fabs(u1) + fabs(u2));
        }
    }
    if (p->masses == FOL_MASSES_TANGENT)
        memcpy(pq, (double[4]){P[0], P[1], P[2], Q}, sizeof(double[4]));
    return s;
}

/* Row j's tangent terms for the bond to k (unit vector u from j to k, distance floored
 * dfl, axial force T along u): into the signed diagonal block D and the absolute
 * off-diagonal row sums off (fol_peri_stiffness with FOL_MASSES_TANGENT).  fl: the bond's
 * horizon bits; the states: j's own (bit 0, centre j) and k's (bit 1, centre k).  The
 * block of column k sums its three parts with their signs; k's state also couples j to
 * k's other bonds, added in absolute value. */
typedef struct tangent_row {
    double D[3][3], off[3];
} tangent_row;

static void tangent_bond(const fol_peri *p, tangent_row *tr, size_t j, size_t k, unsigned fl,
                         const double u[3], double xi, double T, double dfl)
{
    const double dvj = p->node[j].dv, dvk = p->node[k].dv, c9 = 9.0 * p->K - 15.0 * p->mu;
    const double u1 = fabs(u[0]) + fabs(u[1]) + fabs(u[2]);
    double blk[3][3]; /* the block of column k: the bond's geometric stiffness ... */
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) {
            double g = ((a == b) - u[a] * u[b]) * T / dfl;
            tr->D[a][b] += g;
            blk[a][b] = -g;
        }
    if (fl & 1) { /* ... centre j's state: the bond's elongation against all of j's ... */
        double mj = p->m[j], bej = mj > 0.0 ? 15.0 * p->mu / mj : 0.0, Cj = mj > 0.0 ? c9 / (mj * mj) : 0.0;
        const double *Pj = p->PQ + 4 * j;
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) {
                blk[a][b] -= u[b] * dvj * (bej * dvk * u[a] + Cj * xi * dvk * Pj[a]);
                tr->D[a][b] += dvj * bej * dvk * u[a] * u[b];
            }
    }
    if (fl & 2) { /* ... and centre k's, where j is one of k's bonds (unit vector -u) */
        double mk = p->m[k], bek = mk > 0.0 ? 15.0 * p->mu / mk : 0.0, Ck = mk > 0.0 ? c9 / (mk * mk) : 0.0;
        const double *Pk = p->PQ + 4 * k;
        double vj = xi * dvj, rest = Pk[3] - vj * u1; /* Q of k's other bonds: their columns */
        rest = rest > 0.0 ? rest : 0.0;
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++) {
                blk[a][b] += u[a] * dvk * (-bek * dvj * u[b] + Ck * vj * Pk[b]);
                tr->D[a][b] += dvk * (bek * dvj + Ck * vj * vj) * u[a] * u[b];
            }
            tr->off[a] += dvk * fabs(u[a]) * fabs(Ck) * vj * rest;
        }
    }
    for (int a = 0; a < 3; a++)
        tr->off[a] += fabs(blk[a][0]) + fabs(blk[a][1]) + fabs(blk[a][2]);
}

/* The tangent row-sum bound of row j (FOL_MASSES_TANGENT): max over its three rows of the
 * absolute row sums, the diagonal block summed with signs. */
static double row_bound_tangent(const fol_peri *p, const fol_nlist *nl, row_flags rf, size_t j,
                                const double *y, size_t ys)
{
    const fol_peri_node *nj = &p->node[j];
    const double *yj = y + ys * j, *Pj = p->PQ + 4 * j;
    double mj = p->m[j], Cj = mj > 0.0 ? (9.0 * p->K - 15.0 * p->mu) / (mj * mj) : 0.0;
    tangent_row tr = {{{0.0}}, {0.0}};
    for (int a = 0; a < 3; a++) /* centre j: the rank-one part of its diagonal block */
        for (int b = 0; b < 3; b++)
            tr.D[a][b] = nj->dv * Cj * Pj[a] * Pj[b];
    double alj, bej, alk, bek;
    coefficients(p, j, &alj, &bej);
    for (int64_t q = nl->start[j]; q < nl->start[j + 1]; q++) {
        size_t k = (size_t)nl->idx[q];
        const fol_peri_node *nk = &p->node[k];
        const double *yk = y + ys * k;
        double xi, d, e;
        unsigned fl = bond_at(p, rf, q - nl->start[j], nj, yj, nk, yk, &xi, &d, &e);
        if (!fl || !(d > 0.0))
            continue;
        double t = 0.0;
        if (fl & 1)
            t += alj * xi + bej * e;
        if (fl & 2) {
            coefficients(p, k, &alk, &bek);
            t += alk * xi + bek * e;
        }
        double u[3] = {(yk[0] - yj[0]) / d, (yk[1] - yj[1]) / d, (yk[2] - yj[2]) / d};
        tangent_bond(p, &tr, j, k, fl, u, xi, nj->dv * nk->dv * t, d > 0.25 * xi ? d : 0.25 * xi);
    }
    double best = 0.0;
    for (int a = 0; a < 3; a++) {
        double sum = tr.off[a] + fabs(tr.D[a][0]) + fabs(tr.D[a][1]) + fabs(tr.D[a][2]);
        best = sum > best ? sum : best;
    }
    return best;
}

/* The bound of row j from S (of j and its neighbours) and pass 1's m and theta. */
static double row_bound(const fol_peri *p, const fol_nlist *nl, row_flags rf, size_t j,
                        const double *S, const double *y, size_t ys)
{
    if (p->masses == FOL_MASSES_TANGENT)
        return row_bound_tangent(p, nl, rf, j, y, ys);
    double c9 = fabs(9.0 * p->K - 15.0 * p->mu);
    const fol_peri_node *nj = &p->node[j];
    double mj = p->m[j];
    double cj = mj > 0.0 ? c9 * S[j] / (mj * mj) : 0.0;
    double b = 0.0;
    double alj, bej, alk, bek;
    coefficients(p, j, &alj, &bej);
    for (int64_t q = nl->start[j]; q < nl->start[j + 1]; q++) {
        int32_t k = nl->idx[q];
        const fol_peri_node *nk = &p->node[k];
        double xi, d, e;
        unsigned fl = bond_at(p, rf, q - nl->start[j], nj, y + ys * j, nk, y + ys * (size_t)k, &xi,
                              &d, &e);
        if (!fl)
            continue;
        double stiff = 0.0, t = 0.0;
        if (fl & 1) {
            stiff += bej + cj * xi;
            t += alj * xi + bej * e;
        }
        if (fl & 2) {
            double mk = p->m[k];
            double ck = mk > 0.0 ? c9 * S[k] / (mk * mk) : 0.0;
            coefficients(p, (size_t)k, &alk, &bek);
            stiff += bek + ck * xi;
            t += alk * xi + bek * e;
        }
        double dfl = d > 0.25 * xi ? d : 0.25 * xi;
        b += nk->dv * (2.0 * stiff + 2.0 * fabs(t) / dfl);
    }
    return nj->dv * b;
}

/* The stiffness bound from pass 1's m and theta (eqn 33's coefficients recomputed from
 * them with the operations of fol_peri_finish_row, so bitwise those of pass 1), at the
 * positions in p->node, with the flags of a caller's array (flag) or of the bound list
 * (flag NULL and bound_list). */
static void stiffness_after_pass1(fol_peri *p, const fol_nlist *nl, const uint8_t *flag,
                                  int bound_list, double *bound)
{
    long n = (long)p->n;
    const double *y = p->node[0].y;
    size_t ys = sizeof(fol_peri_node) / sizeof(double);
    double *S = p->S;
#define RF(j) (bound_list ? bound_flags(p, (size_t)(j)) : csr_flags(flag, nl, (size_t)(j)))
    FOL_FOR(j, n, n >= PAR_MIN, S[j] = row_S(p, nl, RF(j), (size_t)j, y, ys, p->PQ + 4 * j););
    FOL_FOR(j, n, n >= PAR_MIN, bound[j] = row_bound(p, nl, RF(j), (size_t)j, S, y, ys););
#undef RF
}

void fol_peri_bound_stiffness(fol_peri *p, const fol_nlist *nl, double *bound)
{
    stiffness_after_pass1(p, nl, NULL, 1, bound);
}

size_t fol_peri_joined_bounds(fol_peri *p, const fol_nlist *nl, const double *pos, int32_t *rows,
                              double *bound)
{
    size_t n = p->n, na = 0;
    uint8_t *mk = p->mark, *joined = p->sell->joined;
    /* the marked rows' own bonds changed: their S; they and their neighbours (whose
     * bounds read the marked rows' m, theta and S) are listed once (mark) */
#define ADD_ROW(k) do { if (!mk[k]) { mk[k] = 1; rows[na++] = (int32_t)(k); } } while (0)
    for (size_t j = 0; j < n; j++) {
        if (!joined[j])
            continue;
        joined[j] = 0;
        p->S[j] = row_S(p, nl, bound_flags(p, j), j, pos, 3, p->PQ + 4 * j);
        ADD_ROW(j);
        for (int64_t q = nl->start[j]; q < nl->start[j + 1]; q++)
            ADD_ROW((size_t)nl->idx[q]);
    }
#undef ADD_ROW
    for (size_t i = 0; i < na; i++) {
        size_t j = (size_t)rows[i];
        bound[j] = row_bound(p, nl, bound_flags(p, j), j, p->S, pos, 3);
        mk[j] = 0;
    }
    return na;
}

void fol_peri_stiffness(fol_peri *p, const double *pos, const fol_nlist *nl, uint8_t *flag,
                        double *bound)
{
    all_pass1(p, pos, nl, flag);
    stiffness_after_pass1(p, nl, flag, 0, bound);
}

size_t fol_peri_bound_unbonded(const fol_peri *p, const double *pos, const fol_nlist *nl,
                               uint8_t *lone)
{
    size_t count = 0;
    for (size_t j = 0; j < p->n; j++) {
        unsigned any = 0;
        row_flags rf = bound_flags(p, j);
        for (int64_t q = nl->start[j]; q < nl->start[j + 1] && !any; q++) {
            size_t k = (size_t)nl->idx[q];
            double xi, d, e;
            any = bond_at(p, rf, q - nl->start[j], &p->node[j], pos + 3 * j, &p->node[k],
                          pos + 3 * k, &xi, &d, &e);
        }
        count += !any;
        if (lone)
            lone[j] = !any;
    }
    return count;
}

size_t fol_peri_bound_changed(const fol_peri *p, const double *pos, const fol_nlist *nl)
{
    size_t count = 0;
    row_flags none = {NULL, 1};
    for (size_t j = 0; j < p->n; j++) {
        row_flags rf = bound_flags(p, j);
        for (int64_t q = nl->start[j]; q < nl->start[j + 1]; q++) {
            size_t k = (size_t)nl->idx[q];
            int64_t t = q - nl->start[j];
            double xi, d, e;
            unsigned held = bond_at(p, rf, t, &p->node[j], pos + 3 * j, &p->node[k], pos + 3 * k, &xi, &d, &e);
            unsigned now = bond_at(p, none, t, &p->node[j], pos + 3 * j, &p->node[k], pos + 3 * k, &xi, &d, &e);
            count += held != now;
        }
    }
    return count;
}

size_t fol_peri_bonds(const fol_peri *p, const double *pos, const fol_nlist *nl,
                      const uint8_t *flag)
{
    size_t count = 0;
    for (size_t j = 0; j < p->n; j++) {
        row_flags rf = csr_flags(flag, nl, j);
        for (int64_t q = nl->start[j]; q < nl->start[j + 1]; q++) {
            size_t k = (size_t)nl->idx[q];
            double xi, d, e;
            count += bond_at(p, rf, q - nl->start[j], &p->node[j], pos + 3 * j, &p->node[k],
                             pos + 3 * k, &xi, &d, &e) & 1u;
        }
    }
    return count;
}

void fol_peri_carry_flags(const fol_nlist *old_nl, const uint8_t *old_flag,
                          const fol_nlist *new_nl, uint8_t *new_flag)
{
    long n = (long)new_nl->n;
    FOL_FOR(j, n, n >= PAR_MIN,
        int64_t o0 = old_nl->start[j], o1 = old_nl->start[j + 1];
        for (int64_t q = new_nl->start[j]; q < new_nl->start[j + 1]; q++) {
            uint8_t f = 0;
            for (int64_t o = o0; o < o1; o++)
                if (old_nl->idx[o] == new_nl->idx[q] && old_flag[o]) {
                    f = old_flag[o];
                    break;
                }
            new_flag[q] = f;
        }
    );
}
