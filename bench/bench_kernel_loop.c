/* bench_kernel_loop: one force kernel in a plain loop, for thread and placement
 * experiments (`taskset`, OMP_PROC_BIND, two processes at once): a packed blob of N cells
 * (random g), bound once, then fol_peri_bound_forces REPS times on OMP_NUM_THREADS
 * threads.  One JSON object.
 * usage: bench_kernel_loop [N] [REPS] [phases|phases-nocopy]   (FOLIA_KERNEL: kernel)
 *   phases         the loop inside one parallel region, as the relaxer runs it (one part
 *                  of the bind per thread): copy of the positions into the part's nodes
 *                  (and their publishing), ghost positions + pass 1, ghost coefficients +
 *                  pass 2, each timed on thread 0 (including its wait at the phase's
 *                  barrier; busy0: without)
 *   phases-nocopy  the same without the copy (positions already in the nodes) */
#include <string.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>

#include "bench/blob.h"
#include "cells/grid.h"
#include "cells/peri.h"
#include "cells/peri_bound.h"

int main(int argc, char **argv)
{
    size_t n = argc > 1 ? (size_t)atof(argv[1]) : 10000;
    int reps = argc > 2 ? atoi(argv[2]) : 2000;
    const double r0 = 1e-5, skin = 0.5 * r0;
    const fol_mech_params mp = {.E = 1e3, .nu = 0.45, .r0 = r0, .delta0 = 1.05, .s_max = 1.15};
    fol_clone c;
    fol_clone_init(&c, n, NULL);
    uint64_t seed = 5;
    fol_peri p;
    fol_peri_init(&p);
    const char *kname = getenv("FOLIA_KERNEL"); /* the benchmark, not the library, reads it */
    p.kernel = kname ? fol_peri_kernel_from_name(kname) : FOL_KERNEL_AUTO;
    fol_grid *g;
    fol_nlist nl;
    fol_nlist_init(&nl);
    if (blob_fcc(&c, n, r0) || fol_grid_create(&g, NULL)) {
        fprintf(stderr, "out of memory\n");
        return 1;
    }
    for (size_t j = 0; j < c.n; j++)
        c.g[j] = 0.26 * blob_uniform(&seed);
    /* Morton order, as the relaxer keeps it */
    fol_peri_setup(&p, &c, &mp, NULL);
    fol_grid_build(g, c.pos, c.n, p.hz_max + skin, NULL);
    fol_clone_permute(&c, fol_grid_order(g), NULL, NULL);
    fol_grid_reindex(g);
    fol_peri_setup(&p, &c, &mp, NULL);
    double *rc = malloc(c.n * sizeof *rc), *f = malloc(3 * c.n * sizeof *f);
    for (size_t j = 0; j < c.n; j++)
        rc[j] = p.node[j].hz + skin;
    fol_grid_neighbours(g, c.pos, rc, &nl, NULL);
    uint8_t *flag = calloc((size_t)nl.start[c.n] + 1, 1);
    fol_peri_forces(&p, c.pos, &nl, flag, f); /* flags set, as inside a relaxation */
    int nparts = omp_get_max_threads(); /* one part per thread, as the relaxer binds */
    if (fol_peri_bind(&p, &nl, flag, nparts, NULL)) {
        fprintf(stderr, "out of memory\n");
        return 1;
    }
    const char *mode = argc > 3 ? argv[3] : "";
    if (!strncmp(mode, "phases", 6)) {
        int copy = strcmp(mode, "phases-nocopy") != 0;
        double tc = 0.0, t1 = 0.0, t2 = 0.0, busy[2] = {0.0, 0.0};
#pragma omp parallel
        {
            int t = omp_get_thread_num(), mine = t < fol_peri_bound_parts(&p); /* one part per thread */
            size_t j0 = 0, j1 = 0;
            if (mine)
                fol_peri_part_rows(&p, t, &j0, &j1);
            fol_peri_node *own = mine ? fol_peri_part_node(&p, t, j0) : NULL;
            for (int r = 0; r < reps; r++) {
                double a = omp_get_wtime();
                if (copy && mine) {
                    for (size_t j = j0; j < j1; j++)
                        memcpy(own[j - j0].y, c.pos + 3 * j, 3 * sizeof(double));
                    fol_peri_bound_publish_positions(&p, j0, j1);
                }
#pragma omp barrier
                double b1 = omp_get_wtime();
                if (mine) {
                    fol_peri_bound_ghost_positions(&p, t);
                    fol_peri_bound_pass1(&p, j0, j1);
                }
                double e1 = omp_get_wtime();
#pragma omp barrier
                double b2 = omp_get_wtime();
                if (mine) {
                    fol_peri_bound_ghost_coefficients(&p, t);
                    fol_peri_bound_pass2(&p, j0, j1, f);
                }
                double e2 = omp_get_wtime();
#pragma omp barrier
                if (t == 0) {
                    tc += b1 - a;
                    t1 += b2 - b1;
                    t2 += omp_get_wtime() - b2;
                    busy[0] += e1 - b1;
                    busy[1] += e2 - b2;
                }
            }
        }
        printf("{\"bench\":\"kernel_phases\",\"kernel\":\"%s\",\"cells\":%zu,\"threads\":%d,\"evaluations\":%d,"
               "\"copy_us\":%.1f,\"pass1_us\":%.1f,\"pass2_us\":%.1f,\"pass1_busy0_us\":%.1f,"
               "\"pass2_busy0_us\":%.1f,\"ghosts_part0\":%zu}\n",
               fol_peri_kernel_name(fol_peri_kernel(&p)), c.n, omp_get_max_threads(), reps, 1e6 * tc / reps,
               1e6 * t1 / reps, 1e6 * t2 / reps, 1e6 * busy[0] / reps, 1e6 * busy[1] / reps,
               p.sell->part[0].nbefore + p.sell->part[0].nafter);
        return 0;
    }
    double t0 = omp_get_wtime();
    for (int r = 0; r < reps; r++)
        fol_peri_bound_forces(&p, c.pos, f);
    double dt = omp_get_wtime() - t0;
    printf("{\"bench\":\"kernel_loop\",\"kernel\":\"%s\",\"cells\":%zu,\"threads\":%d,\"evaluations\":%d,"
           "\"ms_per_evaluation\":%.4f}\n",
           fol_peri_kernel_name(fol_peri_kernel(&p)), c.n, omp_get_max_threads(), reps, 1e3 * dt / reps);
    free(rc);
    free(f);
    free(flag);
    fol_nlist_free(&nl);
    fol_grid_destroy(g);
    fol_peri_free(&p);
    fol_clone_free(&c);
    return 0;
}
