/* Internal: the result schema (doc/results.md): provenance, the scene, the cells, fit,
 * stability and planes groups of a result file, and what `folia info` reads back. */
#ifndef FOLIA_SRC_RESULTS_H
#define FOLIA_SRC_RESULTS_H

#include <stddef.h>

#include "folia/io.h"
#include "folia/vmf.h"
#include "folia/stability.h"

#include "run/run_state.h"

/* Root attributes (version, scene, seed, threads, date, command line) and /scene; kind is
 * "result" or "checkpoint". */
int fol_results_write_provenance(const run_ctx *x, fol_h5 *h, const char *kind, fol_error *err);
/* /cells: per kappa the series (if [output] series), clone quality, per-clone summary,
 * and the frames. */
int fol_results_write_cells(fol_h5 *h, const run_ctx *x, fol_error *err);
/* /fit: per kappa the ensemble statistics of F. */
int fol_results_write_fit(fol_h5 *h, const run_ctx *x, fol_error *err);
/* Group g with one array per onset field (eps_xx ... rho_h, mode, tie) over n onsets. */
int fol_results_write_onsets(fol_h5 *h, const char *g, const fol_onset *on, size_t n, fol_error *err);
/* /planes and its definitions; then /planes/kappa_K per kappa. */
int fol_results_write_planes_group(fol_h5 *h, fol_error *err);
int fol_results_write_planes_kappa(fol_h5 *h, int ki, double kappa, const fol_plane_stats *st,
                                   fol_error *err);

#endif
