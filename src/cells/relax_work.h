/* folia internal: the relaxer's workspace and what both dynamics of relax.c share (the
 * overdamped motion of cells/relax_overdamped.c and adaptive dynamic relaxation of
 * cells/relax_adr.c): neighbour lists and bind, the stiffness bounds, the blockwise
 * force maxima and the stop test.
 *
 * Horizons: on entry the cells are reordered along the Morton curve, the lists rebuilt
 * and the bond flags cleared, so each relaxation starts from the horizons of eqn 21 at
 * the entry positions; during it bonds may join a horizon but not leave (sticky flags,
 * see peri.h), which bounds the force jumps and lets it converge.  A bond that joins
 * raises its cells' stiffness: their bounds are raised to it before the next update
 * (fol_relax_update_joined_masses), or an explicit update turns unstable there
 * (doc/validity.md).  Lists are rebuilt (same order, flags carried) when the two largest
 * moves since the last build add up to more than the skin (the most a pair outside the
 * list can have closed in).
 *
 * Determinism: every loop is a static-schedule loop over nodes whose per-node work does
 * not depend on the thread count, and sums are taken over fixed blocks of nodes and
 * then added in block order, so results are bitwise identical for any thread count. */
#ifndef FOLIA_RELAX_WORK_H
#define FOLIA_RELAX_WORK_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "cells/grid.h"
#include "cells/peri.h"
#include "cells/peri_bound.h"
#include "cells/relax.h"

#define FOL_RELAX_PAR_MIN 2048 /* below this many cells, loops run serially */
#define FOL_RELAX_BLOCK 512    /* cells per deterministic partial sum (a multiple of FOL_SELL_LANES) */
/* Fictitious mass of ADR = SAFETY * Gershgorin bound / 4.  The bound is exact for a pair
 * (highest pseudo-frequency omega^2 = 4/SAFETY, stable below 4), and tight in grown
 * clones too: a power iteration put the largest pseudo-frequency at 2.85-3.0 of the 3.2
 * (doc/performance.md).  1.25 converged about as fast as 1 and faster than 2 on 10^4-cell
 * blobs, keeping a margin for the pair.  The overdamped integrators read the bound back
 * from lam (bound = 4 lam / SAFETY). */
#ifndef FOL_RELAX_SAFETY
#define FOL_RELAX_SAFETY 1.25
#endif
#define FOL_RELAX_RUNAWAY 1e6 /* residual growth over its entry value that counts as runaway */

struct fol_relaxer {
    fol_grid *grid;
    fol_nlist nl;        /* candidate list of the last build (bound into peri) */
    fol_peri peri;
    size_t cap;          /* cells allocated in the arrays below */
    double *v;           /* 3n ADR velocities */
    double *f;           /* 3n forces at the current positions */
    double *fold;        /* 3n ADR: forces of the previous iteration (scratch during a rebuild) */
    double *y0;          /* 3n positions at entry (u = y - y0) */
    double *ybuild;      /* 3n positions at the last neighbour-list build */
    double *yn, *fn;     /* 3n overdamped: positions and forces at the start of the step */
    double *ym2;         /* 3n overdamped: the stage before the last (RKC) */
    double *mob;         /* n overdamped: mobility 1 / zeta_j */
    double *lam;         /* n ADR fictitious masses [N/m]: SAFETY/4 times the stiffness bound */
    double *bound;       /* n stiffness bounds (scratch of a mass update) */
    int32_t *rows;       /* n: the rows of a mass update after joins */
    double *rc;          /* n list cutoffs [m] */
    size_t nblk_cap;
    double *bsum;        /* 2 per block: ADR u^T K u, u^T u; overdamped: error, move */
    double *bmax;        /* per block: max |F|^2 */
    double *bdisp;       /* 2 per block: the two largest displacements^2 since the list build */
    long *barg;          /* per block: argmax, or first non-finite cell */
    size_t *babove;      /* per block: cells with |F| at or above tol (stop_share) */
    double above2;       /* (tol E r0^2)^2: the |F|^2 that counts as above tol */
    size_t *bjoin;       /* per block: bonds that joined a horizon in the last pass 1 */
};

/* Arrays for n cells (kept when large enough). */
int fol_relax_reserve(fol_relaxer *r, size_t n, fol_error *err);

/* Rebuild the Verlet lists (and on entry the stiffness bounds), bind them, and compute
 * the forces at the current positions into r->f.  On entry (`entry` 1), reorder the cells
 * along the Morton curve and start with empty sticky flags (horizons of eqn 21 at the
 * current positions); at a refresh (`entry` 2, relax.refresh) the same without the
 * reordering (y0 stays valid); during a relaxation keep the order (every per-cell array
 * stays valid) and carry the flags of bonds formed so far over to the new list. */
int fol_relax_rebuild(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech, double skin,
                      int entry, fol_error *err);

/* After bonds joined a horizon: the masses of the cells whose bound they changed raised
 * to it; returns how many, their rows in r->rows.  pos: the positions of the last pass 1. */
size_t fol_relax_update_joined_masses(fol_relaxer *r, const double *pos);

/* Largest |F_j|^2 of cells [j0, j1) of f and its cell (the first non-finite one wins),
 * and the cells at or above above2. */
void fol_relax_block_max(const double *f, size_t j0, size_t j1, double above2, double *best,
                         long *arg, size_t *above);
/* The per-block results in block order (deterministic): largest |F|^2 and its cell
 * (best, arg), the summed bsum pairs (num, den); either pair may be NULL. */
void fol_relax_reduce_blocks(const fol_relaxer *r, long nblk, double *best, long *arg,
                             double *num, double *den);
/* Cells at or above tol, from the blocks of the last block_max. */
size_t fol_relax_cells_above(const fol_relaxer *r, long nblk);
/* Max |F|^2 of r->f over all cells by blocks, its cell returned; *above as above. */
long fol_relax_max_force(fol_relaxer *r, size_t n, double *fmax2, size_t *above);

/* The stop test (relax.tol, relax.stop_share). */
int fol_relax_converged(const fol_relax_params *rp, double residual, size_t above, size_t n);

/* Rows [j0, j1) of block bk of n cells. */
static inline void fol_relax_block_rows(long bk, size_t n, size_t *j0, size_t *j1)
{
    *j0 = (size_t)bk * FOL_RELAX_BLOCK;
    *j1 = *j0 + FOL_RELAX_BLOCK < n ? *j0 + FOL_RELAX_BLOCK : n;
}

/* Pass 1 of the bound force evaluation over block bk of n cells, its joined bonds into
 * r->bjoin[bk] (the join counts both dynamics read after a sweep). */
static inline void fol_relax_pass1_block(fol_relaxer *r, size_t n, long bk)
{
    size_t j0, j1;
    fol_relax_block_rows(bk, n, &j0, &j1);
    r->bjoin[bk] = fol_peri_bound_pass1(&r->peri, j0, j1);
}

/* The largest and second largest squared move of cell j (d2) kept in *d1, *d2nd. */
static inline void fol_relax_track_move(double d2, double *d1, double *d2nd)
{
    if (!(d2 <= *d1)) {
        *d2nd = *d1;
        *d1 = isfinite(d2) ? d2 : INFINITY; /* NaN counts as infinitely far */
    } else if (d2 > *d2nd) {
        *d2nd = d2;
    }
}

/* 1 when two cells together may have closed the skin since the list build (r->bdisp of
 * nblk blocks): a pair not in the list was at least skin beyond its cutoff then, and its
 * distance has shrunk by at most the sum of the two largest moves (or a move is not
 * finite). */
int fol_relax_need_rebuild(const fol_relaxer *r, long nblk, double skin);

/* Run stmt for each block bk of part t of the bound list (parts start at multiples of
 * FOL_SELL_PART_ROWS, a multiple of FOL_RELAX_BLOCK). */
#define FOL_RELAX_PART_BLOCKS(p, t, bk, stmt)                                            \
    do {                                                                                 \
        size_t fol_j0_, fol_j1_;                                                         \
        fol_peri_part_rows((p), (t), &fol_j0_, &fol_j1_);                                \
        for (long bk = (long)(fol_j0_ / FOL_RELAX_BLOCK);                                \
             bk < (long)((fol_j1_ + FOL_RELAX_BLOCK - 1) / FOL_RELAX_BLOCK); bk++)       \
            stmt;                                                                        \
    } while (0)

_Static_assert(FOL_SELL_PART_ROWS % FOL_RELAX_BLOCK == 0, "parts must hold whole blocks");

/* FOL_ENUMERIC naming the first cell with a non-finite position, or FOL_OK. */
int fol_relax_check_finite(const fol_clone *c, const fol_relax_stats *st, fol_error *err);
/* The error of a diverged relaxation (non-finite force or a runaway residual at cell arg). */
int fol_relax_diverged(const fol_relax_stats *st, double res_entry, const fol_clone *c, long arg,
                       fol_error *err);

/* One relaxation from rest with flags cleared, by each dynamics (entry as in
 * fol_relax_rebuild: 1 the first of fol_relax, 2 a refresh). */
int fol_relax_adr_once(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech,
                       const fol_relax_params *rp, int entry, fol_relax_stats *stats, fol_error *err);
/* ADR's iterations from the state in the relaxer (forces in r->f at the clone's positions,
 * the lists bound) with the masses the caller put in r->lam, until relax.tol; st carries
 * on.  The overdamped relaxation's settling phase. */
int fol_relax_adr_settle(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech,
                         const fol_relax_params *rp, fol_relax_stats *st, fol_error *err);
int fol_relax_overdamped_once(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech,
                              const fol_relax_params *rp, int entry, fol_relax_stats *stats,
                              fol_error *err);

#endif
