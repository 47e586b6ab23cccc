/* folia: relaxation of a clone to mechanical equilibrium (eqn 23): the entry checks, the
 * choice of dynamics (relax.dynamics), the refreshes and the final checks.
 *
 * overdamped (default): the motion zeta_j dy_j/dt = F_j of the cells, drag proportional to
 *   the current radius, zeta_j = zeta0 (1 + g_j) r_j (cells/relax_overdamped.c); first
 *   order, so where it ends is a function of where it starts, whatever integrates it;
 * adr: the paper's adaptive dynamic relaxation (cells/relax_adr.c), for reproducing it.
 * Both share the workspace, the sticky horizons and the stop test of cells/relax_work.c. */
#include "cells/relax.h"

#include <math.h>
#include <stdlib.h>

#include "cells/relax_work.h"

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
    if (rp->dynamics == FOL_DYNAMICS_OVERDAMPED && !(rp->path_tol > 0.0 && rp->path_tol <= 1.0))
        return fol_error_set(err, FOL_EINPUT, "relax.path_tol must be in (0, 1] (got %g)", rp->path_tol);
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

/* relax.refresh: the sticky flags make a relaxed state an equilibrium of the bonds it
 * gathered on its way, which depended on ADR's fictitious dynamics (doc/validity.md).  While
 * they differ from eqn 21's at the relaxed positions, relax again from those: a state
 * that passes is an equilibrium of eqn 21 at its own positions. */
int fol_relax(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech,
              const fol_relax_params *rp, fol_relax_stats *stats, fol_error *err)
{
    fol_relax_stats st = {0}, one = {0}; /* the once functions leave it on an early failure */
    if (stats)
        *stats = st;
    int rc = check_inputs(c, mech, rp, err);
    size_t n = c->n;
    if (rc || n < 2)
        return rc;
    if ((rc = fol_relax_reserve(r, n, err)))
        return rc;
    /* the force kernel's choice rules the neighbour scan's too (AVX-512 or not) */
    r->peri.kernel = rp->kernel;
    r->peri.masses = rp->masses;
    r->peri.joins = rp->joins;
    fol_grid_set_vector_scan(r->grid, rp->kernel == FOL_KERNEL_AUTO || rp->kernel == FOL_KERNEL_AVX512);
    if ((rc = fol_peri_setup(&r->peri, c, mech, err)))
        return rc;
    for (int pass = 0;; pass++) {
        int entry = pass ? 2 : 1;
        int status = rp->dynamics == FOL_DYNAMICS_ADR
                         ? fol_relax_adr_once(r, c, mech, rp, entry, &one, err)
                         : fol_relax_overdamped_once(r, c, mech, rp, entry, &one, err);
        st.iterations += one.iterations;
        st.rebuilds += one.rebuilds;
        st.remasses += one.remasses;
        st.settle_iterations += one.settle_iterations;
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

