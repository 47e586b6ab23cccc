#include <criterion/criterion.h>
#include <omp.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bench/blob.h"
#include "cells/grid.h"

static int cmp_i32(const void *a, const void *b)
{
    int32_t x = *(const int32_t *)a, y = *(const int32_t *)b;
    return (x > y) - (x < y);
}

/* The grid's lists must equal an O(n^2) search with the same predicate. */
static void check_against_brute(const double *pos, size_t n, const double *rc, double h)
{
    fol_grid *g;
    fol_nlist nl;
    fol_nlist_init(&nl);
    cr_assert_eq(fol_grid_create(&g, NULL), FOL_OK);
    cr_log_info("vector scan: %d", fol_grid_set_vector_scan(g, 1));
    fol_error err;
    cr_assert_eq(fol_grid_build(g, pos, n, h, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(fol_grid_neighbours(g, pos, rc, &nl, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(nl.n, n);
    int32_t *row = malloc((n + 1) * sizeof *row);
    int32_t *got = malloc((n + 1) * sizeof *got);
    size_t total = 0;
    for (size_t i = 0; i < n; i++) {
        size_t m = 0;
        for (size_t j = 0; j < n; j++) {
            if (j == i)
                continue;
            double dx = pos[3 * j] - pos[3 * i], dy = pos[3 * j + 1] - pos[3 * i + 1],
                   dz = pos[3 * j + 2] - pos[3 * i + 2];
            double r = rc ? (rc[j] > rc[i] ? rc[j] : rc[i]) : h;
            if (dx * dx + dy * dy + dz * dz < r * r)
                row[m++] = (int32_t)j;
        }
        size_t len = (size_t)(nl.start[i + 1] - nl.start[i]);
        cr_assert_eq(len, m, "row %zu: grid %zu neighbours, brute force %zu", i, len, m);
        if (len)
            memcpy(got, nl.idx + nl.start[i], len * sizeof *got);
        qsort(got, len, sizeof *got, cmp_i32);
        for (size_t q = 0; q < m; q++)
            cr_assert_eq(got[q], row[q], "row %zu differs", i);
        total += m;
    }
    cr_assert_eq((size_t)nl.start[n], total);
    /* the scan one by one gives the same rows in the same order as the default (8 at a
     * time where the CPU has AVX-512) */
    fol_nlist other;
    fol_nlist_init(&other);
    fol_grid_set_vector_scan(g, 0);
    cr_assert_eq(fol_grid_neighbours(g, pos, rc, &other, &err), FOL_OK, "%s", err.msg);
    cr_assert_eq(memcmp(nl.start, other.start, (n + 1) * sizeof *nl.start), 0);
    cr_assert_eq(memcmp(nl.idx, other.idx, total * sizeof *nl.idx), 0, "scans differ");
    fol_nlist_free(&other);
    free(row);
    free(got);
    fol_nlist_free(&nl);
    fol_grid_destroy(g);
}

/* n points uniform in a cube of side `side` about the origin, cutoffs in [h/2, h). */
static void random_cloud(uint64_t seed, size_t n, double side, double h, double **pos, double **rc)
{
    *pos = malloc(3 * n * sizeof **pos);
    *rc = malloc(n * sizeof **rc);
    for (size_t i = 0; i < 3 * n; i++)
        (*pos)[i] = side * (blob_uniform(&seed) - 0.5);
    for (size_t i = 0; i < n; i++)
        (*rc)[i] = h * (0.5 + 0.5 * blob_uniform(&seed));
}

Test(grid, random_cloud_matches_brute_force)
{
    size_t n = 800;
    double h = 2.5e-5, *pos, *rc;
    random_cloud(42, n, 2e-4, h, &pos, &rc);
    check_against_brute(pos, n, rc, h);
    check_against_brute(pos, n, NULL, h);
    free(pos);
    free(rc);
}

Test(grid, parallel_scan_matches_brute_force_and_one_thread)
{
    /* Above the parallel threshold, in input (not Morton) order: chunks of cells hold
     * scattered rows. */
    size_t n = 6000;
    double h = 2.5e-5, *pos, *rc;
    random_cloud(43, n, 4e-4, h, &pos, &rc);
    omp_set_num_threads(2);
    check_against_brute(pos, n, rc, h);
    fol_grid *g;
    fol_nlist a, b;
    fol_nlist_init(&a);
    fol_nlist_init(&b);
    cr_assert_eq(fol_grid_create(&g, NULL), FOL_OK);
    cr_assert_eq(fol_grid_build(g, pos, n, h, NULL), FOL_OK);
    cr_assert_eq(fol_grid_neighbours(g, pos, rc, &a, NULL), FOL_OK);
    omp_set_num_threads(1);
    cr_assert_eq(fol_grid_neighbours(g, pos, rc, &b, NULL), FOL_OK);
    omp_set_num_threads(2);
    cr_assert_eq(memcmp(a.start, b.start, (n + 1) * sizeof *a.start), 0);
    cr_assert_eq(memcmp(a.idx, b.idx, (size_t)a.start[n] * sizeof *a.idx), 0);
    cr_assert_gt(a.start[n], (int64_t)n);
    fol_nlist_free(&a);
    fol_nlist_free(&b);
    fol_grid_destroy(g);
    free(pos);
    free(rc);
}

Test(grid, points_on_cell_boundaries)
{
    /* A lattice of spacing h/2 starting at 0: points lie exactly on grid-cell faces and
     * many pairs sit exactly at the cutoff (excluded: strict inequality). */
    double h = 1.0;
    size_t n = 0, side = 7;
    double *pos = malloc(3 * side * side * side * sizeof *pos);
    for (size_t i = 0; i < side; i++)
        for (size_t j = 0; j < side; j++)
            for (size_t k = 0; k < side; k++) {
                pos[3 * n] = 0.5 * i;
                pos[3 * n + 1] = 0.5 * j;
                pos[3 * n + 2] = 0.5 * k;
                n++;
            }
    check_against_brute(pos, n, NULL, h);
    double *rc = malloc(n * sizeof *rc);
    for (size_t i = 0; i < n; i++)
        rc[i] = (i % 3) ? h : 0.5 * h;
    check_against_brute(pos, n, rc, h);
    /* Shift by a non-representable offset: still exact. */
    for (size_t i = 0; i < 3 * n; i++)
        pos[i] = pos[i] * 1e-5 + 0.1;
    for (size_t i = 0; i < n; i++)
        rc[i] = 1e-5;
    check_against_brute(pos, n, rc, 1e-5);
    free(pos);
    free(rc);
}

Test(grid, coincident_single_and_empty)
{
    uint64_t s = 7;
    size_t n = 60;
    double pos[3 * 60];
    for (size_t i = 0; i < 20; i++)
        for (int a = 0; a < 3; a++)
            pos[3 * i + a] = blob_uniform(&s);
    for (size_t i = 20; i < 60; i++) /* each of the first 20 points twice more */
        memcpy(pos + 3 * i, pos + 3 * (i % 20), 3 * sizeof(double));
    check_against_brute(pos, n, NULL, 0.3);
    for (size_t i = 0; i < 3 * n; i++)
        pos[i] = 5.0; /* all coincident */
    check_against_brute(pos, n, NULL, 0.3);
    check_against_brute(pos, 1, NULL, 0.3);

    fol_grid *g;
    fol_nlist nl;
    fol_nlist_init(&nl);
    cr_assert_eq(fol_grid_create(&g, NULL), FOL_OK);
    cr_assert_eq(fol_grid_build(g, pos, 0, 1.0, NULL), FOL_OK);
    cr_assert_eq(fol_grid_neighbours(g, pos, NULL, &nl, NULL), FOL_OK);
    cr_assert_eq(nl.n, 0);
    cr_assert_eq(nl.start[0], 0);
    fol_nlist_free(&nl);
    fol_grid_destroy(g);
}

Test(grid, far_apart_clusters_and_bad_input)
{
    /* Two clusters a kilometre apart: the grid cannot be dense over the box, yet is
     * exact (cells get enlarged past 2^20 per axis). */
    uint64_t s = 9;
    size_t n = 300;
    double *pos = malloc(3 * n * sizeof *pos);
    for (size_t i = 0; i < n; i++)
        for (int a = 0; a < 3; a++)
            pos[3 * i + a] = 1e-4 * blob_uniform(&s) + (i % 2 ? 1e3 : 0.0);
    check_against_brute(pos, n, NULL, 3e-5);

    fol_grid *g;
    fol_nlist nl;
    fol_nlist_init(&nl);
    fol_error err;
    cr_assert_eq(fol_grid_create(&g, NULL), FOL_OK);
    pos[7] = NAN;
    cr_assert_eq(fol_grid_build(g, pos, n, 1.0, &err), FOL_ENUMERIC);
    cr_assert(strstr(err.msg, "point 2") != NULL, "%s", err.msg);
    pos[7] = 0.0;
    cr_assert_eq(fol_grid_build(g, pos, n, 0.0, &err), FOL_EINPUT);
    cr_assert_eq(fol_grid_build(g, pos, n, 1e-5, &err), FOL_OK);
    double *rc = malloc(n * sizeof *rc);
    for (size_t i = 0; i < n; i++)
        rc[i] = 2e-5;
    cr_assert_eq(fol_grid_neighbours(g, pos, rc, &nl, &err), FOL_EINPUT);
    free(rc);
    fol_nlist_free(&nl);
    fol_grid_destroy(g);
    free(pos);
}

Test(grid, morton_order_is_a_permutation_and_reindex_keeps_sets)
{
    fol_clone c;
    cr_assert_eq(fol_clone_init(&c, 16, NULL), FOL_OK);
    cr_assert_eq(blob_fcc(&c, 2000, 1e-5), 0);
    size_t n = c.n;
    uint64_t s = 3;
    for (size_t i = 0; i < n; i++) { /* shuffle */
        size_t j = (size_t)(blob_uniform(&s) * (double)(i + 1));
        for (int a = 0; a < 3; a++) {
            double t = c.pos[3 * i + a]; c.pos[3 * i + a] = c.pos[3 * j + a]; c.pos[3 * j + a] = t;
        }
    }
    fol_grid *g;
    fol_nlist a, b;
    fol_nlist_init(&a);
    fol_nlist_init(&b);
    cr_assert_eq(fol_grid_create(&g, NULL), FOL_OK);
    double h = 2.4e-5;
    cr_assert_eq(fol_grid_build(g, c.pos, n, h, NULL), FOL_OK);
    cr_assert_eq(fol_grid_neighbours(g, c.pos, NULL, &a, NULL), FOL_OK);
    const size_t *perm = fol_grid_order(g);
    char *seen = calloc(n, 1);
    size_t *inv = malloc(n * sizeof *inv);
    for (size_t i = 0; i < n; i++) {
        cr_assert(perm[i] < n);
        cr_assert_eq(seen[perm[i]], 0);
        seen[perm[i]] = 1;
        inv[perm[i]] = i;
    }
    /* Morton order puts neighbours close: mean index distance within a row is small. */
    size_t *p = malloc(n * sizeof *p);
    memcpy(p, perm, n * sizeof *p);
    cr_assert_eq(fol_clone_permute(&c, p, NULL, NULL), FOL_OK);
    fol_grid_reindex(g);
    cr_assert_eq(fol_grid_neighbours(g, c.pos, NULL, &b, NULL), FOL_OK);
    double spread = 0.0;
    for (size_t i = 0; i < n; i++) {
        size_t old = p[i];
        size_t la = (size_t)(a.start[old + 1] - a.start[old]);
        size_t lb = (size_t)(b.start[i + 1] - b.start[i]);
        cr_assert_eq(la, lb);
        int32_t *x = malloc((la + 1) * sizeof *x), *y = malloc((la + 1) * sizeof *y);
        for (size_t q = 0; q < la; q++) {
            x[q] = (int32_t)inv[a.idx[a.start[old] + q]];
            y[q] = b.idx[b.start[i] + q];
            spread += fabs((double)y[q] - (double)i);
        }
        qsort(x, la, sizeof *x, cmp_i32);
        qsort(y, la, sizeof *y, cmp_i32);
        cr_assert_eq(memcmp(x, y, la * sizeof *x), 0, "row %zu", i);
        free(x);
        free(y);
    }
    spread /= (double)b.start[n];
    cr_assert_lt(spread, 0.2 * (double)n, "mean neighbour index distance %g", spread);
    free(seen);
    free(inv);
    free(p);
    fol_nlist_free(&a);
    fol_nlist_free(&b);
    fol_grid_destroy(g);
    fol_clone_free(&c);
}
