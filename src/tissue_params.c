/* folia: the tissue model's parameters: one table of tissue.KEY settings (name, type,
 * default, range, meaning), the defaults and the checks.  Pure C (no PETSc), so a
 * build without the tissue stage still parses and rejects the same input. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "folia/params.h"
#include "folia/tissue.h"

enum key_type { K_INT, K_NUM, K_CHOICE };

typedef struct key {
    const char *name;
    int type;
    size_t off;
    const char *def;
    double min, max;      /* K_INT, K_NUM: inclusive range */
    const char *choices;  /* K_CHOICE: "a|b", value = index */
    const char *doc;
} key;

#define OFF(f) offsetof(fol_tissue_params, f)
static const key keys[] = {
    {"dim", K_INT, OFF(dim), "2", 2, 3, NULL, "2: plane strain in (X1, X3), wrinkles along X1; 3: the periodic cell, every mode"},
    {"degree", K_INT, OFF(degree), "2", 2, 3, NULL, "B-spline degree"},
    {"nx", K_INT, OFF(nx), "24", 4, 1024, NULL, "elements per wavelength along X1"},
    {"nf", K_INT, OFF(nf), "3", 1, 64, NULL, "elements through the film thickness h"},
    {"ns", K_INT, OFF(ns), "24", 2, 1024, NULL, "elements through the substrate, graded from the film's size"},
    {"depth", K_NUM, OFF(depth), "2", 0.25, 100, NULL, "substrate depth in wavelengths (at least 10 h)"},
    {"kh", K_NUM, OFF(kh), "0", 0, 100, NULL, "cell wavenumber k h; 0: the analytical critical kh (0.25 when that is < 0.01, the Biot limit)"},
    {"waves", K_INT, OFF(waves), "1", 1, 64, NULL, "wavelengths across the cell"},
    {"shrink", K_NUM, OFF(shrink), "0", 0, 0.9, NULL, "the reference cell is (1 - shrink) times one wavelength per wave (growth on a pre-shrunk cell)"},
    {"nu", K_NUM, OFF(nu), "0.4999", 0.3, 0.49999, NULL, "Poisson ratio of film and substrate (the analytical model is incompressible)"},
    {"integration", K_CHOICE, OFF(integration), "sri", 0, 0, "sri|full", "sri: bulk term on the reduced Gauss rule (p points); full: p + 1 points (locks)"},
    {"interface", K_CHOICE, OFF(interface_c0), "c0", 0, 0, "c1|c0", "continuity of the basis at the film/substrate interface"},
    {"newton_pc", K_CHOICE, OFF(newton_pc), "lagged", 0, 0, "lagged|fresh", "Newton's linear solve: GMRES preconditioned by the last inertia factor (lagged) or a new LDL^T per iteration (fresh)"},
    {"blas_threads", K_INT, OFF(blas_threads), "1", 1, 256, NULL, "OpenMP threads of the BLAS inside MUMPS and SLEPc (per MPI rank)"},
    {"tol", K_NUM, OFF(tol), "1e-4", 1e-9, 0.1, NULL, "relative width of the final load bracket"},
    {"geometry", K_CHOICE, OFF(geometry), "box", 0, 0, "box|cylinder", "box: the flat cell; cylinder: the cell wrapped onto a cylinder (axis X2), the film outside, the core clamped inside (growth loadings)"},
    {"radius", K_NUM, OFF(radius), "50", 3, 1e6, NULL, "cylinder: radius of the outer surface in h"},
    {"angle", K_NUM, OFF(angle), "0", 0, 6.2832, NULL, "cylinder: opening angle of the periodic sector (radians; 2 pi .. 6.2832: the full ring); 0: `waves` wavelengths along the film's mid-surface"},
    {"g1", K_NUM, OFF(g1), "0", 0, 10, NULL, "given growth F^g = diag(g1, g2, g3) of the growing layers in their local frame (g1 > 1); 0: the path's growth"},
    {"g2", K_NUM, OFF(g2), "1", 0.1, 10, NULL, "given growth along X2 (the cylinder's axis), with g1"},
    {"g3", K_NUM, OFF(g3), "1", 0.1, 10, NULL, "given growth along X3 (e_r), with g1"},
};
#define N_KEYS (sizeof keys / sizeof keys[0])

static int choice_index(const char *choices, const char *v)
{
    size_t n = strlen(v);
    int idx = 0;
    for (const char *c = choices; *c; idx++) {
        const char *bar = strchr(c, '|');
        size_t len = bar ? (size_t)(bar - c) : strlen(c);
        if (len == n && !strncmp(c, v, n))
            return idx;
        if (!bar)
            break;
        c = bar + 1;
    }
    return -1;
}

static int set_key(fol_tissue_params *p, const key *k, const char *v, fol_error *err)
{
    char *end;
    if (k->type == K_CHOICE) {
        int i = choice_index(k->choices, v);
        if (i < 0)
            return fol_error_set(err, FOL_EINPUT, "tissue.%s: '%s' is not one of %s", k->name, v, k->choices);
        *(int *)((char *)p + k->off) = i;
        return FOL_OK;
    }
    double x = strtod(v, &end);
    if (end == v || *end || !isfinite(x))
        return fol_error_set(err, FOL_EINPUT, "tissue.%s: '%s' is not a number", k->name, v);
    if (k->type == K_INT && x != floor(x))
        return fol_error_set(err, FOL_EINPUT, "tissue.%s: '%s' is not an integer", k->name, v);
    if (x < k->min || x > k->max)
        return fol_error_set(err, FOL_EINPUT, "tissue.%s = %s is outside [%g, %g]", k->name, v, k->min, k->max);
    if (k->type == K_INT)
        *(int *)((char *)p + k->off) = (int)x;
    else
        *(double *)((char *)p + k->off) = x;
    return FOL_OK;
}

void fol_tissue_defaults(fol_tissue_params *p)
{
    memset(p, 0, sizeof *p);
    p->mu_ratio = 10.0;
    p->path = FOL_PATH_ETA;
    p->path_value = 1.0;
    p->loading = FOL_TISSUE_COMPRESSION;
    for (size_t i = 0; i < N_KEYS; i++)
        (void)set_key(p, &keys[i], keys[i].def, NULL);
}

int fol_tissue_set(fol_tissue_params *p, const char *name, const char *value, fol_error *err)
{
    for (size_t i = 0; i < N_KEYS; i++)
        if (!strcmp(keys[i].name, name))
            return set_key(p, &keys[i], value, err);
    char list[512] = "";
    for (size_t i = 0; i < N_KEYS; i++) {
        strncat(list, keys[i].name, sizeof list - strlen(list) - 1);
        if (i + 1 < N_KEYS)
            strncat(list, ", ", sizeof list - strlen(list) - 1);
    }
    return fol_error_set(err, FOL_EINPUT, "tissue: unknown key '%s'; keys are %s", name, list);
}

void fol_tissue_write_keys(FILE *f)
{
    for (size_t i = 0; i < N_KEYS; i++) {
        const key *k = &keys[i];
        char range[64];
        if (k->type == K_CHOICE)
            snprintf(range, sizeof range, "%s", k->choices);
        else
            snprintf(range, sizeof range, "[%g, %g]", k->min, k->max);
        fprintf(f, "  tissue.%-13s %-7s %-16s %s\n", k->name, k->def, range, k->doc);
    }
}

int fol_tissue_check(const fol_tissue_params *p, fol_error *err)
{
    if (!(p->mu_ratio >= 1.0 && p->mu_ratio <= 1e4))
        return fol_error_set(err, FOL_EINPUT, "tissue: mu_ratio = %g is outside [1, 1e4] (mu_f / mu_s)", p->mu_ratio);
    if (p->path == FOL_PATH_ETA) {
        if (!(p->path_value > 0.0 && p->path_value <= 1.0))
            return fol_error_set(err, FOL_EINPUT, "tissue: eta = %g is outside (0, 1]", p->path_value);
    } else if (p->path == FOL_PATH_RATIO && p->dim == 3) {
        if (!(p->path_value >= 0.0 && p->path_value <= 1e3))
            return fol_error_set(err, FOL_EINPUT, "tissue: eps_ratio = %g is outside [0, 1e3]", p->path_value);
    } else if (p->path == FOL_PATH_RATIO) {
        if (!(p->path_value >= 0.0 && p->path_value <= 1.0))
            return fol_error_set(err, FOL_EINPUT,
                                 "tissue: eps_ratio = %g is outside [0, 1]: the plane-strain cell follows wrinkles "
                                 "along X1, which need eps_xx >= eps_yy",
                                 p->path_value);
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
