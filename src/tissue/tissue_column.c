/* folia: the tissue cell's wave vector, size, through-thickness space and load state,
 * shared by the cell (src/tissue/tissue_mesh.c) and the reduced model
 * (src/tissue/tissue_reduced.c); see tissue_column.h.  Pure C (no PETSc). */
#include "tissue/tissue_column.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "folia/stability.h"

enum { FILM = TISSUE_FILM, SUBSTRATE = TISSUE_SUBSTRATE };

int tissue_cell_wave(const fol_tissue_params *p, fol_tissue_result *out, double *kh, double *rho, fol_error *err)
{
    fol_stab_params sp;
    fol_onset o;
    fol_stab_defaults(&sp);
    sp.mu_ratio = p->mu_ratio;
    int rc = fol_stability_onset(&sp, p->path, p->path_value, 1, &o, err);
    if (rc)
        return fol_error_prefix(err, "tissue: the analytical onset (the load steps' guess): ");
    out->eps_analytic = o.eps_xx;
    out->kh_analytic = o.kh;
    out->rho_analytic = o.rho_h;
    out->mode_analytic = o.mode;
    out->tie_analytic = o.tie;
    *rho = p->dim == 3 ? o.rho_h : 0.0;
    /* Biot limit (mu_f/mu_s -> 1): every kh is critical; a long wave is resolved best by
     * the film's elements (measured at nx = 24, nf = 3: kh = 1 +3.7 %, 0.5 +0.28 %, 0.25 +0.02 %) */
    /* 2-D follows waves along X1: the analytical |k| (at the equi-biaxial tie every
     * direction of the same |k| is critical, so the X1 wave is one of them) */
    double k_abs = p->dim == 2 ? hypot(o.kh, o.rho_h) : o.kh;
    *kh = p->kh > 0 ? p->kh : (k_abs >= 0.01 ? k_abs : 0.25);
    if (p->dim == 2 || *rho < 0.01 || p->kh > 0)
        *rho = 0.0; /* (3-D: a zero component makes the cell square) */
    if (p->dim == 3 && p->kh == 0 && o.kh < 0.01 && *rho > 0)
        *kh = 0.0; /* uniaxial along X2: a square cell of its wavelength */
    return FOL_OK;
}

void tissue_cell_size(const fol_tissue_params *p, int d, double kx, double ky, double *L, double *D)
{
    if (!(kx > 0))
        kx = ky;
    if (!(ky > 0))
        ky = kx;
    *L = 2.0 * M_PI / fmax(kx, ky); /* the shorter wavelength sets the mesh size */
    *D = fmax(p->depth * 2.0 * M_PI / (d == 3 ? fmin(kx, ky) : kx), 10.0); /* the longest wave's */
}

int tissue_mirror_params(const fol_tissue_params *p, fol_tissue_params *q)
{
    *q = *p;
    if (!(p->dim == 2 && p->path == FOL_PATH_RATIO && p->path_value > 1.0))
        return 0;
    q->path_value = 1.0 / p->path_value;
    return 1;
}

static void swap2(double *a, double *b)
{
    double t = *a;
    *a = *b;
    *b = t;
}

static int mirror_mode(int m)
{
    return m == FOL_MODE_UNIAXIAL_X1 ? FOL_MODE_UNIAXIAL_X2 : m == FOL_MODE_UNIAXIAL_X2 ? FOL_MODE_UNIAXIAL_X1 : m;
}

void tissue_result_mirror(fol_tissue_result *r)
{
    /* the analytical eps_xx along the point's path: the cell's eps_yy there (the path's
     * ratio is the onset's) */
    if (r->eps_xx > 0)
        r->eps_analytic *= r->eps_yy / r->eps_xx;
    swap2(&r->eps_xx, &r->eps_yy);
    swap2(&r->g[0], &r->g[1]);
    swap2(&r->kh, &r->rho_h);
    swap2(&r->kh_analytic, &r->rho_analytic);
    int m = r->wave_m;
    r->wave_m = r->wave_m2;
    r->wave_m2 = m;
    r->mode = mirror_mode(r->mode);
    r->mode_analytic = mirror_mode(r->mode_analytic);
    r->mirrored = !r->mirrored;
}

void tissue_plane_strain_unresolved(const fol_tissue_params *p, fol_tissue_result *r)
{
    r->unresolved = p->dim == 2 && (r->mode_analytic != FOL_MODE_UNIAXIAL_X1 || r->tie_analytic);
    if (r->unresolved)
        r->mode = -1;
}

/* grading ratio r with a0 (r^n - 1)/(r - 1) = D (r = 1 when n a0 >= D: uniform) */
static double grading(double a0, int n, double D)
{
    if (n * a0 >= D)
        return 1.0;
    double lo = 1.0, hi = 10.0;
    for (int it = 0; it < 200; it++) {
        double r = 0.5 * (lo + hi), s = a0 * (pow(r, n) - 1.0) / (r - 1.0);
        if (s < D)
            lo = r;
        else
            hi = r;
    }
    return 0.5 * (lo + hi);
}

int tissue_x3_space(const fol_tissue_params *p, double L, double D, fol_spline *sz, int **layer, fol_error *err)
{
    int nz = p->ns + p->nf + 1;
    double *z = malloc((size_t)nz * sizeof *z);
    int *mult = malloc((size_t)nz * sizeof *mult);
    if (!z || !mult) {
        free(z);
        free(mult);
        return fol_error_set(err, FOL_ENOMEM, "tissue: out of memory");
    }
    double a0 = fmin(1.0 / p->nf, L / p->nx), r = grading(a0, p->ns, D);
    if (r == 1.0)
        a0 = D / p->ns;
    z[p->ns] = 0.0;
    for (int k = 0; k < p->ns; k++)
        z[p->ns - k - 1] = z[p->ns - k] - a0 * pow(r, k);
    z[0] = -D; /* exact, whatever the rounding of the sum */
    for (int k = 1; k <= p->nf; k++)
        z[p->ns + k] = (double)k / p->nf;
    for (int i = 0; i < nz; i++)
        mult[i] = 1;
    mult[p->ns] = p->interface_c0 ? p->degree : 1;
    int rc = fol_spline_open(sz, p->degree, z, mult, nz, err);
    free(z);
    free(mult);
    if (rc)
        return rc;
    *layer = malloc((size_t)sz->n_el * sizeof **layer);
    if (!*layer)
        return fol_error_set(err, FOL_ENOMEM, "tissue: out of memory");
    for (int e = 0; e < sz->n_el; e++)
        (*layer)[e] = fol_spline_el_lo(sz, e) >= -1e-12 ? FILM : SUBSTRATE;
    return FOL_OK;
}

/* growth (g1, g2, g3) of the growing layers, or the compression's Fbar: the load state */
static void load_set(const fol_tissue_params *p, int d, double eps_xx, double eps_yy, double g1, double g2,
                     double g3, tissue_load *L)
{
    memset(L->Fbar, 0, sizeof L->Fbar);
    for (int i = 0; i < d; i++)
        L->Fbar[i * d + i] = 1.0;
    double f_out = 1.0;
    if (p->loading == FOL_TISSUE_COMPRESSION) {
        L->Fbar[0] = 1.0 - eps_xx;
        if (d == 3)
            L->Fbar[4] = 1.0 - eps_yy;
        else
            f_out = 1.0 - eps_yy;
    }
    L->eps_yy = eps_yy;
    L->g[0] = g1;
    L->g[1] = g2;
    L->g[2] = g3;
    for (int l = 0; l < 2; l++) {
        int grows = (l == FILM && p->loading != FOL_TISSUE_COMPRESSION) || p->loading == FOL_TISSUE_BILAYER_GROWTH;
        fol_tissue_mat *m = &L->mat[l];
        m->mu = l == FILM ? p->mu_ratio : 1.0; /* mu_s = 1 sets the unit of stress */
        m->lam = 2.0 * m->mu * p->nu / (1.0 - 2.0 * p->nu);
        m->g[0] = grows ? g1 : 1.0;
        m->g[1] = grows ? (d == 3 ? g2 : g3) : 1.0;
        m->g[2] = grows ? g3 : 1.0;
        m->g_out = grows ? g2 : 1.0; /* 2-D: X2 is out of plane */
        m->f_out = f_out;
    }
}

void tissue_load_strains(const fol_tissue_params *p, int d, double eps_xx, double eps_yy, tissue_load *L)
{
    double g1 = 1.0, g2 = 1.0, g3 = 1.0;
    if (p->loading != FOL_TISSUE_COMPRESSION) {
        g1 = 1.0 / (1.0 - eps_xx);
        g2 = 1.0 / (1.0 - eps_yy);
        g3 = p->e3_growth ? sqrt(g1 * g2) : 1.0;
    }
    load_set(p, d, eps_xx, eps_yy, g1, g2, g3, L);
}

/* load parameter t: eps_xx = t (compression) or the growth 1/(1 - t) */
void tissue_load_at(const fol_tissue_params *p, int d, double t, tissue_load *L)
{
    double eps_yy = p->path == FOL_PATH_ETA ? 1.0 - p->path_value : p->path_value * t;
    if (p->loading != FOL_TISSUE_COMPRESSION && p->g1 > 0) { /* the given F^g on the log-linear path through it */
        const double g1 = 1.0 / (1.0 - t), s = log(g1) / log(p->g1), g2 = pow(p->g2, s);
        load_set(p, d, t, 1.0 - 1.0 / g2, g1, g2, pow(p->g3, s), L);
        return;
    }
    tissue_load_strains(p, d, t, eps_yy, L);
}
