/* Test and benchmark helper: packed spherical blobs of cells.
 *
 * blob_fcc: the n sites of a face-centred cubic lattice (nearest-neighbour distance
 * 2 r0, i.e. touching cells of radius r0) closest to the origin, ties broken by lattice
 * index, so the blob is deterministic.  g = 0, radius r0: every nearest-neighbour bond
 * sits at its stretch-free length and next-nearest sites (2.83 r0) are outside the
 * default horizon (2.1 r0).  A small deterministic RNG (splitmix64) is included so tests
 * and benchmarks do not depend on the rng module. */
#ifndef FOLIA_BENCH_BLOB_H
#define FOLIA_BENCH_BLOB_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "folia/clone.h"

static inline uint64_t blob_rng(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

/* Uniform in [0, 1). */
static inline double blob_uniform(uint64_t *s)
{
    return (double)(blob_rng(s) >> 11) * (1.0 / 9007199254740992.0);
}

typedef struct blob_site {
    double d2;
    long index;
    double x[3];
} blob_site;

static int blob_site_cmp(const void *a, const void *b)
{
    const blob_site *p = a, *q = b;
    if (p->d2 != q->d2)
        return p->d2 < q->d2 ? -1 : 1;
    return (p->index > q->index) - (p->index < q->index);
}

/* Fill c (initialised, empty) with an n-cell FCC blob; returns 0 or -1 (no memory). */
static inline int blob_fcc(fol_clone *c, size_t n, double r0)
{
    static const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
    double a = 2.0 * sqrt(2.0) * r0; /* cubic cell side */
    double radius = r0 * cbrt((double)n / 0.74) + 2.0 * a;
    long L = (long)ceil(radius / a) + 1;
    size_t cap = (size_t)(2 * L + 1) * (size_t)(2 * L + 1) * (size_t)(2 * L + 1) * 4;
    blob_site *s = malloc(cap * sizeof *s);
    if (!s)
        return -1;
    size_t m = 0;
    /* Offset by a quarter cell so that the blob is not centred on a lattice site. */
    for (long i = -L; i <= L; i++)
        for (long j = -L; j <= L; j++)
            for (long k = -L; k <= L; k++)
                for (int b = 0; b < 4; b++) {
                    blob_site *t = &s[m];
                    t->x[0] = a * (i + basis[b][0] + 0.25);
                    t->x[1] = a * (j + basis[b][1] + 0.25);
                    t->x[2] = a * (k + basis[b][2] + 0.25);
                    t->d2 = t->x[0] * t->x[0] + t->x[1] * t->x[1] + t->x[2] * t->x[2];
                    t->index = (long)m;
                    m++;
                }
    qsort(s, m, sizeof *s, blob_site_cmp);
    if (n > m)
        n = m;
    if (fol_clone_reserve(c, c->n + n, NULL)) {
        free(s);
        return -1;
    }
    for (size_t q = 0; q < n; q++)
        if (fol_clone_push(c, s[q].x, 0.0, 0.0, r0, 0, -1, -1, 0, NULL, NULL)) {
            free(s);
            return -1;
        }
    free(s);
    return 0;
}

/* Simple cubic n x n x n block of spacing 2 r0 (the paper's initial 3x3x3 block). */
static inline int blob_block(fol_clone *c, int nb, double r0)
{
    for (int i = 0; i < nb; i++)
        for (int j = 0; j < nb; j++)
            for (int k = 0; k < nb; k++) {
                double x[3] = {2.0 * r0 * i, 2.0 * r0 * j, 2.0 * r0 * k};
                if (fol_clone_push(c, x, 0.0, 0.0, r0, 0, -1, -1, 0, NULL, NULL))
                    return -1;
            }
    return 0;
}

#endif
