/* folia: growth and division rules of a clone (section 2.1, eqns 1-5).
 *
 * Growth: initial g ~ U(0, g_max) (eqn 1), g_max = 2^(1/3) - 1; a rate r ~ N(r_mean,
 * r_std) clamped at r_min (eqn 2), fixed for a cell cycle and drawn anew for each
 * daughter; g += r per step (eqn 3).
 *
 * Division (eqn 5): every cell with g >= g_max divides along x ~ vMF(mu, kappa) into two
 * daughters with g = 0 at y +- r x (r the parent's base radius, r0 in the paper), so they
 * touch at their stretch-free distance and carry the parent's volume at g_max
 * ((1 + g_max)^3 = 2); any overshoot g - g_max is dropped, as in the paper.  Daughter A
 * keeps the parent's index, daughter B is appended; both get new ids, parent = the
 * parent's id, birth = the step.  The fiducial marker (index) of a marker parent goes to
 * one daughter at random.  Dividing cells are processed in order of id, so the result
 * does not depend on how the cells are ordered in memory (the relaxer reorders them).
 *
 * Clone labels (Fig. 5): every cell has label -1 until the clone first has >= 4 cells;
 * then the cells present get labels 0..n-1 in order of id, and daughters inherit their
 * parent's label.  From one cell that is the "first four cells" of Fig. 5 (or 5-6 when
 * several divide in the same step); an initial block is labelled at creation.
 *
 * Random draws come from four streams per clone (folia/rng.h): sizes, rates, directions,
 * markers, derived from (seed, kappa index, clone index). */
#ifndef FOLIA_GROWTH_H
#define FOLIA_GROWTH_H

#include <stddef.h>
#include <stdint.h>

#include "folia/clone.h"
#include "folia/error.h"
#include "folia/params.h"
#include "folia/vmf.h"

/* g_max = 2^(1/3) - 1 of eqn 1. */
#define FOL_G_MAX 0.25992104989487316476

typedef struct fol_growth_streams {
    fol_rng sizes, rates, directions, markers;
} fol_growth_streams;

int fol_growth_streams_init(fol_growth_streams *s, uint64_t seed, int kappa_index,
                            int clone_index, fol_error *err);

/* Range checks of the cells parameters used here (and r0 > 0). */
int fol_growth_check(const fol_cells_params *cp, double r0, fol_error *err);

/* One rate of eqn 2. */
double fol_growth_draw_rate(const fol_cells_params *cp, fol_rng *rates);

/* Build the initial clone into c (initialised, empty): one cell at the origin or an
 * n x n x n block centred at the origin with spacing 2 r0; every initial cell is a
 * fiducial marker (index = creation order); g from eqn 1 (0 if cp->equal_initial),
 * rates from eqn 2; marker references set to the initial positions; labels as above. */
int fol_growth_initial_clone(fol_clone *c, const fol_cells_params *cp, double r0,
                             fol_growth_streams *st, fol_error *err);

/* Eqn 3 for every cell: g += r. */
void fol_growth_grow(fol_clone *c);
/* Cells the next division substep divides (g >= FOL_G_MAX). */
size_t fol_growth_due(const fol_clone *c);

/* Divide every cell with g >= g_max (eqn 5) at step `step`; *divisions (may be NULL)
 * receives the number of divisions. */
int fol_growth_divide(fol_clone *c, const fol_cells_params *cp, double kappa, int step,
                      fol_growth_streams *st, int *divisions, fol_error *err);

/* Eqn 4: Delta CN = log2 CN_k - log2 CN_{k-1}. */
double fol_dcn(size_t cn_prev, size_t cn);

/* Window of one mean cell cycle, round(g_max / r_mean) steps (at least 1). */
int fol_dcn_window(const fol_cells_params *cp);

/* out[k] = max(dcn[max(0, k - window + 1) .. k]) for k < n (out may alias nothing). */
int fol_dcn_moving_max(const double *dcn, size_t n, int window, double *out, fol_error *err);

#endif
