/* folia: cell-list neighbour grid (spatial hashing) and Verlet neighbour lists.
 *
 * Points are binned into cubic grid cells of side h over their current bounding box
 * (no fixed box: the grid is rebuilt from the points every time, so it grows with the
 * clone).  Occupied grid cells are found through a hash table keyed by the Morton code
 * of the cell coordinates, so memory is O(points) whatever the extent.  Sorting the
 * points by that Morton code is also the space-filling-curve order used to reorder
 * the clone for memory locality (fol_grid_order).
 *
 * Neighbour lists are full (both directions) CSR lists:  j is in row i iff i != j and
 * |y_i - y_j| < max(rc_i, rc_j), rc a per-point cutoff with max rc <= h.  Rows are in
 * a deterministic order (independent of thread count). */
#ifndef FOLIA_GRID_H
#define FOLIA_GRID_H

#include <stddef.h>
#include <stdint.h>

#include "folia/error.h"

/* Full neighbour list in compressed-row form. */
typedef struct fol_nlist {
    size_t n;          /* rows (points) */
    int64_t *start;    /* n+1 row offsets into idx */
    int32_t *idx;      /* neighbour indices, start[n] entries */
    size_t cap_rows;   /* allocated rows (internal) */
    size_t cap_idx;    /* allocated entries (internal) */
} fol_nlist;

void fol_nlist_init(fol_nlist *nl);
void fol_nlist_free(fol_nlist *nl);
size_t fol_nlist_bytes(const fol_nlist *nl);

typedef struct fol_grid fol_grid;

int fol_grid_create(fol_grid **out, fol_error *err);
void fol_grid_destroy(fol_grid *g);

/* Bin n points pos[3n] into cells of side at least h (> 0; enlarged only if the
 * bounding box would need more than 2^20 cells per axis).  Non-finite coordinates are
 * FOL_ENUMERIC.  Computes the Morton order of the points. */
int fol_grid_build(fol_grid *g, const double *pos, size_t n, double h, fol_error *err);

/* Space-filling-curve order of the last build: new point i = old point order[i]
 * (the convention of fol_clone_permute).  Ties (same grid cell) keep index order. */
const size_t *fol_grid_order(const fol_grid *g);

/* Tell the grid the caller has reordered its points by fol_grid_order, so point i is
 * now the i-th in Morton order (avoids a second build). */
void fol_grid_reindex(fol_grid *g);

/* Side of the grid cells actually used. */
double fol_grid_cell(const fol_grid *g);

/* Full neighbour lists of the built points (current indexing, positions pos as given
 * to the build, or permuted by fol_grid_order after fol_grid_reindex).  rc: per-point
 * cutoff (NULL: every cutoff is h); every rc_i must be <= the h given to the build.
 * O(n) for bounded density; OpenMP parallel (deterministic). */
int fol_grid_neighbours(const fol_grid *g, const double *pos, const double *rc,
                        fol_nlist *nl, fol_error *err);

size_t fol_grid_bytes(const fol_grid *g);

/* Scan candidates 8 at a time with AVX-512 (on = 1, the default where the CPU has it and
 * FOLIA_KERNEL does not ask for portable or avx2) or one by one: the lists are the same.
 * Returns whether the vector scan is on. */
int fol_grid_set_vector_scan(fol_grid *g, int on);

#endif
