/* folia internal: the bound list of peri.h (fol_peri_bind) in its sliced layout, and the
 * protocol of a bound force evaluation split over threads.  relax.c runs the passes
 * itself through this protocol (to reduce its sums as it goes); peri_bound.c (the layout)
 * and peri_kernels.c (the passes) implement it; peri.c reads the sticky flags the bound list owns.  Nothing here is API. */
#ifndef FOLIA_PERI_BOUND_H
#define FOLIA_PERI_BOUND_H

#include <stddef.h>
#include <stdint.h>

#include "cells/peri.h"

/* The vector kernels (AVX2, AVX-512) of cells/peri_kernels.c, chosen at run time. */
#if defined(__x86_64__) && defined(__GNUC__)
#define FOL_HAVE_VECTOR_KERNELS 1
#endif

/* The candidate list in slices of FOL_SELL_LANES rows for the relaxation loop (see
 * fol_peri_bind): slot t of lane l of slice s is entry t of row L s + l, at
 * off[s] + t L + l; rows shorter than the slice's longest are padded. */
#define FOL_SELL_LANES 8

/* Part boundaries of a bound list fall on multiples of this many rows. */
#define FOL_SELL_PART_ROWS 512

/* One thread's share of a bound list (fol_peri_bind with nparts > 1): rows [r0, r1), with
 * its own copy of their nodes and of the neighbour nodes of other parts that they read
 * (ghosts), in a local order that keeps the order of the rows: nbefore ghosts of rows
 * below r0, the part's rows, nafter ghosts of rows from r1 on.  A thread then never
 * writes a cache line that another thread reads in the same pass; on the project's
 * machine a shared node array made two threads no faster than one (doc/performance.md).
 * Ghosts are copied from what the owning part publishes (exp), never from its nodes: a
 * line another core has read comes back slowly, and the owner reads its nodes in every
 * pass.
 * The slots of the part's slices hold local indices: local = global - (r0 - nbefore)
 * for the part's rows. */
typedef struct fol_sell_part {
    size_t r0, r1;             /* rows of the part */
    size_t nbefore, nafter;    /* ghosts below r0, from r1 on */
    fol_peri_node *node;       /* nbefore + (r1 - r0) + nafter nodes (NULL: p->node) */
    int32_t *ghost;            /* row of each ghost, ascending (nbefore + nafter) */
    const fol_peri_node **src; /* where the owning part publishes each ghost */
    int32_t *exp_row;          /* rows of this part that are ghosts elsewhere, ascending */
    fol_peri_node *exp;        /* their published positions and coefficients */
    size_t nexp;
    size_t cap_node, cap_ghost, cap_exp;
} fol_sell_part;

typedef struct fol_sell {
    size_t n, nslice;
    int kernel;           /* fol_peri_kernel at the bind */
    int32_t *len;         /* entries of each row (L nslice rows, 0 past n) */
    int64_t *off;         /* nslice + 1 slot offsets */
    int32_t *slen;        /* slots per lane of each slice */
    int32_t *k;           /* neighbour of each slot (padding: a valid node) */
    uint8_t *flag;        /* the sticky flags of each slot (peri.h): their one copy */
    uint8_t *joined;      /* per row: 1 once a bond of the row joined a horizon in a pass 1
                           * (see fol_peri_joined_bounds) */
    uint8_t *carry;       /* a new list's flags, in its entry order (fol_peri_rebind) */
    size_t cap_rows, cap_slices, cap_slots, cap_carry;
    int nparts;           /* parts of the bind (1: no copies, slots hold rows) */
    fol_sell_part *part;  /* cap_parts parts */
    int cap_parts;
} fol_sell;

void fol_sell_free(fol_sell *s);
size_t fol_sell_bytes(const fol_sell *s);

/* Local index base of a part: local = row - koff for its own rows. */
static inline size_t fol_sell_part_koff(const fol_sell_part *q) { return q->r0 - q->nbefore; }

/* The nodes the passes of part q read: its copy, or p->node with one part. */
static inline fol_peri_node *fol_sell_part_nodes(const fol_peri *p, const fol_sell_part *q)
{
    return q->node ? q->node : p->node;
}

/* The part holding row j. */
static inline const fol_sell_part *fol_sell_part_of(const fol_sell *s, size_t j)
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

/* Pass 1's coefficients of rows [j0, j1) of part q to its exports. */
void fol_sell_publish_coefficients(const fol_sell_part *q, size_t j0, size_t j1);

/* Row j's flags in the bound list: slot t of the row at [t FOL_SELL_LANES]. */
static inline uint8_t *fol_sell_row_flags(const fol_sell *s, size_t j)
{
    return s->flag + s->off[j / FOL_SELL_LANES] + (int64_t)(j % FOL_SELL_LANES);
}

/* The bind's parts (fol_peri_bind's nparts, as it split the rows). */
int fol_peri_bound_parts(const fol_peri *p);

/* The two passes of a bound force evaluation over the parts of thread id of nt, once the
 * positions are published: per part ghost positions then pass 1, a barrier, per part
 * ghost coefficients then pass 2.  pass1(ctx, t) and pass2(ctx, t) run the pass over
 * part t's rows (blockwise, say, to reduce as they go); the one copy of the protocol,
 * for fol_peri_bound_forces and the relaxation loop. */
typedef struct fol_peri_sweep {
    void *ctx;
    void (*pass1)(void *ctx, int t);
    void (*pass2)(void *ctx, int t);
} fol_peri_sweep;
void fol_peri_bound_sweep(fol_peri *p, const fol_peri_sweep *sw, int id, int nt);
/* Rows [*j0, *j1) of part t of the bind. */
void fol_peri_part_rows(const fol_peri *p, int t, size_t *j0, size_t *j1);
/* Part t's node of its row j (where the passes read its position). */
fol_peri_node *fol_peri_part_node(fol_peri *p, int t, size_t j);
void fol_peri_bound_publish_positions(fol_peri *p, size_t j0, size_t j1);
void fol_peri_bound_ghost_positions(fol_peri *p, int t);
void fol_peri_bound_ghost_coefficients(fol_peri *p, int t);
/* Pass 1 returns how many bonds joined a horizon in it (initialised flags that gained a
 * bit) and marks their rows (sell.joined): the stiffness of their cells rose, which a
 * relaxation must follow (relax.c, fol_peri_joined_bounds). */
size_t fol_peri_bound_pass1(fol_peri *p, size_t j0, size_t j1);
void fol_peri_bound_pass2(const fol_peri *p, size_t j0, size_t j1, double *force);

#endif
