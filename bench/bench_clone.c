/* bench_clone: grow one cell (paper defaults, kappa 2) to N cells with relaxation after
 * every substep; report wall time, peak memory (getrusage) and relaxation iterations at
 * each milestone: every doubling from 1024 cells and each power of ten from 10^3, up to
 * --cells (so a short or killed run still reports).  One JSON object per line.
 * usage: bench_clone [--cells N] [--kappa K] [--tol T] [--seed S] [--block n] [--skin s]
 *                    [--damping s]
 *                    [--load FILE] [--save FILE] [--log]
 *   --skin s      relax.skin in r0 (default 0.3)
 *   --damping s   relax.damping (default 0.5, the scene default)
 *   --load FILE   start from a state saved by --save (same kappa, tol, seed, block)
 *   --save FILE   write the final state (fol_sim_serialize) to FILE
 *   --log         one line per step: cells, divisions, iterations of both relaxations */
#include <omp.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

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

int main(int argc, char **argv)
{
    long target = 10000;
    double kappa = 2.0, tol = 1e-4, skin = 0.3, damping = 0.5;
    unsigned long long seed = 1;
    int block = 0, log = 0;
    const char *load = NULL, *save = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--cells") && i + 1 < argc) target = atol(argv[++i]);
        else if (!strcmp(argv[i], "--kappa") && i + 1 < argc) kappa = atof(argv[++i]);
        else if (!strcmp(argv[i], "--tol") && i + 1 < argc) tol = atof(argv[++i]);
        else if (!strcmp(argv[i], "--skin") && i + 1 < argc) skin = atof(argv[++i]);
        else if (!strcmp(argv[i], "--damping") && i + 1 < argc) damping = atof(argv[++i]);
        else if (!strcmp(argv[i], "--seed") && i + 1 < argc) seed = strtoull(argv[++i], NULL, 10);
        else if (!strcmp(argv[i], "--block") && i + 1 < argc) block = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--load") && i + 1 < argc) load = argv[++i];
        else if (!strcmp(argv[i], "--save") && i + 1 < argc) save = argv[++i];
        else if (!strcmp(argv[i], "--log")) log = 1;
        else {
            fprintf(stderr, "usage: bench_clone [--cells N] [--kappa K] [--tol T] [--seed S] [--block n] [--skin s] [--damping s] [--load F] [--save F] [--log]\n");
            return 2;
        }
    }
    fol_params p;
    memset(&p, 0, sizeof p);
    p.stages = FOL_STAGE_CELLS;
    p.seed = seed;
    p.mech = (fol_mech_params){.E = 1e3, .nu = 0.45, .r0 = 1e-5, .delta0 = 1.05, .s_max = 1.15};
    p.relax = (fol_relax_params){.tol = tol, .max_iter = 20000, .on_cap = FOL_CAP_WARN, .skin = skin, .damping = damping};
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
    long iters = 0, capped = 0, rebuilds = 0, remasses = 0, unbonded = 0;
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
        relaxations += 1 + (r.divisions > 0);
        capped += r.relax_growth.capped + r.relax_division.capped;
        rebuilds += r.relax_growth.rebuilds + r.relax_division.rebuilds;
        remasses += r.relax_growth.remasses + r.relax_division.remasses;
        unbonded = r.relax_division.unbonded;
        max_move = fmax(max_move, fmax(r.relax_growth.max_move, r.relax_division.max_move));
        size_t n = fol_sim_clone(s)->n;
        if (log)
            printf("{\"bench\": \"step\", \"step\": %d, \"cells\": %zu, \"divisions\": %d, "
                   "\"growth_iterations\": %d, \"division_iterations\": %d, \"rebuilds\": %d}\n",
                   r.step, n, r.divisions, r.relax_growth.iterations, r.relax_division.iterations,
                   r.relax_growth.rebuilds + r.relax_division.rebuilds);
        if ((long)n >= next2 || (long)n >= next10 || fol_sim_finished(s)) {
            printf("{\"bench\": \"clone\", \"threads\": %d, \"kappa\": %g, \"tol\": %g, \"damping\": %g, "
                   "\"cells\": %zu, \"steps\": %d, \"seconds\": %.3f, \"peak_rss_kib\": %ld, \"relax_iterations\": %ld, "
                   "\"relaxations\": %ld, \"capped_relaxations\": %ld, \"rebuilds\": %ld, "
                   "\"mass_updates\": %ld, \"max_move_r0\": %.3g, \"unbonded\": %ld}\n",
                   omp_get_max_threads(), kappa, tol, damping, n, r.step, now() - t0, peak_kib(), iters,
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
    fol_sim_destroy(s);
    return 0;
}
