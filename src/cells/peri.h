/* folia: peridynamic cell-cell forces (paper appendix A.1, eqns 20-34, Table 1).
 *
 * Linear peridynamic solid (state based), one node per cell, horizons in the current
 * configuration.  For node j and a neighbour k in the candidate list:
 *   delta*_j = 2 (1+g_j) delta0 r0                 horizon radius       (eqn 20)
 *   k in H_j  iff  |y_k - y_j| < delta*_j            (eqn 21; dual horizon eqn 22)
 *   dV_j = (1+g_j)^3 (4/3) pi r_j^3                  cell volume          (eqn 24)
 *   xi_jk = (1+g_j) r_j + (1+g_k) r_k                stretch-free length  (eqn 25)
 *   e = |y_k - y_j| - xi, omega = [e/xi < s_max]     (eqns 26-28, 30)
 *   m_j, theta_j, e^d, t_j                           (eqns 29, 31-33)
 * and the force on cell j is dV_j times the force density of eqn 23:
 *   F_j = dV_j sum_k dV_k u_jk ( [k in H_j] t_j<jk> + [j in H_k] t_k<kj> ),
 * u_jk = (y_k - y_j)/|y_k - y_j|.  With fixed horizons and no breaking, F = -grad E for
 * E = sum_j dV_j W_j, W_j = (K/2) theta_j^2 + (15 mu / (2 m_j)) sum_k omega e^d^2 dV_k.
 * Coincident cells (distance exactly 0) use u_jk = +x if k > j and -x if k < j (by
 * index), so a compressed coincident pair is pushed apart deterministically.
 *
 * The candidate list (fol_nlist, from the grid) must hold, for each j, every k with
 * |y_k - y_j| < max(delta*_j, delta*_k); it may hold more (a Verlet skin).  Forces are
 * gathered per node in list order, so results are bitwise independent of threads. */
#ifndef FOLIA_PERI_H
#define FOLIA_PERI_H

#include <stddef.h>
#include <stdint.h>

#include "folia/clone.h"
#include "folia/error.h"
#include "folia/kernel.h"
#include "cells/grid.h"
#include "folia/params.h"

/* Per-node data packed into one cache line for the gather loops. */
typedef struct fol_peri_node {
    double y[3];   /* current position [m] */
    double a;      /* (1+g) r: this node's share of xi (eqn 25) [m] */
    double hz;     /* horizon radius delta* (eqn 20) [m] */
    double dv;     /* volume dV (eqn 24) [m^3] */
    double alpha;  /* theta (3K - 5 mu) / m: t = omega (alpha xi + beta e) (eqn 33) */
    double beta;   /* 15 mu / m */
} fol_peri_node;

typedef struct fol_peri {
    size_t n, cap;
    fol_peri_node *node;  /* n nodes, 64-byte aligned */
    double *m;            /* weighted volume m_j (eqn 29) of the last evaluation */
    double *theta;        /* dilation theta_j (eqn 31) of the last evaluation */
    double *S;            /* n: sum of xi dV over each node's own bonds at the last stiffness
                           * bound (fol_peri_joined_bounds keeps it current) */
    double *PQ;           /* 4n: with FOL_MASSES_TANGENT, P = sum xi dV u and Q = sum xi dV |u|_1
                           * over each node's own bonds (u the unit bond vector) at that bound */
    int masses;           /* enum fol_masses (folia/params.h): the bound fol_peri_stiffness gives */
    int joins;            /* enum fol_joins (folia/params.h): bonds that may join a horizon */
    uint8_t *mark;        /* n bytes of scratch, all 0 between calls */
    struct fol_sell *sell; /* the bound list (fol_peri_bind; NULL before the first) */
    int kernel;           /* FOL_KERNEL_*: AUTO picks the best the CPU runs */
    double K, mu;         /* bulk and shear modulus [Pa] */
    double s_max;         /* eqn 27 */
    double hz_max;        /* largest horizon radius [m] */
} fol_peri;

void fol_peri_init(fol_peri *p);
void fol_peri_free(fol_peri *p);
size_t fol_peri_bytes(const fol_peri *p);

/* Check mechanical parameters (E > 0, -1 < nu < 0.5, r0 > 0, delta0 > 0, s_max > 0). */
int fol_peri_check_params(const fol_mech_params *mp, fol_error *err);

/* Per-cell constants from the clone's g and radius (eqns 20, 24, 25) and positions.
 * Call after every change of g, radius or cell count or order. */
int fol_peri_setup(fol_peri *p, const fol_clone *c, const fol_mech_params *mp, fol_error *err);

/* Bond flags, one byte per candidate-list entry (row j, neighbour k): bit 0 set when
 * k is in H_j, bit 1 when j is in H_k.  The evaluations below take `flag`:
 *   NULL      horizons from the current positions at every evaluation (eqn 21 as written);
 *   non-NULL  sticky horizons: from cleared flags (all 0) the first evaluation takes the
 *             horizons of eqn 21 at the current positions; after that a bond that comes
 *             inside a horizon joins it, and no bond leaves it until the flags are cleared.
 *             The force jumps where a bond crosses a horizon, and bonds near a horizon
 *             boundary can chatter across it indefinitely; letting them only join makes
 *             the number of jumps finite, so the relaxation converges.  The relaxer clears
 *             the flags at every fol_relax entry, so each relaxation starts from the
 *             horizons of eqn 21 (bonds that drifted out during the previous one drop).
 *             p->joins (relax.joins) limits which bonds may join after the first
 *             evaluation: any (horizon), pairs closer than xi (contact), none; every kernel
 *             applies it alike (fol_peri_join_mask, peri_rows.h).
 * Flags are updated by fol_peri_forces and fol_peri_stiffness.  A relaxation's flags live
 * in its bound list (fol_peri_bind below); these unbound forms are the reference. */

/* Positions pos (3n) into the nodes (where fol_peri_bind's row order reads them). */
void fol_peri_load_positions(fol_peri *p, const double *pos);

/* Forces F_j (3n, newtons) at positions pos (3n).  Also fills p->m and p->theta. */
void fol_peri_forces(fol_peri *p, const double *pos, const fol_nlist *nl, uint8_t *flag,
                     double *force);

/* The relaxation loop's force evaluation, on a bound list.  fol_peri_bind reorders each
 * row of nl so that the entries in a horizon come first, both parts in their previous
 * order (in a horizon as the next pass 1 at the nodes' positions will flag it: an
 * initialised flag with a horizon bit, else eqn 21 there), so the tail of a slice has no
 * lane in a horizon and the vector passes skip its bond terms (9-21 % faster,
 * doc/performance.md); then it copies the list into a sliced layout (src/cells/peri_bound.h).
 * The reference passes on the reordered list sum in the same order, so the results are
 * bitwise those of fol_peri_forces with the same flags, for every kernel.
 * The bound list owns the sticky flags from then on: `flag` (NULL: cleared) is their
 * state at the bind, in nl's entry order (reordered with nl's rows); the passes update
 * them there, and what reads them during a relaxation reads them there
 * (fol_peri_bound_stiffness, fol_peri_joined_bounds, fol_peri_bound_unbonded).
 * fol_peri_rebind binds nl, a new list of the same nodes, with the flags of the current
 * bind carried over: an entry (j, k) gets the flag (j, k) had if it was bound, else 0.
 * fol_peri_unbind_flags copies the flags out in nl's entry order.
 * Bind again after every change of the list or of the nodes (fol_peri_setup).  nparts
 * (>= 1) splits the rows into parts for as many threads; results do not depend on it.
 * fol_peri_bound_forces loads pos and runs both passes. */
int fol_peri_bind(fol_peri *p, fol_nlist *nl, uint8_t *flag, int nparts, fol_error *err);
int fol_peri_rebind(fol_peri *p, fol_nlist *nl, int nparts, fol_error *err);
void fol_peri_bound_forces(fol_peri *p, const double *pos, double *force);
void fol_peri_unbind_flags(const fol_peri *p, const fol_nlist *nl, uint8_t *flag);

/* The kernel the bound passes use (fixed at the bind): fol_peri_kernel_resolve of p->kernel
 * (the relaxation's fol_relax_params.kernel, which the command fills from FOLIA_KERNEL). */
int fol_peri_kernel(const fol_peri *p);

/* LPS energy E = sum_j dV_j W_j [J] at positions pos (serial; for tests).  Flags are
 * read, not updated. */
double fol_peri_energy(fol_peri *p, const double *pos, const fol_nlist *nl, const uint8_t *flag);

/* Per-node Gershgorin-like bound on the row sums of the stiffness matrix d F / d y
 * [N/m] for the bonds currently in the horizons (the fictitious-mass bound of
 * adaptive dynamic relaxation). */
void fol_peri_stiffness(fol_peri *p, const double *pos, const fol_nlist *nl, uint8_t *flag,
                        double *bound);
/* The same bound on the bound list nl without a pass 1 of its own: after
 * fol_peri_bound_forces at the positions in p->node (its pass 1 leaves m, theta and the
 * updated flags), as the relaxer has at every list build. */
void fol_peri_bound_stiffness(fol_peri *p, const fol_nlist *nl, double *bound);

/* Entries of the bound list whose bond (horizon bits of an unbroken bond) under the bound
 * flags differs from eqn 21's at pos: 0 when the flags are the horizons at pos. */
size_t fol_peri_bound_changed(const fol_peri *p, const double *pos, const fol_nlist *nl);

/* Cells with no unbroken bond in either direction (k in H_j or j in H_k, eqns 21-22, 27)
 * at positions pos on the bound list nl: lone[j] = 1 for them (lone may be NULL), their
 * count returned.  A cell without a bond feels no force (eqn 23): it is detached from its
 * clone. */
size_t fol_peri_bound_unbonded(const fol_peri *p, const double *pos, const fol_nlist *nl,
                               uint8_t *lone);

/* The stiffness bounds that bonds joining a horizon changed, after the passes of an
 * evaluation at positions pos (p->m, p->theta current) on the bound list nl: the rows
 * marked by pass 1 and their neighbours, listed in rows[0 .. return value) with
 * bound[row] = what fol_peri_bound_stiffness gives there; the marks are cleared.  A
 * node's S changes only when its own bonds do (xi and dV are fixed; a bond that breaks by
 * eqn 27 leaves S larger, so the bound only overestimates), so only the marked rows' S is
 * recomputed: the cost is that of the few rows involved, not of the list.  Needs a
 * fol_peri_bound_stiffness on this bind first (it sets S). */
size_t fol_peri_joined_bounds(fol_peri *p, const fol_nlist *nl, const double *pos,
                              int32_t *rows, double *bound);
/* Forget the rows marked by pass 1 (after a bound of every row). */
void fol_peri_clear_joined(fol_peri *p);

/* Directed bonds (sum_j |H_j|, unbroken) at positions pos. */
size_t fol_peri_bonds(const fol_peri *p, const double *pos, const fol_nlist *nl,
                      const uint8_t *flag);

/* Carry flags over a list rebuild with unchanged indexing: new_flag[e] = flag of the same
 * (j, k) entry in the old list, or 0. */
void fol_peri_carry_flags(const fol_nlist *old_nl, const uint8_t *old_flag,
                          const fol_nlist *new_nl, uint8_t *new_flag);

#endif
