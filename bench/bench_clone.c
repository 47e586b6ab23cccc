/* bench_clone: grow one cell (paper defaults, kappa 2) to N cells with relaxation after
 * every substep; report wall time, peak memory (getrusage) and relaxation iterations at
 * each milestone: every doubling from 1024 cells and each power of ten from 10^3, up to
 * --cells (so a short or killed run still reports).  One JSON object per line.
 * usage: bench_clone [--cells N] [--kappa K] [--tol T] [--seed S] [--block n] [--skin s]
 *                    [--damping s] [--growth-tol T] [--stop-share s] [--stop-ceiling c]
 *                    [--masses bonds|tangent] [--joins horizon|contact|none] [--refresh n]
 *                    [--delta0 d] [--dynamics overdamped|adr] [--integrator rkc|euler] [--path-tol p] [--calm-steps K]
 *                    [--load FILE] [--save FILE] [--log]
 *   --skin s      relax.skin in r0 (default 0.3)
 *   --damping s   relax.damping (default 0.5, the scene default)
 *   --growth-tol T, --stop-share s, --stop-ceiling c: relax.growth_tol, relax.stop_share,
 *                 relax.stop_ceiling (default: the scene defaults)
 *   --joins r, --refresh n: relax.joins, relax.refresh (default: the scene defaults; with
 *                 --load they apply to --levers only: the state loads with the defaults)
 *   --delta0 d    mechanics.delta0, the horizon factor (default 1.05, Table 1)
 *   --load FILE   start from a state saved by --save (same kappa, tol, seed, block)
 *   --save FILE   write the final state (fol_sim_serialize) to FILE
 *   --log         one line per step: seconds so far, cells, divisions, force evaluations of
 *                 both relaxations and of their settling (overdamped)
 *   --levers      then one growth substep of the final state relaxed with each setting of the
 *                 relaxation levers (masses, damping, stop_share), against the same state
 *                 relaxed to 1e-9: iterations, the largest position error / r0 and the error
 *                 of the fitted F (doc/tradeoff.md's one-relaxation bounds: 2e-3 r0, 2e-4) */
#include <lapacke.h>
#include <omp.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include "folia/fit.h"
#include "cells/grid.h"
#include "cells/peri.h"
#include "cells/growth.h"
#include "cells/relax.h"
#include "folia/scene.h"
#include "folia/sim.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static long peak_kib(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_maxrss; /* KiB on Linux */
}

/* c relaxed with rp into *out (a copy); its iterations. */
static fol_relax_stats last; /* of the last relax_copy */

static int relax_copy(const fol_clone *c, const fol_params *p, const fol_relax_params *rp, fol_clone *out)
{
    fol_error e = {0};
    fol_relaxer *rx = NULL;
    fol_relax_stats st;
    memset(out, 0, sizeof *out);
    if (fol_clone_copy(out, c, &e) || fol_relaxer_create(&rx, &e) || fol_relax(rx, out, &p->mech, rp, &st, &e)) {
        fprintf(stderr, "bench_clone: %s\n", e.msg);
        exit(1);
    }
    fol_relaxer_destroy(rx);
    last = st;
    return st.iterations;
}

/* Largest distance / r0 between the cells of a and b matched by id once a is moved onto b
 * by the rigid motion that fits best (Kabsch): a free clone may drift or turn as a whole
 * while it relaxes, at no cost in energy; and how many cells exceed lim. */
static double pos_err(const fol_clone *a, const fol_clone *b, double r0, double lim, long *over)
{
    long *ix = malloc((size_t)(a->next_id + 1) * sizeof *ix);
    for (size_t j = 0; j < b->n; j++)
        ix[b->id[j]] = (long)j;
    double ca[3] = {0}, cb[3] = {0}, H[9] = {0};
    for (size_t j = 0; j < a->n; j++)
        for (int q = 0; q < 3; q++) {
            ca[q] += a->pos[3 * j + q] / (double)a->n;
            cb[q] += b->pos[3 * ix[a->id[j]] + q] / (double)a->n;
        }
    for (size_t j = 0; j < a->n; j++)
        for (int p = 0; p < 3; p++)
            for (int q = 0; q < 3; q++)
                H[3 * p + q] += (a->pos[3 * j + p] - ca[p]) * (b->pos[3 * ix[a->id[j]] + q] - cb[q]);
    double S[3], U[9], Vt[9], sup[2], R[9];
    LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'A', 'A', 3, 3, H, 3, S, U, 3, Vt, 3, sup);
    double d = 1.0; /* R = V diag(1, 1, det) U^T: a rotation, no reflection */
    for (int pass = 0; pass < 2; pass++) {
        for (int p = 0; p < 3; p++)
            for (int q = 0; q < 3; q++) {
                R[3 * p + q] = 0.0;
                for (int k = 0; k < 3; k++)
                    R[3 * p + q] += Vt[3 * k + p] * (k == 2 ? d : 1.0) * U[3 * q + k];
            }
        double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                     R[2] * (R[3] * R[7] - R[4] * R[6]);
        if (det > 0.0)
            break;
        d = -1.0;
    }
    double worst = 0.0;
    *over = 0;
    for (size_t j = 0; j < a->n; j++) {
        const double *x = a->pos + 3 * j, *y = b->pos + 3 * ix[a->id[j]];
        double s2 = 0.0;
        for (int p = 0; p < 3; p++) {
            double rx = cb[p] - y[p];
            for (int q = 0; q < 3; q++)
                rx += R[3 * p + q] * (x[q] - ca[q]);
            s2 += rx * rx;
        }
        double dist = sqrt(s2) / r0;
        worst = dist > worst ? dist : worst;
        *over += dist > lim;
    }
    free(ix);
    return worst;
}

/* The residual of c with the horizons of eqn 21 at its positions (not the sticky ones of
 * its relaxation), and the cells at or above tol by it. */
static double fresh_residual(const fol_clone *c, const fol_params *p, double tol, long *above)
{
    fol_peri pe;
    fol_grid *g;
    fol_nlist nl;
    fol_peri_init(&pe);
    fol_nlist_init(&nl);
    double *rc = malloc(c->n * sizeof *rc), *f = malloc(3 * c->n * sizeof *f), worst = 0.0;
    if (fol_peri_setup(&pe, c, &p->mech, NULL) || fol_grid_create(&g, NULL) ||
        fol_grid_build(g, c->pos, c->n, pe.hz_max, NULL))
        exit(1);
    for (size_t j = 0; j < c->n; j++)
        rc[j] = pe.hz_max;
    if (fol_grid_neighbours(g, c->pos, rc, &nl, NULL))
        exit(1);
    fol_peri_forces(&pe, c->pos, &nl, NULL, f);
    double scale = p->mech.E * p->mech.r0 * p->mech.r0;
    *above = 0;
    for (size_t j = 0; j < c->n; j++) {
        double r = sqrt(f[3 * j] * f[3 * j] + f[3 * j + 1] * f[3 * j + 1] + f[3 * j + 2] * f[3 * j + 2]) / scale;
        worst = r > worst ? r : worst;
        *above += !(r < tol);
    }
    free(rc);
    free(f);
    fol_nlist_free(&nl);
    fol_grid_destroy(g);
    fol_peri_free(&pe);
    return worst;
}

static const char *joins_name(int j)
{
    return j == FOL_JOINS_CONTACT ? "contact" : j == FOL_JOINS_NONE ? "none" : "horizon";
}

static int joins_of(const char *s)
{
    return !strcmp(s, "contact") ? FOL_JOINS_CONTACT : !strcmp(s, "none") ? FOL_JOINS_NONE : FOL_JOINS_HORIZON;
}

/* One setting of the levers: the relaxation of start, compared with ref (-> JSON line). */
static void lever_line(const fol_clone *start, const fol_params *p, const fol_relax_params *rp,
                       const char *against, const fol_clone *ref, const double *Fref)
{
    fol_clone c;
    fol_error e = {0};
    int it = relax_copy(start, p, rp, &c);
    double F[9], dF = NAN;
    if (Fref && fol_fit_clone(&c, F, NULL, &e) == FOL_OK)
        for (int q = 0; q < 9; q++)
            dF = q ? fmax(dF, fabs(F[q] - Fref[q])) : fabs(F[q] - Fref[q]);
    long over, above;
    double ep = pos_err(&c, ref, p->mech.r0, 2e-3, &over);
    double fresh = fresh_residual(&c, p, rp->tol, &above);
    printf("{\"bench\": \"levers\", \"cells\": %zu, \"masses\": \"%s\", \"damping\": %g, \"stop_share\": %g, "
           "\"joins\": \"%s\", \"refresh\": %d, "
           "\"tol\": %g, \"against\": \"%s\", \"iterations\": %d, \"max_pos_error_r0\": %.3e, "
           "\"cells_over_2e-3_r0\": %ld, \"F_error\": %.3e, \"eqn21_residual\": %.3e, \"eqn21_cells_above_tol\": %ld, "
           "\"refreshes\": %d, \"bonds_changed\": %d}\n",
           c.n, rp->masses ? "tangent" : "bonds", rp->damping, rp->stop_share, joins_name(rp->joins), rp->refresh,
           rp->tol, against, it, ep, over, dF,
           fresh, above, last.refreshes, last.changed);
    fflush(stdout);
    fol_clone_free(&c);
}

/* For each way of relaxing (masses, damping): its own reference at 1e-9, then relax.tol
 * strictly and with stop_share, against it (the static error of the setting); and the
 * reference against the bonds reference (where another fictitious path settles). */
static void levers(const fol_clone *state, const fol_params *p)
{
    fol_clone start, ref0;
    fol_error e = {0};
    if (fol_clone_copy(&start, state, &e))
        exit(1);
    fol_growth_grow(&start);
    const struct { int masses; double damping; } way[] = {
        {FOL_MASSES_BONDS, 0.5}, {FOL_MASSES_TANGENT, 0.5}, {FOL_MASSES_TANGENT, 0.3}};
    const double share[] = {0.0, 1e-3, 3e-3};
    double F0[9];
    int fit = 0;
    for (size_t w = 0; w < sizeof way / sizeof *way; w++) {
        fol_relax_params rp = p->relax;
        rp.masses = way[w].masses;
        rp.damping = way[w].damping;
        rp.stop_share = 0.0;
        rp.tol = 1e-9;
        rp.max_iter = 2000000;
        fol_clone ref;
        double Fref[9];
        if (w == 0) {
            relax_copy(&start, p, &rp, &ref0);
            fit = fol_fit_clone(&ref0, F0, NULL, &e) == FOL_OK; /* a clone from one cell has one marker */
        }
        lever_line(&start, p, &rp, "bonds 0.5 at 1e-9", &ref0, fit ? F0 : NULL);
        relax_copy(&start, p, &rp, &ref);
        int fr = fol_fit_clone(&ref, Fref, NULL, &e) == FOL_OK;
        rp.max_iter = 200000;
        for (size_t k = 0; k < sizeof share / sizeof *share; k++) {
            rp.tol = p->relax.tol;
            rp.stop_share = share[k];
            lever_line(&start, p, &rp, "itself at 1e-9", &ref, fr ? Fref : NULL);
        }
        fol_clone_free(&ref);
    }
    fol_clone_free(&ref0);
    fol_clone_free(&start);
}

int main(int argc, char **argv)
{
    long target = 10000;
    fol_params defaults;
    fol_params_defaults(&defaults);
    double kappa = 2.0, tol = 1e-4, skin = 0.3, damping = 0.5, delta0 = 1.05;
    double growth_tol = defaults.relax.growth_tol, stop_share = defaults.relax.stop_share,
           stop_ceiling = defaults.relax.stop_ceiling;
    int masses = defaults.relax.masses, joins = defaults.relax.joins, refresh = defaults.relax.refresh;
    int dynamics = defaults.relax.dynamics, integrator = defaults.relax.integrator;
    double path_tol = defaults.relax.path_tol;
    int calm_steps = defaults.relax.calm_steps;
    unsigned long long seed = 1;
    int block = 0, log = 0, lever = 0;
    const char *load = NULL, *save = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--cells") && i + 1 < argc) target = atol(argv[++i]);
        else if (!strcmp(argv[i], "--kappa") && i + 1 < argc) kappa = atof(argv[++i]);
        else if (!strcmp(argv[i], "--tol") && i + 1 < argc) tol = atof(argv[++i]);
        else if (!strcmp(argv[i], "--skin") && i + 1 < argc) skin = atof(argv[++i]);
        else if (!strcmp(argv[i], "--damping") && i + 1 < argc) damping = atof(argv[++i]);
        else if (!strcmp(argv[i], "--growth-tol") && i + 1 < argc) growth_tol = atof(argv[++i]);
        else if (!strcmp(argv[i], "--stop-share") && i + 1 < argc) stop_share = atof(argv[++i]);
        else if (!strcmp(argv[i], "--stop-ceiling") && i + 1 < argc) stop_ceiling = atof(argv[++i]);
        else if (!strcmp(argv[i], "--masses") && i + 1 < argc) masses = !strcmp(argv[++i], "tangent");
        else if (!strcmp(argv[i], "--delta0") && i + 1 < argc) delta0 = atof(argv[++i]);
        else if (!strcmp(argv[i], "--dynamics") && i + 1 < argc) dynamics = !strcmp(argv[++i], "adr") ? FOL_DYNAMICS_ADR : FOL_DYNAMICS_OVERDAMPED;
        else if (!strcmp(argv[i], "--integrator") && i + 1 < argc) integrator = !strcmp(argv[++i], "euler") ? FOL_INTEGRATOR_EULER : FOL_INTEGRATOR_RKC;
        else if (!strcmp(argv[i], "--path-tol") && i + 1 < argc) path_tol = atof(argv[++i]);
        else if (!strcmp(argv[i], "--calm-steps") && i + 1 < argc) calm_steps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--joins") && i + 1 < argc) joins = joins_of(argv[++i]);
        else if (!strcmp(argv[i], "--refresh") && i + 1 < argc) refresh = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--seed") && i + 1 < argc) seed = strtoull(argv[++i], NULL, 10);
        else if (!strcmp(argv[i], "--block") && i + 1 < argc) block = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--load") && i + 1 < argc) load = argv[++i];
        else if (!strcmp(argv[i], "--save") && i + 1 < argc) save = argv[++i];
        else if (!strcmp(argv[i], "--log")) log = 1;
        else if (!strcmp(argv[i], "--levers")) lever = 1;
        else {
            fprintf(stderr, "usage: bench_clone [--cells N] [--kappa K] [--tol T] [--seed S] [--block n] [--skin s] [--damping s] [--growth-tol T] [--stop-share s] [--stop-ceiling c] [--masses bonds|tangent] [--joins horizon|contact|none] [--refresh n] [--delta0 d] [--dynamics overdamped|adr] [--integrator rkc|euler] [--path-tol p] [--calm-steps K] [--load F] [--save F] [--log] [--levers]\n");
            return 2;
        }
    }
    fol_params p;
    memset(&p, 0, sizeof p);
    p.stages = FOL_STAGE_CELLS;
    p.seed = seed;
    p.mech = (fol_mech_params){.E = 1e3, .nu = 0.45, .r0 = 1e-5, .delta0 = delta0, .s_max = 1.15};
    p.relax = (fol_relax_params){.dynamics = dynamics, .integrator = integrator, .path_tol = path_tol, .calm_steps = calm_steps,
                                 .tol = tol, .max_iter = defaults.relax.max_iter, .on_cap = FOL_CAP_WARN, .skin = skin, .damping = damping,
                                 .growth_tol = growth_tol, .stop_share = stop_share, .stop_ceiling = stop_ceiling,
                                 .masses = masses, .joins = load ? 0 : joins, .refresh = load ? 0 : refresh};
    p.cells.initial = block > 0 ? FOL_INIT_BLOCK : FOL_INIT_SINGLE;
    p.cells.block_n = block > 0 ? block : 1;
    p.cells.r_mean = 0.01;
    p.cells.r_std = 0.005;
    p.cells.r_min = 0.001;
    p.cells.mu[0] = 1.0;
    p.cells.sampler = FOL_VMF_WOOD;
    p.cells.kappa[0] = kappa;
    p.cells.n_kappa = 1;
    p.cells.clones = 1;
    p.cells.stop_cells = target;
    p.cells.max_steps = 100000;
    p.fit.every = 1;

    fol_error err = {0};
    fol_sim *s = NULL;
    double t0 = now();
    if (load) {
        FILE *fp = fopen(load, "rb");
        if (!fp) {
            perror(load);
            return 1;
        }
        fseek(fp, 0, SEEK_END);
        long len = ftell(fp);
        rewind(fp);
        void *buf = malloc((size_t)len);
        int ok = buf && fread(buf, 1, (size_t)len, fp) == (size_t)len;
        fclose(fp);
        if (!ok || fol_sim_deserialize(&s, &p, buf, (size_t)len, &err)) {
            fprintf(stderr, "bench_clone: %s: %s\n", load, ok ? err.msg : "cannot read");
            return 1;
        }
        free(buf);
    } else if (fol_sim_create(&s, &p, 0, 0, &err)) {
        fprintf(stderr, "bench_clone: %s\n", err.msg);
        return 1;
    }
    long iters = 0, settle_iters = 0, capped = 0, rebuilds = 0, remasses = 0, unbonded = 0, refreshes = 0, left = 0;
    double max_move = 0.0;
    long next2 = 1024, next10 = 1000, relaxations = 0;
    while (!fol_sim_finished(s)) {
        fol_step_record r;
        if (fol_sim_step(s, &r, &err)) {
            fprintf(stderr, "bench_clone: %s\n", err.msg);
            fol_sim_destroy(s);
            return 1;
        }
        iters += r.relax_growth.iterations + r.relax_division.iterations;
        settle_iters += r.relax_growth.settle_iterations + r.relax_division.settle_iterations;
        relaxations += 1 + (r.divisions > 0);
        capped += r.relax_growth.capped + r.relax_division.capped;
        rebuilds += r.relax_growth.rebuilds + r.relax_division.rebuilds;
        remasses += r.relax_growth.remasses + r.relax_division.remasses;
        refreshes += r.relax_growth.refreshes + r.relax_division.refreshes;
        left += (refresh && r.relax_growth.changed) + (refresh && r.divisions > 0 && r.relax_division.changed);
        unbonded = r.relax_division.unbonded;
        max_move = fmax(max_move, fmax(r.relax_growth.max_move, r.relax_division.max_move));
        size_t n = fol_sim_clone(s)->n;
        if (log)
            printf("{\"bench\": \"step\", \"step\": %d, \"seconds\": %.3f, \"cells\": %zu, \"divisions\": %d, "
                   "\"growth_iterations\": %d, \"division_iterations\": %d, \"growth_settle\": %d, "
                   "\"division_settle\": %d, \"rebuilds\": %d}\n",
                   r.step, now() - t0, n, r.divisions, r.relax_growth.iterations, r.relax_division.iterations,
                   r.relax_growth.settle_iterations, r.relax_division.settle_iterations,
                   r.relax_growth.rebuilds + r.relax_division.rebuilds);
        if ((long)n >= next2 || (long)n >= next10 || fol_sim_finished(s)) {
            printf("{\"bench\": \"clone\", \"dynamics\": \"%s\", \"integrator\": \"%s\", \"path_tol\": %g, \"calm_steps\": %d, "
                   "\"threads\": %d, \"kappa\": %g, \"tol\": %g, \"damping\": %g, "
                   "\"growth_tol\": %g, \"stop_share\": %g, \"stop_ceiling\": %g, \"masses\": \"%s\", "
                   "\"joins\": \"%s\", \"refresh\": %d, \"refreshes\": %ld, \"refresh_capped\": %ld, "
                   "\"cells\": %zu, \"steps\": %d, \"seconds\": %.3f, \"peak_rss_kib\": %ld, \"relax_iterations\": %ld, \"settle_iterations\": %ld, "
                   "\"relaxations\": %ld, \"capped_relaxations\": %ld, \"rebuilds\": %ld, "
                   "\"mass_updates\": %ld, \"max_move_r0\": %.3g, \"unbonded\": %ld}\n",
                   dynamics == FOL_DYNAMICS_ADR ? "adr" : "overdamped",
                   integrator == FOL_INTEGRATOR_EULER ? "euler" : "rkc", path_tol, calm_steps, omp_get_max_threads(), kappa, tol, damping, growth_tol, stop_share, stop_ceiling,
                   masses ? "tangent" : "bonds", joins_name(joins), refresh, refreshes, left, n, r.step, now() - t0, peak_kib(), iters, settle_iters,
                   relaxations, capped, rebuilds, remasses, max_move / p.mech.r0, unbonded);
            fflush(stdout);
            while (next2 <= (long)n)
                next2 *= 2;
            while (next10 <= (long)n)
                next10 *= 10;
        }
    }
    if (save) {
        void *buf;
        size_t len;
        FILE *fp = NULL;
        if (fol_sim_serialize(s, &buf, &len, &err) || !(fp = fopen(save, "wb")) ||
            fwrite(buf, 1, len, fp) != len || fclose(fp)) {
            fprintf(stderr, "bench_clone: cannot save %s\n", save);
            return 1;
        }
        free(buf);
    }
    p.relax.joins = joins; /* a state saved with the defaults loads with them, the rule then applies */
    p.relax.refresh = refresh;
    if (lever)
        levers(fol_sim_clone(s), &p);
    fol_sim_destroy(s);
    return 0;
}
