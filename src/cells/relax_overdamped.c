/* folia: the overdamped motion of the cells to equilibrium (relax.dynamics = overdamped,
 * the default):
 *
 *   zeta_j dy_j/dt = F_j(y),   zeta_j = zeta0 (1 + g_j) r_j   (a drag proportional to the
 *                                                              cell's current radius)
 *
 * with F_j the net force of eqn 23.  zeta0 sets only the time scale: time is counted in
 * units of zeta0 / E, so dy_j/dt = mob_j F_j with the mobility mob_j = 1 / (E (1+g_j) r_j).
 * Bonds join a horizon as cells come within it along the motion (sticky, peri.h) and break
 * by eqn 27; the relaxation stops at max_j |F_j| / (E r0^2) < relax.tol.  First-order
 * motion has no momentum: where it ends is a function of where it starts, and every
 * integrator that converges to the motion converges to the same end (doc/validity.md).
 *
 * RKC (relax.integrator = rkc): the second-order Runge-Kutta-Chebyshev method of
 * Sommeijer, Shampine & Verwer (1998) with damping eps = 2/13.  Its s stages are stable
 * for h rho <= 0.653 (s^2 - 1), so a step of length h costs about sqrt(h rho) force
 * evaluations where explicit Euler needs h rho; rho is the Gershgorin bound
 * max_j bound_j mob_j of the mobility-scaled tangent (relax.masses picks the bound).  Step
 * control: RKC's local error estimate est_j = 0.8 (y_n - y_{n+1}) + 0.4 h mob_j (F_n + F_{n+1})
 * of each cell, against relax.path_tol r0, or path_tol times the step's largest move where
 * that is larger than r0 (a purely relative error, which follows a creeping path as closely
 * as a running one, cost 1.2x more on the Fig 6 scene and moved no mean by more than 0.64
 * combined standard errors: doc/performance.md); a
 * step with a larger error is redone shorter, h <- h min(10, max(0.1, 0.8 err^(-1/3))),
 * down to path_tol / rho, where any step passes (a bond joining or breaking makes the force
 * jump, and the error of a step across the jump does not shrink with h).  A step after
 * which a joined bond has raised rho past what its stages are stable for is redone too.
 * Bonds join only at a step's end (set_joins).
 *
 * Settling: once the residual is below path_tol, or below 1 after relax.calm_steps accepted
 * steps in a row in which no bond joined (the default, 3: the motion left is then a smooth
 * drift that joins few bonds), ADR with masses proportional to the drag converges the rest
 * (settle below).  With calm_steps 0 (the reference preset) and path_tol below relax.tol
 * the settling vanishes.
 *
 * Euler (relax.integrator = euler): y += h mob F at h = min(1, 100 path_tol) / rho (the
 * stability bound at the default path_tol, and refined with it); the independent check of
 * another family (many more force evaluations).
 *
 * Threads as in ADR (relax_work.h): a team runs the stages, thread 0 the step control
 * between barriers; every loop is blockwise and per cell, so the result is bitwise the
 * same for any thread count. */
#include "cells/relax_work.h"

#include <math.h>
#include <string.h>

#include "core/par.h"

#define RKC_EPS (2.0 / 13.0) /* damping of the Chebyshev stability polynomial */
#define RKC_MAX_STAGES 1000  /* a longer step is cut to what this many stages reach */
/* relax.calm_steps settles only below this residual [E r0^2]: the motion left is then a
 * small, smooth drift (doc/performance.md) */
#define CALM_RESIDUAL 1.0

typedef struct od_ctx {
    fol_relaxer *r;
    fol_peri *p;
    double *y;             /* positions (the clone's) */
    size_t n;
    long nblk;
    double skin;           /* list skin [m] */
    double fscale;         /* E r0^2 */
    double runaway;        /* residual that counts as divergence */
    double move_floor;     /* [m]: the least move the error is relative to (r0) */
    const fol_relax_params *rp;
    fol_relax_stats *st;
    int euler;             /* relax.integrator = euler */
    double h;              /* step length [zeta0 / E] */
    double rho;            /* current bound on the spectral radius of mob K */
    int s;                 /* stages of the step */
    int j;                 /* the stage the next update builds, 1..s */
    int take;              /* 1: the step before was accepted: its end becomes y_n, F_n */
    int joined;            /* 1: a bond joined since the last accepted step */
    int calm;              /* accepted steps in a row in which no bond joined */
    /* the Chebyshev recurrence of the step (T_j(w0) and its derivatives) */
    double w0, w1, bjm1, bjm2, zjm1, zjm2, dzjm1, dzjm2, d2zjm1, d2zjm2;
    double mu, nu, mus, gam; /* Y_j = (1-mu-nu) y_n + mu Y_{j-1} + nu Y_{j-2} + h mus mob F(Y_{j-1}) + h gam mob F_n */
    long arg;              /* cell with the largest force at the last step end */
    int stop;              /* 1 converged or capped, 2 diverged */
    int converged;         /* 1: stopped at the stop test */
    int settled;           /* 1: stopped to settle (residual below path_tol) */
    int restore;           /* 1: stopped after a redone step: back to y_n, F_n */
    int rebuild;           /* 1: leave to rebuild the neighbour list */
} od_ctx;

/* rho from the bounds of every cell (lam = SAFETY/4 bound). */
static double full_rho(const fol_relaxer *r, size_t n)
{
    double rho = 0.0;
    for (size_t j = 0; j < n; j++) {
        double q = r->lam[j] * r->mob[j];
        if (q > rho)
            rho = q;
    }
    return rho * 4.0 / FOL_RELAX_SAFETY;
}

/* Stages that make a step of h stable at rho (RKC: h rho <= 0.653 (s^2 - 1)). */
static int stages_for(double h, double rho)
{
    double s = 1.0 + floor(sqrt(1.0 + 1.54 * h * rho));
    return s < 2.0 ? 2 : s > RKC_MAX_STAGES ? RKC_MAX_STAGES : (int)s;
}

/* The stage count and first-stage coefficients of a step of h at the current rho. */
static void step_coefficients(od_ctx *it)
{
    if (it->euler) {
        double pt = 100.0 * it->rp->path_tol;
        it->h = (pt < 1.0 ? pt : 1.0) / it->rho;
        it->s = 1;
        it->mus = 1.0;
        return;
    }
    int s = stages_for(it->h, it->rho);
    if (s == RKC_MAX_STAGES)
        it->h = ((double)s * s - 1.0) / (1.54 * it->rho) * 0.999;
    it->s = s;
    double w0 = 1.0 + RKC_EPS / ((double)s * s), t1 = w0 * w0 - 1.0, t2 = sqrt(t1);
    double arg = s * log(w0 + t2);
    it->w0 = w0;
    it->w1 = sinh(arg) * t1 / (cosh(arg) * s * t2 - w0 * sinh(arg));
    it->bjm1 = it->bjm2 = 1.0 / (4.0 * w0 * w0);
    it->zjm1 = w0;
    it->zjm2 = 1.0;
    it->dzjm1 = 1.0;
    it->dzjm2 = 0.0;
    it->d2zjm1 = it->d2zjm2 = 0.0;
    it->mus = it->w1 * it->bjm1;
}

/* Bonds may join a horizon only at a step's end, which follows the motion to path_tol;
 * the inner stages of a long RKC step leave the path, and a bond they let join would stay
 * (sticky): the bond set, and with it the end, would depend on the integrator. */
static void set_joins(od_ctx *it)
{
    it->p->joins = it->j == it->s ? it->rp->joins : FOL_JOINS_NONE;
}

/* The first stage of a step. */
static void step_start(od_ctx *it)
{
    it->j = 1;
    step_coefficients(it);
    set_joins(it);
}

/* The coefficients of stage j >= 2 from the recurrence of T_j(w0), T_j', T_j''. */
static void stage_next(od_ctx *it)
{
    double w0 = it->w0;
    double zj = 2.0 * w0 * it->zjm1 - it->zjm2;
    double dzj = 2.0 * w0 * it->dzjm1 - it->dzjm2 + 2.0 * it->zjm1;
    double d2zj = 2.0 * w0 * it->d2zjm1 - it->d2zjm2 + 4.0 * it->dzjm1;
    double bj = d2zj / (dzj * dzj), ajm1 = 1.0 - it->zjm1 * it->bjm1;
    it->mu = 2.0 * w0 * bj / it->bjm1;
    it->nu = -bj / it->bjm2;
    it->mus = it->mu * it->w1 / w0;
    it->gam = -ajm1 * it->mus;
    it->zjm2 = it->zjm1;
    it->zjm1 = zj;
    it->dzjm2 = it->dzjm1;
    it->dzjm1 = dzj;
    it->d2zjm2 = it->d2zjm1;
    it->d2zjm1 = d2zj;
    it->bjm2 = it->bjm1;
    it->bjm1 = bj;
}

/* Stage it->j of block bk into the positions (and the passes' copy of the rows); records
 * the block's largest moves since the list build. */
static void update_block(od_ctx *it, int part, long bk)
{
    fol_relaxer *r = it->r;
    size_t j0, j1;
    fol_relax_block_rows(bk, it->n, &j0, &j1);
    fol_peri_node *own = fol_peri_part_node(it->p, part, j0);
    double *y = it->y, *yn = r->yn, *fn = r->fn, *ym2 = r->ym2;
    const double *f = r->f, *mob = r->mob, *yb = r->ybuild;
    if (it->j == 1 && it->take) {
        memcpy(yn + 3 * j0, y + 3 * j0, 3 * (j1 - j0) * sizeof(double));
        memcpy(fn + 3 * j0, f + 3 * j0, 3 * (j1 - j0) * sizeof(double));
    }
    double h = it->h, mu = it->mu, nu = it->nu, c0 = 1.0 - it->mu - it->nu;
    double hmus = h * it->mus, hgam = h * it->gam;
    double d1 = 0.0, d2nd = 0.0;
    for (size_t j = j0; j < j1; j++) {
        double d2 = 0.0;
        for (int q = 0; q < 3; q++) {
            size_t i = 3 * j + q;
            double ynew;
            if (it->j == 1) {
                ynew = yn[i] + hmus * mob[j] * fn[i];
                ym2[i] = yn[i];
            } else {
                ynew = c0 * yn[i] + mu * y[i] + nu * ym2[i] + mob[j] * (hmus * f[i] + hgam * fn[i]);
                ym2[i] = y[i];
            }
            y[i] = ynew;
            own[j - j0].y[q] = ynew;
            double dd = ynew - yb[i];
            d2 += dd * dd;
        }
        fol_relax_track_move(d2, &d1, &d2nd);
    }
    fol_peri_bound_publish_positions(it->p, j0, j1);
    r->bdisp[2 * bk] = d1;
    r->bdisp[2 * bk + 1] = d2nd;
}

/* At a step's end (F(Y_s) in r->f): block bk's largest squared error estimate and move. */
static void error_block(od_ctx *it, long bk)
{
    fol_relaxer *r = it->r;
    size_t j0, j1;
    fol_relax_block_rows(bk, it->n, &j0, &j1);
    const double *y = it->y, *yn = r->yn, *f = r->f, *fn = r->fn, *mob = r->mob;
    double e2max = 0.0, m2max = 0.0, h = it->h;
    for (size_t j = j0; j < j1; j++) {
        double e2 = 0.0, m2 = 0.0;
        for (int q = 0; q < 3; q++) {
            size_t i = 3 * j + q;
            double d = y[i] - yn[i], e = -0.8 * d + 0.4 * h * mob[j] * (fn[i] + f[i]);
            e2 += e * e;
            m2 += d * d;
        }
        if (!(e2 <= e2max))
            e2max = e2; /* NaN wins */
        if (m2 > m2max)
            m2max = m2;
    }
    r->bsum[2 * bk] = e2max;
    r->bsum[2 * bk + 1] = m2max;
}

static void block_forces_done(od_ctx *it, long bk)
{
    fol_relaxer *r = it->r;
    size_t j0, j1;
    fol_relax_block_rows(bk, it->n, &j0, &j1);
    fol_relax_block_max(r->f, j0, j1, r->above2, &r->bmax[bk], &r->barg[bk], &r->babove[bk]);
    if (it->j == it->s && !it->euler)
        error_block(it, bk);
}

static void force_block(od_ctx *it, long bk)
{
    size_t j0, j1;
    fol_relax_block_rows(bk, it->n, &j0, &j1);
    fol_peri_bound_pass2(it->p, j0, j1, it->r->f);
    block_forces_done(it, bk);
}

static void part_pass1(void *ctx, int t)
{
    od_ctx *it = ctx;
    FOL_RELAX_PART_BLOCKS(it->p, t, bk, fol_relax_pass1_block(it->r, it->n, bk));
}

static void part_pass2(void *ctx, int t)
{
    od_ctx *it = ctx;
    FOL_RELAX_PART_BLOCKS(it->p, t, bk, force_block(it, bk));
}

/* The end of a step: accept it (or stop) or redo it shorter; then the next step's start. */
static void step_end(od_ctx *it)
{
    fol_relaxer *r = it->r;
    fol_relax_stats *st = it->st;
    double best;
    long arg;
    fol_relax_reduce_blocks(r, it->nblk, &best, &arg, NULL, NULL);
    double residual = sqrt(best) / it->fscale;
    int ok = 1;
    double fac = 10.0;
    if (!it->euler && isfinite(best)) {
        double e2 = 0.0, m2 = 0.0;
        for (long bk = 0; bk < it->nblk; bk++) {
            if (!(r->bsum[2 * bk] <= e2))
                e2 = r->bsum[2 * bk];
            if (r->bsum[2 * bk + 1] > m2)
                m2 = r->bsum[2 * bk + 1];
        }
        double move = sqrt(m2), pt = it->rp->path_tol;
        double err = sqrt(e2) / (pt * (move > it->move_floor ? move : it->move_floor));
        if (err > 0.0)
            fac = 0.8 * pow(err, -1.0 / 3.0);
        fac = !(fac >= 0.1) ? 0.1 : fac > 10.0 ? 10.0 : fac;
        /* redo a step that missed the accuracy, or whose stages a joined bond made unstable */
        ok = (err <= 1.0 || it->h <= pt / it->rho) && stages_for(it->h, it->rho) <= it->s;
    }
    if (ok) {
        st->residual = residual;
        it->arg = arg;
        it->calm = it->joined ? 0 : it->calm + 1;
        it->joined = 0;
        int calm = it->rp->calm_steps > 0 && it->calm >= it->rp->calm_steps && residual < CALM_RESIDUAL;
        if (!isfinite(best) || residual > it->runaway)
            it->stop = 2;
        else if (fol_relax_converged(it->rp, residual, fol_relax_cells_above(r, it->nblk), it->n))
            it->stop = it->converged = 1;
        else if (!it->euler && (residual < it->rp->path_tol || calm))
            it->stop = it->settled = 1;
    }
    it->take = ok;
    it->h *= fac;
    step_start(it);
}

/* After a force evaluation at stage it->j (thread 0): raise the bounds of joined bonds
 * (joins: from the last pass 1), then the next stage or the step's end. */
static void after_eval(od_ctx *it, int joins)
{
    fol_relaxer *r = it->r;
    it->st->iterations++;
    size_t joined = 0;
    for (long bk = 0; joins && bk < it->nblk; bk++)
        joined += r->bjoin[bk];
    if (joined) {
        size_t na = fol_relax_update_joined_masses(r, it->y);
        for (size_t i = 0; i < na; i++) {
            size_t j = (size_t)r->rows[i];
            double q = 4.0 / FOL_RELAX_SAFETY * r->lam[j] * r->mob[j];
            if (q > it->rho)
                it->rho = q;
        }
        it->st->remasses++;
        it->joined = 1;
    }
    int inner = it->j < it->s;
    if (inner) {
        it->j++;
        stage_next(it);
        set_joins(it);
    } else {
        step_end(it);
    }
    /* the cap: at most max_iter evaluations; a state between accepted steps goes back */
    if (!it->stop && it->st->iterations >= it->rp->max_iter) {
        it->stop = 1;
        it->restore = inner || !it->take;
    }
}

/* Stages until the stop or a list rebuild, as thread id of a team of nt (see ADR). */
static void iterate(od_ctx *it, int id, int nt)
{
    fol_peri *p = it->p;
    int np = fol_peri_bound_parts(p);
    while (1) {
        for (int t = id; t < np; t += nt)
            FOL_RELAX_PART_BLOCKS(p, t, bk, update_block(it, t, bk));
        fol_par_sync(nt);
        if (fol_relax_need_rebuild(it->r, it->nblk, it->skin)) { /* the same answer for all */
            if (id == 0)
                it->rebuild = 1;
            return;
        }
        fol_peri_sweep sw = {it, part_pass1, part_pass2};
        fol_peri_bound_sweep(p, &sw, id, nt);
        fol_par_sync(nt);
        if (id == 0)
            after_eval(it, 1);
        fol_par_sync(nt);
        if (it->stop)
            return;
    }
}

/* The lists rebuilt at the positions of the stage just built: the rebuild's forces are the
 * stage's evaluation. */
static int rebuild_stage(od_ctx *it, fol_clone *c, const fol_mech_params *mech, fol_error *err)
{
    fol_relaxer *r = it->r;
    int rc = fol_relax_check_finite(c, it->st, err);
    if (!rc)
        rc = fol_relax_rebuild(r, c, mech, it->skin, 0, err);
    if (rc)
        return rc;
    it->st->rebuilds++;
    it->rho = full_rho(r, it->n); /* the rebuild raised every bound to its new bonds */
    FOL_FOR(bk, it->nblk, it->n >= FOL_RELAX_PAR_MIN, block_forces_done(it, bk););
    after_eval(it, 0);
    return FOL_OK;
}

/* The rest of the motion, once it is small and its bond set calm: ADR at masses
 * proportional to the drag (lam_j = zeta_j max_k bound_k / zeta_k, stable), whose iterates,
 * like the motion's, move each cell by its mobility times sums of forces: linearised, both
 * keep the drag-weighted part of the state that no force moves (the zero-force
 * mechanisms), so they end in the same place.  (Letting bonds join only at ADR's end, so
 * that its overshoot joins none, cost 1.6x more: the pairs the drift brings in join deep
 * inside their horizons, and each round of joins starts ADR again; doc/performance.md.) */
static int settle(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech, const fol_relax_params *rp,
                  double rho, fol_relax_stats *st, fol_error *err)
{
    int start = st->iterations;
    double scale = 0.25 * FOL_RELAX_SAFETY * rho;
    for (size_t j = 0; j < c->n; j++)
        r->lam[j] = scale / r->mob[j];
    int status = fol_relax_adr_settle(r, c, mech, rp, st, err);
    st->settle_iterations = st->iterations - start;
    return status;
}

int fol_relax_overdamped_once(fol_relaxer *r, fol_clone *c, const fol_mech_params *mech,
                              const fol_relax_params *rp, int entry, fol_relax_stats *stats,
                              fol_error *err)
{
    fol_relax_stats st = {0};
    size_t n = c->n;
    double skin = rp->skin * mech->r0, fscale = mech->E * mech->r0 * mech->r0;
    int rc = fol_relax_rebuild(r, c, mech, skin, entry, err);
    if (rc)
        return rc;
    st.rebuilds = 1;
    r->above2 = rp->tol * fscale * (rp->tol * fscale);
    double f2;
    size_t above;
    long arg = fol_relax_max_force(r, n, &f2, &above);
    st.residual = sqrt(f2) / fscale;
    if (!isfinite(f2))
        return fol_error_set(err, FOL_ENUMERIC, "non-finite force on cell %lld before relaxation",
                             (long long)c->id[arg]);
    if (entry == 1)
        memcpy(r->y0, c->pos, 3 * n * sizeof(double));
    for (size_t j = 0; j < n; j++)
        r->mob[j] = 1.0 / (mech->E * r->peri.node[j].a);
    double res_entry = st.residual;
    od_ctx it = {.r = r, .p = &r->peri, .y = c->pos, .n = n,
                 .nblk = (long)((n + FOL_RELAX_BLOCK - 1) / FOL_RELAX_BLOCK), .skin = skin,
                 .fscale = fscale, .runaway = FOL_RELAX_RUNAWAY * (res_entry > rp->tol ? res_entry : rp->tol),
                 .move_floor = mech->r0, .rp = rp, .st = &st,
                 .euler = rp->integrator == FOL_INTEGRATOR_EULER, .take = 1, .arg = arg};
    it.rho = full_rho(r, n);
    it.h = 1.0 / it.rho; /* an explicit Euler step's scale; the control takes it from there */
    step_start(&it);
    int status = FOL_OK;
    if (fol_relax_converged(rp, st.residual, above, n))
        it.stop = it.converged = 1;
    if (!it.stop && rp->max_iter == 0)
        it.stop = 1;
    while (!status && !it.stop) {
        if (fol_par_worth((long)n, FOL_RELAX_PAR_MIN)) {
#pragma omp parallel
            iterate(&it, omp_get_thread_num(), omp_get_num_threads());
        } else {
            iterate(&it, 0, 1); /* small clones, or inside an ensemble */
        }
        if (it.rebuild) {
            it.rebuild = 0;
            status = rebuild_stage(&it, c, mech, err);
        }
    }
    r->peri.joins = rp->joins;
    if (!status && it.restore) { /* the cap after a redone step: its start is the state */
        memcpy(c->pos, r->yn, 3 * n * sizeof(double));
        memcpy(r->f, r->fn, 3 * n * sizeof(double));
    }
    if (!status && it.settled) {
        status = settle(r, c, mech, rp, it.rho, &st, err);
        *stats = st;
        return status;
    }
    if (!status && it.stop == 1 && !it.converged) {
        st.capped = 1;
        if (rp->on_cap == FOL_CAP_ERROR)
            status = fol_error_set(err, FOL_ECAP,
                                   "relaxation of %zu cells hit the cap of %d iterations "
                                   "with residual %.3g (tol %.3g) at cell %lld",
                                   n, rp->max_iter, st.residual, rp->tol, (long long)c->id[it.arg]);
    }
    if (!status && it.stop == 2)
        status = fol_relax_diverged(&st, res_entry, c, it.arg, err);
    *stats = st;
    return status;
}
