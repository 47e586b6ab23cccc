/* folia: the checks of the tissue model's parameters and the tissue stage's onset points
 * (params/tissue_points.h).  Pure C (no PETSc), so a build without the tissue stage still
 * rejects the same input.  The tissue.KEY settings (name, type, default, range, meaning)
 * are rows of the parameter table in src/params/param_table.c, which also implements
 * fol_tissue_defaults, fol_tissue_set and fol_tissue_write_keys. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "folia/params.h"
#include "folia/tissue_params.h"

#include "params/tissue_points.h"

int fol_tissue_check(const fol_tissue_params *p, fol_error *err)
{
    if (!(p->mu_ratio >= 1.0 && p->mu_ratio <= 1e4))
        return fol_error_set(err, FOL_EINPUT, "tissue: mu_ratio = %g is outside [1, 1e4] (mu_f / mu_s)", p->mu_ratio);
    if (p->path == FOL_PATH_ETA) {
        if (!(p->path_value > 0.0 && p->path_value <= 1.0))
            return fol_error_set(err, FOL_EINPUT, "tissue: eta = %g is outside (0, 1]", p->path_value);
    } else if (p->path == FOL_PATH_RATIO) {
        /* (plane strain with eps_yy > eps_xx runs the mirror image: src/tissue/tissue_onset.c) */
        if (!(p->path_value >= 0.0 && p->path_value <= 1e3))
            return fol_error_set(err, FOL_EINPUT, "tissue: eps_ratio = %g is outside [0, 1e3]", p->path_value);
    } else {
        return fol_error_set(err, FOL_EINPUT, "tissue: path must be eta or ratio");
    }
    if (p->loading < FOL_TISSUE_COMPRESSION || p->loading > FOL_TISSUE_BILAYER_GROWTH)
        return fol_error_set(err, FOL_EINPUT, "tissue: unknown loading %d", p->loading);
    if (p->e3_growth && p->loading == FOL_TISSUE_COMPRESSION)
        return fol_error_set(err, FOL_EINPUT, "tissue: --e3-growth needs a growth loading (film-growth or bilayer-growth)");
    if (p->shrink > 0 && p->loading == FOL_TISSUE_COMPRESSION)
        return fol_error_set(err, FOL_EINPUT, "tissue.shrink needs a growth loading (a compressed cell is not pre-shrunk)");
    if (p->dim == 3 && p->degree > 2)
        return fol_error_set(err, FOL_EINPUT, "tissue: the 3-D cell takes degree 2 (tissue.degree = %d)", p->degree);
    if (p->geometry == FOL_TISSUE_CYLINDER && p->loading == FOL_TISSUE_COMPRESSION)
        return fol_error_set(err, FOL_EINPUT, "tissue.geometry = cylinder takes a growth loading (film-growth or "
                                              "bilayer-growth), not compression");
    if (p->g1 != 0 && !(p->g1 > 1.0 && p->loading != FOL_TISSUE_COMPRESSION && !p->e3_growth))
        return fol_error_set(err, FOL_EINPUT, "tissue.g1 = %g: a given growth takes g1 > 1 (the load follows g1) and a "
                                              "growth loading without --e3-growth (g3 is given)", p->g1);
    if (p->nx * p->waves < p->degree + 1)
        return fol_error_set(err, FOL_EINPUT, "tissue: %d elements across the cell; degree %d needs at least %d",
                             p->nx * p->waves, p->degree, p->degree + 1);
    return FOL_OK;
}

const char *fol_tissue_loading_name(int loading)
{
    switch (loading) {
    case FOL_TISSUE_COMPRESSION: return "compression";
    case FOL_TISSUE_FILM_GROWTH: return "film-growth";
    case FOL_TISSUE_BILAYER_GROWTH: return "bilayer-growth";
    default: return "unknown";
    }
}

/* Fig 8's cases (doc/tissue.md): 0 compression, 1-2 film growth with and without e3
 * growth, 3-4 film and substrate growth with and without */
static const int CASE_LOADING[5] = {FOL_TISSUE_COMPRESSION, FOL_TISSUE_FILM_GROWTH, FOL_TISSUE_FILM_GROWTH,
                                    FOL_TISSUE_BILAYER_GROWTH, FOL_TISSUE_BILAYER_GROWTH};
static const int CASE_E3[5] = {0, 1, 0, 1, 0};

int fol_tissue_points(const fol_tissue_stage_params *tp, fol_tissue_stage_point *pts, int max)
{
    const int ratio = tp->cell.path == FOL_PATH_RATIO;
    const double *v = ratio ? tp->eps_ratios : tp->etas;
    const int nv = ratio ? tp->n_eps_ratios : tp->n_etas, nl = tp->n_cases ? tp->n_cases : 1;
    if (nl * nv > max)
        return -1;
    int n = 0;
    for (int l = 0; l < nl; l++)
        for (int k = 0; k < nv; k++, n++) {
            fol_tissue_stage_point *q = &pts[n];
            q->par = tp->cell;
            q->par.path_value = v[k];
            q->case_id = tp->n_cases ? (int)tp->cases[l] : -1;
            q->kappa_index = -1;
            if (tp->n_cases) {
                q->par.loading = CASE_LOADING[q->case_id];
                q->par.e3_growth = CASE_E3[q->case_id];
            }
        }
    return n;
}
