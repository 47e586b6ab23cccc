/* folia: adaptive dynamic relaxation (relax.dynamics = adr; Kilic & Madenci 2010, paper
 * ref 47), the paper's procedure, kept for reproducing it.
 *
 * Unit pseudo time step; per-node fictitious mass lambda_j = (SAFETY/4) * bound_j with
 * bound_j the stiffness row-sum bound of fol_peri_stiffness; damping
 * c = s 2 sqrt(u^T K u / u^T u) (s = relax.damping, see damping_of) from the diagonal estimate
 * K_ii = -(F_i^n - F_i^{n-1}) / (lambda_i v_i^{n-1/2}), u the displacement since entry;
 * update v^{n+1/2} = ((2 - c) v^{n-1/2} + 2 F^n / lambda) / (2 + c), y += v.
 * Its momentum carries cells through horizons and along zero-force mechanisms, so where
 * it ends depends on the masses and the damping (doc/validity.md). */
#include "cells/relax_work.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/par.h"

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

/* Damping of the current state (fixed blocks: deterministic sums). */
static double damping(fol_relaxer *r, const double *y, size_t n, double scale)
{
    long nblk = (long)((n + FOL_RELAX_BLOCK - 1) / FOL_RELAX_BLOCK);
    FOL_FOR(bk, nblk, n >= FOL_RELAX_PAR_MIN,
        size_t j0 = (size_t)bk * FOL_RELAX_BLOCK, j1 = j0 + FOL_RELAX_BLOCK < n ? j0 + FOL_RELAX_BLOCK : n;
        block_rayleigh(r, r->f, r->fold, y, j0, j1, &r->bsum[2 * bk], &r->bsum[2 * bk + 1]);
    );
    double num, den;
    fol_relax_reduce_blocks(r, nblk, NULL, NULL, &num, &den);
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
    size_t n = it->n, j0 = (size_t)bk * FOL_RELAX_BLOCK, j1 = j0 + FOL_RELAX_BLOCK < n ? j0 + FOL_RELAX_BLOCK : n;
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
        fol_relax_track_move(d2, &d1, &d2nd);
    }
    fol_peri_bound_publish_positions(it->p, j0, j1);
    r->bdisp[2 * bk] = d1;
    r->bdisp[2 * bk + 1] = d2nd;
}

/* Forces of block bk into r->fold (finish_iteration swaps it with r->f: no copy of the
 * previous forces), then its max |F|^2 and the Rayleigh sums of the damping. */
static void force_block(iter_ctx *it, long bk)
{
    fol_relaxer *r = it->r;
    size_t j0 = (size_t)bk * FOL_RELAX_BLOCK, j1 = j0 + FOL_RELAX_BLOCK < it->n ? j0 + FOL_RELAX_BLOCK : it->n;
    double *fnew = r->fold;
    fol_peri_bound_pass2(it->p, j0, j1, fnew);
    fol_relax_block_max(fnew, j0, j1, r->above2, &r->bmax[bk], &r->barg[bk], &r->babove[bk]);
    block_rayleigh(r, fnew, r->f, it->y, j0, j1, &r->bsum[2 * bk], &r->bsum[2 * bk + 1]);
}

static void part_pass1(void *ctx, int t)
{
    iter_ctx *it = ctx;
    FOL_RELAX_PART_BLOCKS(it->p, t, bk, fol_relax_pass1_block(it->r, it->n, bk));
}

static void part_pass2(void *ctx, int t)
{
    iter_ctx *it = ctx;
    FOL_RELAX_PART_BLOCKS(it->p, t, bk, force_block(it, bk));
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
    fol_relax_reduce_blocks(r, it->nblk, &best, &it->arg, &num, &den);
    size_t joined = 0;
    for (long bk = 0; bk < it->nblk; bk++)
        joined += r->bjoin[bk];
    st->residual = sqrt(best) / it->fscale;
    it->cdamp = damping_of(it->rp->damping, num, den); /* from the local Rayleigh quotient */
    if (!isfinite(best) || st->residual > it->runaway)
        it->stop = 2;
    else if (fol_relax_converged(it->rp, st->residual, fol_relax_cells_above(r, it->nblk), it->n) ||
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
            FOL_RELAX_PART_BLOCKS(p, t, bk, update_block(it, t, bk));
        fol_par_sync(nt);
        if (fol_relax_need_rebuild(it->r, it->nblk, it->skin)) { /* every thread finds the same answer */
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
                fol_relax_update_joined_masses(it->r, it->y);
                it->st->remasses++;
                it->remass = 0;
            }
        }
        fol_par_sync(nt);
        if (it->stop)
            return;
    }
}

/* The neighbour lists rebuilt during a relaxation (the skin used up): the new residual,
 * and *stop = 2 when it ran away, else the damping at the new list. */
static int rebuild_during(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech, const fol_relax_params *rp,
                          double skin, double fscale, double runaway, fol_relax_stats *st, long *arg,
                          size_t *above, double *cdamp, int *stop, fol_error *err)
{
    size_t n = c->n;
    int rc = fol_relax_check_finite(c, st, err);
    if (rc)
        return rc;
    swap_forces(r); /* fold: the forces before the rebuild; r->f: the new ones */
    rc = fol_relax_rebuild(r, c, mech, skin, 0, err);
    if (rc)
        return rc;
    st->rebuilds++;
    double f2;
    *arg = fol_relax_max_force(r, n, &f2, above);
    st->residual = sqrt(f2) / fscale;
    if (!isfinite(f2) || st->residual > runaway)
        *stop = 2;
    else
        *cdamp = damping(r, c->pos, n, rp->damping);
    return FOL_OK;
}

/* ADR's iterations from the state in the relaxer (the forces at the positions in r->f,
 * the lists bound, the masses in r->lam) and rest (v = 0), until tol, the cap or a failure.
 * arg, above: the largest force's cell and the cells above tol there. */
static int adr_iterations(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech,
                          const fol_relax_params *rp, fol_relax_stats *st, double res_entry, long arg,
                          size_t above, fol_error *err)
{
    size_t n = c->n;
    double skin = rp->skin * mech->r0;
    double fscale = mech->E * mech->r0 * mech->r0;
    double runaway = FOL_RELAX_RUNAWAY * (res_entry > rp->tol ? res_entry : rp->tol);
    memset(r->v, 0, 3 * n * sizeof(double));
    double cdamp = 0.0;
    long nblk = (long)((n + FOL_RELAX_BLOCK - 1) / FOL_RELAX_BLOCK);
    int status = FOL_OK;
    while (!status && !fol_relax_converged(rp, st->residual, above, n)) {
        if (st->iterations >= rp->max_iter) {
            st->capped = 1;
            if (rp->on_cap == FOL_CAP_ERROR)
                status = fol_error_set(err, FOL_ECAP,
                                       "relaxation of %zu cells hit the cap of %d iterations "
                                       "with residual %.3g (tol %.3g) at cell %lld",
                                       n, rp->max_iter, st->residual, rp->tol, (long long)c->id[arg]);
            break;
        }
        iter_ctx it = {r, &r->peri, c->pos, n, nblk, skin, fscale, runaway, rp, st, cdamp, arg, 0, 0, 0};
        if (fol_par_worth((long)n, FOL_RELAX_PAR_MIN)) {
#pragma omp parallel
            iterate(&it, omp_get_thread_num(), omp_get_num_threads());
        } else {
            iterate(&it, 0, 1); /* small clones, or inside an ensemble */
        }
        cdamp = it.cdamp;
        arg = it.arg;
        int stop = it.stop;
        above = fol_relax_cells_above(r, nblk);
        if (it.rebuild)
            status = rebuild_during(r, c, mech, rp, skin, fscale, runaway, st, &arg, &above, &cdamp, &stop, err);
        if (!status && stop == 2)
            status = fol_relax_diverged(st, res_entry, c, arg, err);
        /* stop = 1 (tol or the cap reached): the loop's tests say which */
    }
    return status;
}

/* One relaxation from rest with flags cleared (horizons of eqn 21 at the current
 * positions); entry 1: the first of fol_relax (reorders the cells, sets y0), 2: a refresh. */
int fol_relax_adr_once(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech,
                       const fol_relax_params *rp, int entry, fol_relax_stats *stats, fol_error *err)
{
    fol_relax_stats st = {0};
    size_t n = c->n;
    double skin = rp->skin * mech->r0;
    double fscale = mech->E * mech->r0 * mech->r0;
    int rc;
    /* Radii and g may have changed since the last call: always rebuild on entry. */
    if ((rc = fol_relax_rebuild(r, c, mech, skin, entry, err)))
        return rc;
    st.rebuilds = 1;
    double f2;
    r->above2 = rp->tol * fscale * (rp->tol * fscale);
    size_t above;
    long arg = fol_relax_max_force(r, n, &f2, &above);
    st.residual = sqrt(f2) / fscale;
    if (!isfinite(f2))
        return fol_error_set(err, FOL_ENUMERIC, "non-finite force on cell %lld before relaxation",
                             (long long)c->id[arg]);
    if (entry == 1)
        memcpy(r->y0, c->pos, 3 * n * sizeof(double));
    int status = adr_iterations(r, c, mech, rp, &st, st.residual, arg, above, err);
    *stats = st;
    return status;
}

int fol_relax_adr_settle(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech,
                         const fol_relax_params *rp, fol_relax_stats *st, fol_error *err)
{
    double f2;
    size_t above;
    long arg = fol_relax_max_force(r, c->n, &f2, &above);
    return adr_iterations(r, c, mech, rp, st, st->residual, arg, above, err);
}
