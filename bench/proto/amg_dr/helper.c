/* Prototype helper (bench/proto/amg_dr, not part of folia): the input of one relaxation
 * (bench_mech's blob after its growth step, or a saved bench_clone state's next growth or
 * division step) with ADR's iteration count on it, forces with sticky flags and list
 * rebuilds as in the relaxer, and the bonds for the Gauss-Newton matrix of amg.py. */
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "bench/blob.h"
#include "cells/grid.h"
#include "cells/peri.h"
#include "cells/relax.h"
#define R0 1e-5
static const fol_mech_params MECH = {.E = 1e3, .nu = 0.45, .r0 = R0, .delta0 = 1.05, .s_max = 1.15};
static fol_clone C;
static fol_peri P;
static fol_grid *G;
static fol_nlist NL, NL2;
static uint8_t *FLAG;
static double *YB, *RC;
static double SKIN;
static int REBUILDS;

static void build(const double *pos, int carry)
{
    size_t n = C.n;
    fol_grid_build(G, pos, n, P.hz_max + SKIN, NULL);
    for (size_t j = 0; j < n; j++) RC[j] = P.node[j].hz + SKIN;
    fol_grid_neighbours(G, pos, RC, &NL2, NULL);
    uint8_t *nf = calloc((size_t)NL2.start[n] + 1, 1);
    if (carry) fol_peri_carry_flags(&NL, FLAG, &NL2, nf);
    free(FLAG); FLAG = nf;
    fol_nlist t = NL; NL = NL2; NL2 = t;
    memcpy(YB, pos, 3 * n * sizeof(double));
    REBUILDS++;
}

/* ADR's iterations on a copy of C (the baseline of the same input). */
static int adr_iterations(fol_relaxer *r, const fol_relax_params *rp)
{
    fol_clone c2;
    fol_relax_stats st = {0};
    fol_clone_copy(&c2, &C, NULL);
    fol_relax(r, &c2, &MECH, rp, &st, NULL);
    fol_clone_free(&c2);
    return st.iterations;
}

/* The prototype's own state for C: nodes, grid, the first list (flags cleared). */
static long start(double skin)
{
    SKIN = skin * R0;
    fol_peri_init(&P);
    fol_peri_setup(&P, &C, &MECH, NULL);
    fol_grid_create(&G, NULL);
    fol_nlist_init(&NL);
    fol_nlist_init(&NL2);
    YB = malloc(3 * C.n * sizeof(double));
    RC = malloc(C.n * sizeof(double));
    build(C.pos, 0);
    REBUILDS = 0;
    return (long)C.n;
}

/* blob of n cells, initial ADR relaxation, g += 0.01, then ADR on a copy: returns n;
 * *adr_iter = ADR's iterations of the growth step. State: the pre-relaxation positions. */
long h_blob(long n, double skin, int *adr_iter, int do_adr)
{
    fol_clone_init(&C, n, NULL);
    blob_fcc(&C, n, R0);
    uint64_t seed = 12345;
    for (size_t j = 0; j < C.n; j++) C.g[j] = (cbrt(2.0) - 1.0) * blob_uniform(&seed);
    fol_relaxer *r; fol_relaxer_create(&r, NULL);
    fol_relax_params rp = {.tol = 1e-4, .max_iter = 100000, .on_cap = 0, .skin = 0.5, .damping = 0.5, .path_tol = 1e-2};
    fol_relax_stats st;
    fol_relax(r, &C, &MECH, &rp, &st, NULL);
    for (size_t j = 0; j < C.n; j++) C.g[j] += 0.01;
    if (do_adr)
        *adr_iter = adr_iterations(r, &rp);
    fol_relaxer_destroy(r);
    return start(skin);
}

void h_positions(double *pos) { memcpy(pos, C.pos, 3 * C.n * sizeof(double)); }
int h_rebuilds(void) { return REBUILDS; }
double h_fscale(void) { return MECH.E * R0 * R0; }

/* forces at pos; rebuild the list (flags carried) when the two largest moves exceed the skin */
void h_forces(const double *pos, double *f)
{
    size_t n = C.n;
    double d1 = 0, d2 = 0;
    for (size_t j = 0; j < n; j++) {
        double dx = pos[3*j] - YB[3*j], dy = pos[3*j+1] - YB[3*j+1], dz = pos[3*j+2] - YB[3*j+2];
        double d = sqrt(dx*dx + dy*dy + dz*dz);
        if (d > d1) { d2 = d1; d1 = d; } else if (d > d2) d2 = d;
    }
    if (d1 + d2 > SKIN) build(pos, 1);
    fol_peri_forces(&P, pos, &NL, FLAG, f);
}

/* forces without updating the flags (a copy), for finite differences */
void h_forces_frozen(const double *pos, double *f)
{
    size_t ne = (size_t)NL.start[C.n];
    uint8_t *save = malloc(ne + 1);
    memcpy(save, FLAG, ne);
    fol_peri_forces(&P, pos, &NL, save, f);
    free(save);
}

/* bonds of H_j (flag bit 0) at pos: row j, neighbour k, omega (unbroken), xi, u (3), and the
 * per-node m, dv into mm, dv.  Returns the count (call with cap 0 for the count). */
long h_bonds(const double *pos, long cap, int *J, int *K, double *om, double *xi, double *u,
             double *mm, double *dv, double *Kmod, double *mu)
{
    size_t n = C.n;
    double *f = malloc(3 * n * sizeof(double));
    h_forces_frozen(pos, f); /* fills P.m */
    free(f);
    long c = 0;
    for (size_t j = 0; j < n; j++) {
        for (int64_t e = NL.start[j]; e < NL.start[j + 1]; e++) {
            if (!(FLAG[e] & 1)) continue;
            if (c < cap) {
                int k = NL.idx[e];
                double dx = pos[3*k] - pos[3*j], dy = pos[3*k+1] - pos[3*j+1], dz = pos[3*k+2] - pos[3*j+2];
                double d = sqrt(dx*dx + dy*dy + dz*dz);
                double x = P.node[j].a + P.node[k].a;
                J[c] = (int)j; K[c] = k;
                xi[c] = x;
                om[c] = ((d - x) / x < MECH.s_max) ? 1.0 : 0.0;
                u[3*c] = dx / d; u[3*c+1] = dy / d; u[3*c+2] = dz / d;
            }
            c++;
        }
        if (cap) { mm[j] = P.m[j]; dv[j] = P.node[j].dv; }
    }
    *Kmod = P.K; *mu = P.mu;
    return c;
}

#include "folia/sim.h"
#include "cells/growth.h"
/* a saved bench_clone state: mode 0 = its next growth step; 1 = growth, ADR relaxation, then
 * the division step (own stream). *adr_iter: ADR on the returned input. */
long h_load(const char *path, int mode, double skin, int *adr_iter)
{
    fol_params p;
    memset(&p, 0, sizeof p);
    p.stages = FOL_STAGE_CELLS;
    p.seed = 1;
    p.mech = MECH;
    p.relax = (fol_relax_params){.tol = 1e-4, .max_iter = 20000, .on_cap = FOL_CAP_WARN, .skin = 0.3, .path_tol = 1e-2,
                                 .damping = getenv("PD") ? atof(getenv("PD")) : 0.5};
    p.cells.initial = FOL_INIT_SINGLE; p.cells.block_n = 1;
    p.cells.r_mean = 0.01; p.cells.r_std = 0.005; p.cells.r_min = 0.001;
    p.cells.mu[0] = 1.0; p.cells.sampler = FOL_VMF_WOOD; p.cells.kappa[0] = 2; p.cells.n_kappa = 1;
    p.cells.clones = 1; p.cells.stop_cells = 200000; p.cells.max_steps = 100000; p.fit.every = 1;
    FILE *fp = fopen(path, "rb");
    if (!fp) { perror(path); return -1; }
    fseek(fp, 0, SEEK_END); long len = ftell(fp); rewind(fp);
    void *buf = malloc((size_t)len);
    size_t got = fread(buf, 1, (size_t)len, fp);
    fclose(fp);
    if (got != (size_t)len) { fprintf(stderr, "%s: cannot read\n", path); return -1; }
    fol_sim *s; fol_error err;
    if (fol_sim_deserialize(&s, &p, buf, (size_t)len, &err)) { fprintf(stderr, "%s\n", err.msg); return -1; }
    fol_clone_copy(&C, fol_sim_clone(s), NULL);
    fol_sim_destroy(s);
    fol_relaxer *r; fol_relaxer_create(&r, NULL);
    fol_relax_stats st;
    fol_growth_grow(&C);
    if (mode == 1) {
        fol_relax(r, &C, &MECH, &p.relax, &st, NULL);
        fol_growth_streams gs;
        fol_growth_streams_init(&gs, 7, 0, 0, &err);
        int nd;
        fol_growth_divide(&C, &p.cells, 2.0, 1000, &gs, &nd, &err);
        fprintf(stderr, "divisions %d, cells %zu\n", nd, C.n);
    }
    *adr_iter = adr_iterations(r, &p.relax);
    fol_relaxer_destroy(r);
    return start(skin);
}
