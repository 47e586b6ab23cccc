/* folia: the tissue model's parameters (fol_tissue_params of folia/params.h): defaults,
 * the tissue.KEY settings, their check.  Pure C (no PETSc), so a build without the tissue
 * stage still reads and rejects the same input. */
#ifndef FOLIA_TISSUE_PARAMS_H
#define FOLIA_TISSUE_PARAMS_H

#include <stdio.h>

#include "folia/api.h"
#include "folia/error.h"
#include "folia/params.h"

/* Defaults: mu_ratio 10, path eta = 1, compression, no e3 growth; tissue.KEY defaults
 * as listed by fol_tissue_write_keys (a 1 %-accurate onset). */
FOL_API void fol_tissue_defaults(fol_tissue_params *p);

/* Set tissue.KEY from text ("nx", "16"), through the [tissue] keys of the scene table
 * (src/params/param_table.c: the one list of them); FOL_EINPUT with the key's range on bad
 * input. */
FOL_API int fol_tissue_set(fol_tissue_params *p, const char *key, const char *value, fol_error *err);

/* One line per key: name, default, range, meaning. */
FOL_API void fol_tissue_write_keys(FILE *f);

/* Whole-parameter check (ranges, a path the dimension can follow); FOL_EINPUT. */
FOL_API int fol_tissue_check(const fol_tissue_params *p, fol_error *err);

FOL_API const char *fol_tissue_loading_name(int loading);

#endif
