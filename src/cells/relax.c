/* relax: adaptive dynamic relaxation (Kilic & Madenci 2010) of a clone to the static
 * equilibrium of eqn 23.
 *
 * Unit pseudo time step; per-node fictitious mass lambda_j = (SAFETY/4) * bound_j with
 * bound_j the stiffness row-sum bound of fol_peri_stiffness; damping
 * c = s 2 sqrt(u^T K u / u^T u) (s = relax.damping, see damping_of) from the diagonal estimate
 * K_ii = -(F_i^n - F_i^{n-1}) / (lambda_i v_i^{n-1/2}), u the displacement since entry;
 * update v^{n+1/2} = ((2 - c) v^{n-1/2} + 2 F^n / lambda) / (2 + c), y += v.
 *
 * Horizons: on entry the cells are reordered along the Morton curve, the lists rebuilt
 * and the bond flags cleared, so each relaxation starts from the horizons of eqn 21 at
 * the entry positions; during it bonds may join a horizon but not leave (sticky flags,
 * see peri.h), which bounds the force jumps and lets it converge.  A bond that joins
 * raises its cells' stiffness: their masses are raised to it before the next update
 * (update_joined_masses), or the update turns unstable there (doc/validity.md).  Lists
 * are rebuilt (same order, flags carried) when the two largest moves since the last
 * build add up to more than the skin (the most a pair outside the list can have closed
 * in).
 *
 * Determinism: every loop is a static-schedule loop over nodes whose per-node work does
 * not depend on the thread count, and sums are taken over fixed blocks of nodes and
 * then added in block order, so results are bitwise identical for any thread count. */
#include "cells/relax.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cells/grid.h"
#include "cells/peri.h"
#include "core/par.h"
#include "cells/peri_bound.h"

#define PAR_MIN 2048     /* below this many cells, loops run serially */
#define BLOCK 512        /* cells per deterministic partial sum (a multiple of FOL_SELL_LANES) */
/* Fictitious mass = SAFETY * Gershgorin bound / 4.  The bound is exact for a pair
 * (highest pseudo-frequency omega^2 = 4/SAFETY, stable below 4), and tight in grown
 * clones too: a power iteration put the largest pseudo-frequency at 2.85-3.0 of the 3.2
 * (doc/performance.md).  1.25 converged about as fast as 1 and faster than 2 on 10^4-cell
 * blobs, keeping a margin for the pair. */
#ifndef FOL_RELAX_SAFETY
#define FOL_RELAX_SAFETY 1.25
#endif
#define SAFETY FOL_RELAX_SAFETY
#define RUNAWAY 1e6      /* residual growth over its entry value that counts as runaway */

struct fol_relaxer {
    fol_grid *grid;
    fol_nlist nl;        /* candidate list of the last build (bound into peri) */
    fol_peri peri;
    size_t cap;          /* cells allocated in the arrays below */
    double *v;           /* 3n velocities */
    double *f;           /* 3n forces at the current positions */
    double *fold;        /* 3n forces of the previous iteration (scratch during a rebuild) */
    double *y0;          /* 3n positions at entry (u = y - y0) */
    double *ybuild;      /* 3n positions at the last neighbour-list build */
    double *lam;         /* n fictitious masses [N/m] */
    double *bound;       /* n stiffness bounds (scratch of a mass update) */
    int32_t *rows;       /* n: the rows of a mass update after joins */
    double *rc;          /* n list cutoffs [m] */
    size_t nblk_cap;
    double *bsum;        /* 2 per block: u^T K u, u^T u */
    double *bmax;        /* per block: max |F|^2 */
    double *bdisp;       /* 2 per block: the two largest displacements^2 since the list build */
    long *barg;          /* per block: argmax, or first non-finite cell */
    size_t *babove;      /* per block: cells with |F| at or above tol (stop_share) */
    double above2;       /* (tol E r0^2)^2: the |F|^2 that counts as above tol */
    size_t *bjoin;       /* per block: bonds that joined a horizon in the last pass 1 */
};

int fol_relaxer_create(fol_relaxer **out, fol_error *err)
{
    fol_relaxer *r = calloc(1, sizeof *r);
    if (!r)
        return fol_error_set(err, FOL_ENOMEM, "out of memory for the relaxer");
    int rc = fol_grid_create(&r->grid, err);
    if (rc) {
        free(r);
        return rc;
    }
    fol_nlist_init(&r->nl);
    fol_peri_init(&r->peri);
    *out = r;
    return FOL_OK;
}

static void free_arrays(fol_relaxer *r)
{
    free(r->v); free(r->f); free(r->fold); free(r->y0); free(r->ybuild);
    free(r->lam); free(r->bound); free(r->rc); free(r->bsum); free(r->bmax); free(r->bdisp);
    free(r->barg); free(r->bjoin); free(r->rows); free(r->babove);
    r->v = r->f = r->fold = r->y0 = r->ybuild = r->lam = r->bound = r->rc = NULL;
    r->bsum = r->bmax = r->bdisp = NULL;
    r->barg = NULL;
    r->bjoin = NULL;
    r->babove = NULL;
    r->rows = NULL;
    r->cap = r->nblk_cap = 0;
}

void fol_relaxer_destroy(fol_relaxer *r)
{
    if (!r)
        return;
    fol_grid_destroy(r->grid);
    fol_nlist_free(&r->nl);
    fol_peri_free(&r->peri);
    free_arrays(r);
    free(r);
}

size_t fol_relaxer_bytes(const fol_relaxer *r)
{
    if (!r)
        return 0;
    return sizeof *r + fol_grid_bytes(r->grid) + fol_nlist_bytes(&r->nl) +
           fol_peri_bytes(&r->peri) + r->cap * (18 * sizeof(double) + sizeof(int32_t)) +
           r->nblk_cap * (5 * sizeof(double) + sizeof(long) + sizeof(size_t));
}

static int reserve(fol_relaxer *r, size_t n, fol_error *err)
{
    size_t nblk = (n + BLOCK - 1) / BLOCK + 1;
    if (n <= r->cap && nblk <= r->nblk_cap)
        return FOL_OK;
    free_arrays(r);
    size_t cap = n + n / 4 + 16;
    nblk = (cap + BLOCK - 1) / BLOCK + 1;
    r->v = malloc(3 * cap * sizeof(double));
    r->f = malloc(3 * cap * sizeof(double));
    r->fold = malloc(3 * cap * sizeof(double));
    r->y0 = malloc(3 * cap * sizeof(double));
    r->ybuild = malloc(3 * cap * sizeof(double));
    r->lam = malloc(cap * sizeof(double));
    r->bound = malloc(cap * sizeof(double));
    r->rows = malloc(cap * sizeof(int32_t));
    r->rc = malloc(cap * sizeof(double));
    r->bsum = malloc(2 * nblk * sizeof(double));
    r->bmax = malloc(nblk * sizeof(double));
    r->bdisp = malloc(2 * nblk * sizeof(double));
    r->barg = malloc(nblk * sizeof(long));
    r->babove = malloc(nblk * sizeof(size_t));
    r->bjoin = malloc(nblk * sizeof(size_t));
    if (!r->v || !r->f || !r->fold || !r->y0 || !r->ybuild || !r->lam || !r->bound || !r->rows ||
        !r->rc || !r->bsum || !r->bmax || !r->bdisp || !r->barg || !r->bjoin ||
        !r->babove) {
        free_arrays(r);
        return fol_error_set(err, FOL_ENOMEM, "out of memory relaxing %zu cells", n);
    }
    r->cap = cap;
    r->nblk_cap = nblk;
    return FOL_OK;
}

/* Fictitious masses from the stiffness bound of the bonds in the horizons now (the flags
 * of the bound list r->nl, m and theta of the last pass 1 at the positions in the nodes).  On
 * entry they are set.  Later, bonds that joined a horizon have raised their cells'
 * stiffness (a surface cell that gained a neighbour): masses then only grow, lam =
 * max(lam, new bound), which keeps the update stable without disturbing the cells whose
 * bound did not change.  A mass left below the stiffness it must bound makes the
 * update unstable on that cell: its oscillation grows until its bonds break and it
 * leaves the clone (doc/validity.md). */
static void update_masses(fol_relaxer *r, size_t n, int entry)
{
    double *bound = r->bound;
    fol_peri_bound_stiffness(&r->peri, &r->nl, bound);
    double bmax = 0.0;
    for (size_t j = 0; j < n; j++)
        if (bound[j] > bmax)
            bmax = bound[j];
    for (size_t j = 0; j < n; j++) {
        double lam = 0.25 * SAFETY * (bound[j] > 0.0 ? bound[j] : bmax > 0.0 ? bmax : 1.0);
        r->lam[j] = entry || lam > r->lam[j] ? lam : r->lam[j];
    }
    fol_peri_clear_joined(&r->peri); /* every bound is current */
}

/* After bonds joined a horizon: the masses of the cells whose bound they changed (the
 * cells of the joined bonds and their neighbours) raised to it, as update_masses would
 * raise them, at the cost of those few rows.  pos: the positions of the last pass 1. */
static void update_joined_masses(fol_relaxer *r, const double *pos)
{
    size_t na = fol_peri_joined_bounds(&r->peri, &r->nl, pos, r->rows, r->bound);
    for (size_t i = 0; i < na; i++) {
        size_t j = (size_t)r->rows[i];
        double lam = 0.25 * SAFETY * r->bound[j];
        if (lam > r->lam[j])
            r->lam[j] = lam;
    }
}

/* Rebuild the Verlet lists (and on entry the fictitious masses), bind them, and compute
 * the forces at the current positions into r->f.  On entry (`entry` 1), reorder the cells
 * along the Morton curve and start with empty sticky flags (horizons of eqn 21 at the
 * current positions); at a refresh (`entry` 2, relax.refresh) the same without the
 * reordering (y0 stays valid); during a relaxation keep the order (v, y0 stay valid) and
 * carry the flags of bonds formed so far over to the new list. */
static int rebuild(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech, double skin,
                   int entry, fol_error *err)
{
    size_t n = c->n;
    fol_peri *p = &r->peri;
    double h = p->hz_max + skin;
    int rc = fol_grid_build(r->grid, c->pos, n, h, err);
    if (rc)
        return rc;
    if (entry == 1) {
        /* fold, v, y0 are set after the entry rebuild: fold is free as scratch */
        rc = fol_clone_permute(c, fol_grid_order(r->grid), r->fold, err);
        if (rc)
            return rc;
        fol_grid_reindex(r->grid);
        rc = fol_peri_setup(p, c, mech, err);
        if (rc)
            return rc;
        for (size_t j = 0; j < n; j++)
            r->rc[j] = p->node[j].hz + skin;
    }
    /* The new list replaces the old one; the bound list still holds the old entries and
     * their sticky flags until the (re)bind below carries them over. */
    fol_nlist *nl = &r->nl;
    rc = fol_grid_neighbours(r->grid, c->pos, r->rc, nl, err);
    if (rc)
        return rc;
    /* Bind (its row order needs the positions in p->node), then the forces: their pass 1
     * leaves m, theta and the updated flags that the stiffness bound needs. */
    fol_peri_load_positions(p, c->pos);
    int nparts = fol_par_worth((long)n, PAR_MIN) ? omp_get_max_threads() : 1; /* per thread */
    rc = entry ? fol_peri_bind(p, nl, NULL, nparts, err) : fol_peri_rebind(p, nl, nparts, err);
    if (rc)
        return rc;
    fol_peri_bound_forces(p, c->pos, r->f);
    update_masses(r, n, entry != 0);
    memcpy(r->ybuild, c->pos, 3 * n * sizeof(double));
    return FOL_OK;
}

/* Largest |F_j|^2 of cells [j0, j1) and its cell (the first non-finite one wins), and the
 * cells with |F_j|^2 >= above2. */
static void block_max(const double *f, size_t j0, size_t j1, double above2, double *best, long *arg,
                      size_t *above)
{
    *best = -1.0;
    *arg = (long)j0;
    size_t na = 0;
    for (size_t j = j0; j < j1; j++) {
        double s = f[3 * j] * f[3 * j] + f[3 * j + 1] * f[3 * j + 1] + f[3 * j + 2] * f[3 * j + 2];
        na += !(s < above2);
        if (!isfinite(s)) {
            *best = INFINITY;
            *arg = (long)j;
            break;
        }
        if (s > *best) {
            *best = s;
            *arg = (long)j;
        }
    }
    *above = na;
}

/* Rayleigh-quotient sums of the damping over cells [j0, j1): u^T K u and u^T u with
 * K_ii = -(F_i - F_i^old) / (lambda_i v_i), u = y - y0. */
static void block_rayleigh(const fol_relaxer *r, const double *f, const double *fo,
                           const double *y, size_t j0, size_t j1, double *num, double *den)
{
    const double *v = r->v, *lam = r->lam, *y0 = r->y0;
    double a = 0.0, b = 0.0;
    for (size_t j = j0; j < j1; j++)
        for (int q = 0; q < 3; q++) {
            size_t i = 3 * j + q;
            double u = y[i] - y0[i];
            if (v[i] != 0.0)
                a += u * u * (-(f[i] - fo[i]) / (lam[j] * v[i]));
            b += u * u;
        }
    *num = a;
    *den = b;
}

/* Damping c = s 2 sqrt(u^T K u / u^T u) from the summed quotient, in [0, 2].  The
 * Rayleigh quotient of u is never below the lowest eigenvalue, and u holds stiffer modes
 * than the slowest one, so s = 1 (Kilic & Madenci) damps the slowest modes past critical;
 * s = 0.5 took 2.5x fewer iterations on a 10^5-cell blob and 18 % fewer in grown clones
 * (doc/performance.md). */
static double damping_of(double scale, double num, double den)
{
    double c = (den > 0.0 && num > 0.0) ? scale * 2.0 * sqrt(num / den) : 0.0;
    return c > 2.0 ? 2.0 : c;
}

/* The per-block results in block order (deterministic): largest |F|^2 and its cell
 * (best, arg), the summed Rayleigh quotient (num, den); either pair may be NULL. */
static void reduce_blocks(const fol_relaxer *r, long nblk, double *best, long *arg, double *num,
                          double *den)
{
    double b = 0.0, sn = 0.0, sd = 0.0;
    long a = 0;
    for (long bk = 0; bk < nblk; bk++) {
        if (best && r->bmax[bk] > b) {
            b = r->bmax[bk];
            a = r->barg[bk];
        }
        if (num) {
            sn += r->bsum[2 * bk];
            sd += r->bsum[2 * bk + 1];
        }
    }
    if (best) {
        *best = b;
        *arg = a;
    }
    if (num) {
        *num = sn;
        *den = sd;
    }
}

/* Cells at or above tol, from the blocks of the last block_max. */
static size_t cells_above(const fol_relaxer *r, long nblk)
{
    size_t a = 0;
    for (long bk = 0; bk < nblk; bk++)
        a += r->babove[bk];
    return a;
}

/* Max |F_j|^2 (or the first non-finite) over all cells, by blocks; *above: the cells at
 * or above tol. */
static long max_force(fol_relaxer *r, size_t n, double *fmax2, size_t *above)
{
    long nblk = (long)((n + BLOCK - 1) / BLOCK), arg;
    FOL_FOR(b, nblk, n >= PAR_MIN,
        size_t j0 = (size_t)b * BLOCK, j1 = j0 + BLOCK < n ? j0 + BLOCK : n;
        block_max(r->f, j0, j1, r->above2, &r->bmax[b], &r->barg[b], &r->babove[b]);
    );
    reduce_blocks(r, nblk, fmax2, &arg, NULL, NULL);
    *above = cells_above(r, nblk);
    return arg;
}

/* Converged: every cell below tol, or (relax.stop_share) at most that share of the n cells
 * at or above it and none at stop_ceiling tol: a relaxation then does not wait on the
 * one creeping cell near a mechanism (doc/performance.md). */
static int converged(const fol_relax_params *rp, double residual, size_t above, size_t n)
{
    if (residual < rp->tol)
        return 1;
    return rp->stop_share > 0.0 && residual < rp->stop_ceiling * rp->tol &&
           (double)above <= rp->stop_share * (double)n;
}

/* Damping of the current state (fixed blocks: deterministic sums). */
static double damping(fol_relaxer *r, const double *y, size_t n, double scale)
{
    long nblk = (long)((n + BLOCK - 1) / BLOCK);
    FOL_FOR(bk, nblk, n >= PAR_MIN,
        size_t j0 = (size_t)bk * BLOCK, j1 = j0 + BLOCK < n ? j0 + BLOCK : n;
        block_rayleigh(r, r->f, r->fold, y, j0, j1, &r->bsum[2 * bk], &r->bsum[2 * bk + 1]);
    );
    double num, den;
    reduce_blocks(r, nblk, NULL, NULL, &num, &den);
    return damping_of(scale, num, den);
}

/* State shared by the threads of one run of iterations (between list rebuilds). */
typedef struct iter_ctx {
    fol_relaxer *r;
    fol_peri *p;
    double *y;           /* positions (the clone's) */
    size_t n;
    long nblk;
    double skin;         /* list skin [m] */
    double fscale;       /* E r0^2 */
    double runaway;      /* residual that counts as divergence */
    const fol_relax_params *rp;
    fol_relax_stats *st;
    double cdamp;        /* damping of the current iteration */
    long arg;            /* cell with the largest force */
    int stop;            /* 1 converged or capped, 2 diverged */
    int rebuild;         /* 1: leave to rebuild the neighbour list */
    int remass;          /* 1: bonds joined a horizon in this iteration */
} iter_ctx;

/* Velocity and position update of block bk (the first step from rest is the half step
 * v^{1/2} = F^0 / (2 lambda)); records the block's largest move since the list build. */
static void update_block(iter_ctx *it, int part, long bk)
{
    fol_relaxer *r = it->r;
    size_t n = it->n, j0 = (size_t)bk * BLOCK, j1 = j0 + BLOCK < n ? j0 + BLOCK : n;
    fol_peri_node *own = fol_peri_part_node(it->p, part, j0); /* the passes' copy of the rows */
    double a = 2.0 - it->cdamp, b = it->st->iterations ? 1.0 / (2.0 + it->cdamp) : 0.25;
    double *v = r->v, *y = it->y;
    const double *f = r->f, *lam = r->lam, *yb = r->ybuild;
    double d1 = 0.0, d2nd = 0.0; /* largest and second largest squared move */
    for (size_t j = j0; j < j1; j++) {
        double il = 2.0 / lam[j], d2 = 0.0;
        for (int q = 0; q < 3; q++) {
            size_t i = 3 * j + q;
            v[i] = (a * v[i] + il * f[i]) * b;
            y[i] += v[i];
            own[j - j0].y[q] = y[i];
            double dd = y[i] - yb[i];
            d2 += dd * dd;
        }
        if (!(d2 <= d1)) {
            d2nd = d1;
            d1 = isfinite(d2) ? d2 : INFINITY;
        } else if (d2 > d2nd) {
            d2nd = d2;
        }
    }
    fol_peri_bound_publish_positions(it->p, j0, j1);
    r->bdisp[2 * bk] = d1;
    r->bdisp[2 * bk + 1] = d2nd;
}

/* 1 when two cells together may have closed the skin since the list build: a pair not
 * in the list was at least skin beyond its cutoff then, and its distance has shrunk by
 * at most the sum of the two largest moves (or a move is not finite). */
static int need_rebuild(iter_ctx *it)
{
    double d1 = 0.0, d2nd = 0.0;
    for (long bk = 0; bk < 2 * it->nblk; bk++) {
        double d = it->r->bdisp[bk];
        if (!(d <= d1)) {
            d2nd = d1;
            d1 = d;
        } else if (d > d2nd) {
            d2nd = d;
        }
    }
    return !(sqrt(d1) + sqrt(d2nd) <= it->skin);
}

/* Run stmt for each block bk of part t of the bound list (parts start at multiples of
 * FOL_SELL_PART_ROWS, a multiple of BLOCK). */
#define FOR_PART_BLOCKS(p, t, bk, stmt)                                                  \
    do {                                                                                 \
        size_t fol_j0_, fol_j1_;                                                         \
        fol_peri_part_rows((p), (t), &fol_j0_, &fol_j1_);                                \
        for (long bk = (long)(fol_j0_ / BLOCK); bk < (long)((fol_j1_ + BLOCK - 1) / BLOCK); bk++) \
            stmt;                                                                        \
    } while (0)
_Static_assert(FOL_SELL_PART_ROWS % BLOCK == 0, "parts must hold whole blocks");

static void pass1_block(iter_ctx *it, long bk)
{
    size_t j0 = (size_t)bk * BLOCK, j1 = j0 + BLOCK < it->n ? j0 + BLOCK : it->n;
    it->r->bjoin[bk] = fol_peri_bound_pass1(it->p, j0, j1);
}

/* Forces of block bk into r->fold (finish_iteration swaps it with r->f: no copy of the
 * previous forces), then its max |F|^2 and the Rayleigh sums of the damping. */
static void force_block(iter_ctx *it, long bk)
{
    fol_relaxer *r = it->r;
    size_t j0 = (size_t)bk * BLOCK, j1 = j0 + BLOCK < it->n ? j0 + BLOCK : it->n;
    double *fnew = r->fold;
    fol_peri_bound_pass2(it->p, j0, j1, fnew);
    block_max(fnew, j0, j1, r->above2, &r->bmax[bk], &r->barg[bk], &r->babove[bk]);
    block_rayleigh(r, fnew, r->f, it->y, j0, j1, &r->bsum[2 * bk], &r->bsum[2 * bk + 1]);
}

static void part_pass1(void *ctx, int t)
{
    iter_ctx *it = ctx;
    FOR_PART_BLOCKS(it->p, t, bk, pass1_block(it, bk));
}

static void part_pass2(void *ctx, int t)
{
    iter_ctx *it = ctx;
    FOR_PART_BLOCKS(it->p, t, bk, force_block(it, bk));
}

static void swap_forces(fol_relaxer *r)
{
    double *t = r->f;
    r->f = r->fold;
    r->fold = t;
}

/* One thread: block sums in block order (deterministic), residual, damping, stop test. */
static void finish_iteration(iter_ctx *it)
{
    fol_relaxer *r = it->r;
    fol_relax_stats *st = it->st;
    st->iterations++;
    swap_forces(r); /* the forces of force_block become current */
    double best, num, den;
    reduce_blocks(r, it->nblk, &best, &it->arg, &num, &den);
    size_t joined = 0;
    for (long bk = 0; bk < it->nblk; bk++)
        joined += r->bjoin[bk];
    st->residual = sqrt(best) / it->fscale;
    it->cdamp = damping_of(it->rp->damping, num, den); /* from the local Rayleigh quotient */
    if (!isfinite(best) || st->residual > it->runaway)
        it->stop = 2;
    else if (converged(it->rp, st->residual, cells_above(r, it->nblk), it->n) ||
             st->iterations >= it->rp->max_iter)
        it->stop = 1;
    else if (joined)
        it->remass = 1;
}

/* Iterations until convergence, the cap, a failure or a rebuild, as thread id of a team
 * of nt (one parallel region; alone: nt = 1).  Thread id runs the parts id, id + nt, ...:
 * each thread writes only its parts' nodes and reads other parts' only in the ghost
 * copies after a barrier; 4 barriers per iteration. */
static void iterate(iter_ctx *it, int id, int nt)
{
    fol_peri *p = it->p;
    int np = fol_peri_bound_parts(p);
    while (1) {
        for (int t = id; t < np; t += nt)
            FOR_PART_BLOCKS(p, t, bk, update_block(it, t, bk));
        fol_par_sync(nt);
        if (need_rebuild(it)) { /* every thread finds the same answer */
            if (id == 0) {
                it->st->iterations++;
                it->rebuild = 1;
            }
            return;
        }
        fol_peri_sweep sw = {it, part_pass1, part_pass2};
        fol_peri_bound_sweep(p, &sw, id, nt);
        fol_par_sync(nt);
        if (id == 0) {
            finish_iteration(it);
            if (it->remass) { /* before the next update uses the new bonds' forces */
                update_joined_masses(it->r, it->y);
                it->st->remasses++;
                it->remass = 0;
            }
        }
        fol_par_sync(nt);
        if (it->stop)
            return;
    }
}

/* What the relaxation did to the clone: the largest move since entry, and the cells
 * (and markers) left without a bond, from the final flags (doc/validity.md). */
static int final_checks(fol_relaxer *r, const fol_clone *c, fol_relax_stats *st, fol_error *err)
{
    size_t n = c->n;
    double m2 = 0.0;
    for (size_t j = 0; j < 3 * n; j += 3) {
        double dx = c->pos[j] - r->y0[j], dy = c->pos[j + 1] - r->y0[j + 1],
               dz = c->pos[j + 2] - r->y0[j + 2];
        double d2 = dx * dx + dy * dy + dz * dz;
        if (d2 > m2)
            m2 = d2;
    }
    st->max_move = sqrt(m2);
    fol_peri *p = &r->peri;
    fol_peri_load_positions(p, c->pos);
    uint8_t *lone = malloc(n);
    if (!lone)
        return fol_error_set(err, FOL_ENOMEM, "out of memory checking %zu cells' bonds", n);
    st->unbonded = (int)fol_peri_bound_unbonded(p, c->pos, &r->nl, lone);
    st->unbonded_markers = 0;
    for (size_t j = 0; j < n && st->unbonded; j++)
        st->unbonded_markers += lone[j] && c->marker[j] >= 0;
    free(lone);
    return FOL_OK;
}

static int check_inputs(const fol_clone *c, const fol_mech_params *mech, const fol_relax_params *rp,
                        fol_error *err)
{
    int rc = fol_peri_check_params(mech, err);
    if (rc)
        return rc;
    if (!(rp->tol > 0.0))
        return fol_error_set(err, FOL_EINPUT, "relax.tol must be positive (got %g)", rp->tol);
    if (rp->max_iter < 0)
        return fol_error_set(err, FOL_EINPUT, "relax.max_iter must be >= 0 (got %d)", rp->max_iter);
    if (!(rp->skin > 0.0) || !isfinite(rp->skin))
        return fol_error_set(err, FOL_EINPUT, "relax.skin must be positive (got %g r0)", rp->skin);
    if (!(rp->damping > 0.0 && rp->damping <= 1.0))
        return fol_error_set(err, FOL_EINPUT, "relax.damping must be in (0, 1] (got %g)", rp->damping);
    if (!(rp->stop_share >= 0.0 && rp->stop_share <= 0.01))
        return fol_error_set(err, FOL_EINPUT, "relax.stop_share must be in [0, 0.01] (got %g)", rp->stop_share);
    if (rp->stop_share > 0.0 && !(rp->stop_ceiling >= 1.0 && isfinite(rp->stop_ceiling)))
        return fol_error_set(err, FOL_EINPUT, "relax.stop_ceiling must be >= 1 (got %g)", rp->stop_ceiling);
    for (size_t j = 0; j < 3 * c->n; j++)
        if (!isfinite(c->pos[j]))
            return fol_error_set(err, FOL_ENUMERIC, "cell %lld has a non-finite position",
                                 (long long)c->id[j / 3]);
    return FOL_OK;
}

/* The neighbour lists rebuilt during a relaxation (the skin used up): the new residual,
 * and *stop = 2 when it ran away, else the damping at the new list. */
static int rebuild_during(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech, const fol_relax_params *rp,
                          double skin, double fscale, double runaway, fol_relax_stats *st, long *arg,
                          size_t *above, double *cdamp, int *stop, fol_error *err)
{
    size_t n = c->n;
    for (size_t j = 0; j < 3 * n; j++)
        if (!isfinite(c->pos[j]))
            return fol_error_set(err, FOL_ENUMERIC,
                                 "relaxation diverged at iteration %d: cell %lld has a non-finite position "
                                 "(residual %.3g)",
                                 st->iterations, (long long)c->id[j / 3], st->residual);
    swap_forces(r); /* fold: the forces before the rebuild; r->f: the new ones */
    int rc = rebuild(r, c, mech, skin, 0, err);
    if (rc)
        return rc;
    st->rebuilds++;
    double f2;
    *arg = max_force(r, n, &f2, above);
    st->residual = sqrt(f2) / fscale;
    if (!isfinite(f2) || st->residual > runaway)
        *stop = 2;
    else
        *cdamp = damping(r, c->pos, n, rp->damping);
    return FOL_OK;
}

static int diverged(const fol_relax_stats *st, double res_entry, const fol_clone *c, long arg, fol_error *err)
{
    if (!isfinite(st->residual))
        return fol_error_set(err, FOL_ENUMERIC, "relaxation diverged at iteration %d: non-finite force on cell %lld",
                             st->iterations, (long long)c->id[arg]);
    return fol_error_set(err, FOL_ENUMERIC, "relaxation diverged at iteration %d: residual %.3g (from %.3g) at cell %lld",
                         st->iterations, st->residual, res_entry, (long long)c->id[arg]);
}

/* One relaxation from rest with flags cleared (horizons of eqn 21 at the current
 * positions); entry 1: the first of fol_relax (reorders the cells, sets y0), 2: a refresh. */
static int relax_once(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech,
                      const fol_relax_params *rp, int entry, fol_relax_stats *stats, fol_error *err)
{
    fol_relax_stats st = {0};
    size_t n = c->n;
    double skin = rp->skin * mech->r0;
    double fscale = mech->E * mech->r0 * mech->r0;
    int rc;
    /* Radii and g may have changed since the last call: always rebuild on entry. */
    if ((rc = rebuild(r, c, mech, skin, entry, err)))
        return rc;
    st.rebuilds = 1;
    double f2;
    r->above2 = rp->tol * fscale * (rp->tol * fscale);
    size_t above;
    long arg = max_force(r, n, &f2, &above);
    st.residual = sqrt(f2) / fscale;
    if (!isfinite(f2))
        return fol_error_set(err, FOL_ENUMERIC, "non-finite force on cell %lld before relaxation",
                             (long long)c->id[arg]);
    double res_entry = st.residual, runaway = RUNAWAY * (res_entry > rp->tol ? res_entry : rp->tol);
    if (entry == 1)
        memcpy(r->y0, c->pos, 3 * n * sizeof(double));
    memset(r->v, 0, 3 * n * sizeof(double));
    double cdamp = 0.0;
    long nblk = (long)((n + BLOCK - 1) / BLOCK);
    int status = FOL_OK;
    while (!status && !converged(rp, st.residual, above, n)) {
        if (st.iterations >= rp->max_iter) {
            st.capped = 1;
            if (rp->on_cap == FOL_CAP_ERROR)
                status = fol_error_set(err, FOL_ECAP,
                                       "relaxation of %zu cells hit the cap of %d iterations "
                                       "with residual %.3g (tol %.3g) at cell %lld",
                                       n, rp->max_iter, st.residual, rp->tol, (long long)c->id[arg]);
            break;
        }
        iter_ctx it = {r, &r->peri, c->pos, n, nblk, skin, fscale, runaway, rp, &st, cdamp, arg, 0, 0, 0};
        if (fol_par_worth((long)n, PAR_MIN)) {
#pragma omp parallel
            iterate(&it, omp_get_thread_num(), omp_get_num_threads());
        } else {
            iterate(&it, 0, 1); /* small clones, or inside an ensemble */
        }
        cdamp = it.cdamp;
        arg = it.arg;
        int stop = it.stop;
        above = cells_above(r, nblk);
        if (it.rebuild)
            status = rebuild_during(r, c, mech, rp, skin, fscale, runaway, &st, &arg, &above, &cdamp, &stop, err);
        if (!status && stop == 2)
            status = diverged(&st, res_entry, c, arg, err);
        /* stop = 1 (tol or the cap reached): the loop's tests say which */
    }
    *stats = st;
    return status;
}

/* relax.refresh: the sticky flags make a relaxed state an equilibrium of the bonds it
 * gathered on its way, which depend on the fictitious dynamics (doc/validity.md).  While
 * they differ from eqn 21's at the relaxed positions, relax again from those: a state
 * that passes is an equilibrium of eqn 21 at its own positions. */
int fol_relax(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech,
              const fol_relax_params *rp, fol_relax_stats *stats, fol_error *err)
{
    fol_relax_stats st = {0}, one = {0}; /* relax_once leaves it on an early failure */
    if (stats)
        *stats = st;
    int rc = check_inputs(c, mech, rp, err);
    size_t n = c->n;
    if (rc || n < 2)
        return rc;
    if ((rc = reserve(r, n, err)))
        return rc;
    /* the force kernel's choice rules the neighbour scan's too (AVX-512 or not) */
    r->peri.kernel = rp->kernel;
    r->peri.masses = rp->masses;
    r->peri.joins = rp->joins;
    fol_grid_set_vector_scan(r->grid, rp->kernel == FOL_KERNEL_AUTO || rp->kernel == FOL_KERNEL_AVX512);
    if ((rc = fol_peri_setup(&r->peri, c, mech, err)))
        return rc;
    for (int pass = 0;; pass++) {
        int status = relax_once(r, c, mech, rp, pass ? 2 : 1, &one, err);
        st.iterations += one.iterations;
        st.rebuilds += one.rebuilds;
        st.remasses += one.remasses;
        st.residual = one.residual;
        st.capped = one.capped;
        if (status) {
            if (stats)
                *stats = st;
            return status;
        }
        if (one.capped)
            break; /* warned (relax.on_cap): no refresh of a state not relaxed */
        st.changed = (int)fol_peri_bound_changed(&r->peri, c->pos, &r->nl);
        if (!st.changed || pass >= rp->refresh)
            break;
        st.refreshes++;
    }
    rc = final_checks(r, c, &st, err);
    if (stats)
        *stats = st;
    return rc;
}
