/* The candidate list holding every other cell for each cell (the independent reference
 * the relaxation suites evaluate forces on), header-only. */
#ifndef FOLIA_TEST_ALL_PAIRS_H
#define FOLIA_TEST_ALL_PAIRS_H

#include <criterion/criterion.h>
#include <stdlib.h>

#include "cells/grid.h"

static inline void all_pairs_list(fol_nlist *nl, size_t n)
{
    nl->n = n;
    nl->start = malloc((n + 1) * sizeof *nl->start);
    nl->idx = malloc((n * n + 1) * sizeof *nl->idx);
    cr_assert(nl->start && nl->idx);
    size_t q = 0;
    for (size_t j = 0; j < n; j++) {
        nl->start[j] = (int64_t)q;
        for (size_t k = 0; k < n; k++)
            if (k != j)
                nl->idx[q++] = (int32_t)k;
    }
    nl->start[n] = (int64_t)q;
}

static inline void all_pairs_free(fol_nlist *nl)
{
    free(nl->start);
    free(nl->idx);
}

#endif
