/* folia: the relaxer's workspace and the parts both dynamics share (cells/relax_work.h). */
#include "cells/relax_work.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/par.h"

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
    free(r->yn); free(r->fn); free(r->ym2); free(r->mob);
    free(r->lam); free(r->bound); free(r->rc); free(r->bsum); free(r->bmax); free(r->bdisp);
    free(r->barg); free(r->bjoin); free(r->rows); free(r->babove);
    r->v = r->f = r->fold = r->y0 = r->ybuild = r->lam = r->bound = r->rc = NULL;
    r->yn = r->fn = r->ym2 = r->mob = NULL;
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
           fol_peri_bytes(&r->peri) + r->cap * (28 * sizeof(double) + sizeof(int32_t)) +
           r->nblk_cap * (5 * sizeof(double) + sizeof(long) + sizeof(size_t));
}

int fol_relax_reserve(fol_relaxer *r, size_t n, fol_error *err)
{
    size_t nblk = (n + FOL_RELAX_BLOCK - 1) / FOL_RELAX_BLOCK + 1;
    if (n <= r->cap && nblk <= r->nblk_cap)
        return FOL_OK;
    free_arrays(r);
    size_t cap = n + n / 4 + 16;
    nblk = (cap + FOL_RELAX_BLOCK - 1) / FOL_RELAX_BLOCK + 1;
    r->v = malloc(3 * cap * sizeof(double));
    r->f = malloc(3 * cap * sizeof(double));
    r->fold = malloc(3 * cap * sizeof(double));
    r->y0 = malloc(3 * cap * sizeof(double));
    r->ybuild = malloc(3 * cap * sizeof(double));
    r->yn = malloc(3 * cap * sizeof(double));
    r->fn = malloc(3 * cap * sizeof(double));
    r->ym2 = malloc(3 * cap * sizeof(double));
    r->mob = malloc(cap * sizeof(double));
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
    if (!r->v || !r->f || !r->fold || !r->y0 || !r->ybuild || !r->yn || !r->fn || !r->ym2 || !r->mob || !r->lam || !r->bound || !r->rows ||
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
        double lam = 0.25 * FOL_RELAX_SAFETY * (bound[j] > 0.0 ? bound[j] : bmax > 0.0 ? bmax : 1.0);
        r->lam[j] = entry || lam > r->lam[j] ? lam : r->lam[j];
    }
    fol_peri_clear_joined(&r->peri); /* every bound is current */
}

/* After bonds joined a horizon: the masses of the cells whose bound they changed (the
 * cells of the joined bonds and their neighbours) raised to it, as update_masses would
 * raise them, at the cost of those few rows.  pos: the positions of the last pass 1. */
size_t fol_relax_update_joined_masses(fol_relaxer *r, const double *pos)
{
    size_t na = fol_peri_joined_bounds(&r->peri, &r->nl, pos, r->rows, r->bound);
    for (size_t i = 0; i < na; i++) {
        size_t j = (size_t)r->rows[i];
        double lam = 0.25 * FOL_RELAX_SAFETY * r->bound[j];
        if (lam > r->lam[j])
            r->lam[j] = lam;
    }
    return na;
}

/* The bind, the bounds and the forces after a list build (relax_work.h). */
int fol_relax_rebuild(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech, double skin,
                      int entry, fol_error *err)
{
    size_t n = c->n;
    fol_peri *p = &r->peri;
    double h = p->hz_max + skin;
    int rc = fol_grid_build(r->grid, c->pos, n, h, err);
    if (rc)
        return rc;
    if (entry == 1) {
        /* fold is set after the entry rebuild: free as scratch */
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
    int nparts = fol_par_worth((long)n, FOL_RELAX_PAR_MIN) ? omp_get_max_threads() : 1; /* per thread */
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
void fol_relax_block_max(const double *f, size_t j0, size_t j1, double above2, double *best,
                         long *arg, size_t *above)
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

void fol_relax_reduce_blocks(const fol_relaxer *r, long nblk, double *best, long *arg, double *num,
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
size_t fol_relax_cells_above(const fol_relaxer *r, long nblk)
{
    size_t a = 0;
    for (long bk = 0; bk < nblk; bk++)
        a += r->babove[bk];
    return a;
}

/* Max |F_j|^2 (or the first non-finite) over all cells, by blocks; *above: the cells at
 * or above tol. */
long fol_relax_max_force(fol_relaxer *r, size_t n, double *fmax2, size_t *above)
{
    long nblk = (long)((n + FOL_RELAX_BLOCK - 1) / FOL_RELAX_BLOCK), arg = 0;
    FOL_FOR(b, nblk, n >= FOL_RELAX_PAR_MIN,
        size_t j0 = (size_t)b * FOL_RELAX_BLOCK, j1 = j0 + FOL_RELAX_BLOCK < n ? j0 + FOL_RELAX_BLOCK : n;
        fol_relax_block_max(r->f, j0, j1, r->above2, &r->bmax[b], &r->barg[b], &r->babove[b]);
    );
    fol_relax_reduce_blocks(r, nblk, fmax2, &arg, NULL, NULL);
    *above = fol_relax_cells_above(r, nblk);
    return arg;
}

/* Converged: every cell below tol, or (relax.stop_share) at most that share of the n cells
 * at or above it and none at stop_ceiling tol: a relaxation then does not wait on the
 * one creeping cell near a mechanism (doc/performance.md). */
int fol_relax_converged(const fol_relax_params *rp, double residual, size_t above, size_t n)
{
    if (residual < rp->tol)
        return 1;
    return rp->stop_share > 0.0 && residual < rp->stop_ceiling * rp->tol &&
           (double)above <= rp->stop_share * (double)n;
}

/* Damping of the current state (fixed blocks: deterministic sums). */

int fol_relax_need_rebuild(const fol_relaxer *r, long nblk, double skin)
{
    double d1 = 0.0, d2nd = 0.0;
    for (long bk = 0; bk < 2 * nblk; bk++)
        fol_relax_track_move(r->bdisp[bk], &d1, &d2nd);
    return !(sqrt(d1) + sqrt(d2nd) <= skin);
}

int fol_relax_check_finite(const fol_clone *c, const fol_relax_stats *st, fol_error *err)
{
    for (size_t j = 0; j < 3 * c->n; j++)
        if (!isfinite(c->pos[j]))
            return fol_error_set(err, FOL_ENUMERIC,
                                 "relaxation diverged at iteration %d: cell %lld has a non-finite position "
                                 "(residual %.3g)",
                                 st->iterations, (long long)c->id[j / 3], st->residual);
    return FOL_OK;
}

int fol_relax_diverged(const fol_relax_stats *st, double res_entry, const fol_clone *c, long arg,
                       fol_error *err)
{
    if (!isfinite(st->residual))
        return fol_error_set(err, FOL_ENUMERIC, "relaxation diverged at iteration %d: non-finite force on cell %lld",
                             st->iterations, (long long)c->id[arg]);
    return fol_error_set(err, FOL_ENUMERIC, "relaxation diverged at iteration %d: residual %.3g (from %.3g) at cell %lld",
                         st->iterations, st->residual, res_entry, (long long)c->id[arg]);
}
