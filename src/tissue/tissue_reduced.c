/* folia: the reduced tissue model: the onset of the flat bilayer one Fourier mode at a
 * time (include/folia/tissue.h, doc/tissue.md).
 *
 * Every flat onset prestate (compression, film growth, film and substrate growth, with
 * or without growth along X3) is homogeneous in the plane within each layer: F =
 * diag(F11, F22, f3_l) with f3_l from the free top (P33 = 0 in layer l).  The
 * incremental problem is then invariant under in-plane translations and separates into
 * waves u = Re[(c1, c2, i c3)(X3) exp(i (k1 X1 + k2 X2))]: for each reference wave vector
 * (k1, k2) a problem in X3 alone, on the cell's X3 space (tissue_column.h: the same
 * B-splines, the C0 knot at the interface, the same substrate depth, clamped bottom, free
 * top) with the cell's rules (shear on p + 1 Gauss points, bulk on p: SRI).  The phase i
 * of u3 makes its stiffness real and symmetric, because the tangent of a diagonal F is
 * orthotropic (only A_iikk, A_ijij, A_ijji are non-zero), and banded (3 (p + 1) - 1
 * superdiagonals).  It is the limit of the periodic cell as the in-plane mesh is refined.
 *
 * The onset: the least load at which the stiffness of some wave vector is singular, by
 * the stability stage's search (src/stability/stab_search.h: coarse grid, Nelder-Mead,
 * snap and tie rule) on the sign of its determinant: a sign change is an eigenvalue
 * crossing zero (Sylvester), and a banded LU costs a tenth of the smallest eigenvalue.
 * The smallest eigenvalues at the ends of the final bracket say that it is one. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/linalg.h"
#include "folia/stability.h"
#include "folia/tissue.h"
#include "stability/stab_search.h"
#include "tissue/spline.h"
#include "tissue/tissue_column.h"
#include "tissue/tissue_elem.h"
#include "tissue/tissue_reduced.h"

enum { FILM = TISSUE_FILM, SUBSTRATE = TISSUE_SUBSTRATE };
enum { NN = 0, ND = 1, DD = 2 }; /* the X3 integrals of N_a N_b, N_a N_b', N_a' N_b' */

/* the reduced model's root tolerance (relative, in the load): above the rounding noise of
 * a fixed wave's critical load (2.5e-7 at mu_f/mu_s = 1e4), so that the tie rule's 4
 * root_tol can snap to an axis; far below the discretisation error (doc/tissue.md) */
#define REDUCED_ROOT_TOL 1e-6

typedef struct reduced {
    const fol_tissue_params *par;
    fol_spline sz;
    int *layer;
    int p1, n, kd;  /* basis functions per element; unknowns 3 (n_basis - 1); superdiagonals */
    double *M;      /* per element e, rule r (0 shear, 1 bulk), kind: M[((e 2 + r) 3 + kind) p1^2 + a p1 + b] */
} reduced;

static void reduced_free(reduced *r)
{
    fol_spline_free(&r->sz);
    free(r->layer);
    free(r->M);
    memset(r, 0, sizeof *r);
}

/* the X3 integrals of the basis products of element e on the n-point Gauss rule */
static void integrals(const reduced *r, int e, int n, double *M)
{
    double x[8], w[8], N[FOL_SPLINE_MAX_P + 1], dN[FOL_SPLINE_MAX_P + 1];
    const int p1 = r->p1;
    fol_gauss_legendre(n, x, w);
    double z0 = fol_spline_el_lo(&r->sz, e), hz = fol_spline_el_hi(&r->sz, e) - z0;
    memset(M, 0, 3 * (size_t)(p1 * p1) * sizeof *M);
    for (int q = 0; q < n; q++) {
        fol_spline_eval(&r->sz, e, z0 + x[q] * hz, N, dN);
        double wq = w[q] * hz;
        for (int a = 0; a < p1; a++)
            for (int b = 0; b < p1; b++) {
                M[NN * p1 * p1 + a * p1 + b] += wq * N[a] * N[b];
                M[ND * p1 * p1 + a * p1 + b] += wq * N[a] * dN[b];
                M[DD * p1 * p1 + a * p1 + b] += wq * dN[a] * dN[b];
            }
    }
}

/* the cell's X3 space (the wave vector the cell of p would be built for) and its integrals */
static int reduced_build(const fol_tissue_params *p, fol_tissue_result *out, reduced *r, fol_error *err)
{
    memset(r, 0, sizeof *r);
    r->par = p;
    double kh = 1.0, rho = 0.0, L, D;
    int rc = tissue_cell_wave(p, out, &kh, &rho, err);
    if (rc)
        return rc;
    tissue_cell_size(p, p->dim, kh, rho, &L, &D);
    if ((rc = tissue_x3_space(p, L, D, &r->sz, &r->layer, err)))
        return rc;
    r->p1 = p->degree + 1;
    r->n = 3 * (r->sz.n_basis - 1); /* basis 0 is the clamped bottom */
    r->kd = 3 * r->p1 - 1;
    const int nel = r->sz.n_el, pp = r->p1 * r->p1, nb = p->integration == FOL_TISSUE_SRI ? p->degree : r->p1;
    r->M = malloc((size_t)nel * 6 * pp * sizeof *r->M);
    if (!r->M)
        return fol_error_set(err, FOL_ENOMEM, "tissue: out of memory");
    for (int e = 0; e < nel; e++) {
        integrals(r, e, r->p1, r->M + (size_t)(e * 2 + 0) * 3 * pp);
        integrals(r, e, nb, r->M + (size_t)(e * 2 + 1) * 3 * pp);
    }
    return FOL_OK;
}

/* The homogeneous stretch f3 along X3 of a layer with in-plane stretches (F11, F22): the
 * free top's P33 = 0 (Newton, its step halved while det F^e <= 0).  -1 if it fails. */
static int layer_f3(double F11, double F22, const fol_tissue_mat *m, double *f3)
{
    double f = *f3 > 0 ? *f3 : 1.0;
    for (int it = 0; it < 60; it++) {
        double F[9] = {F11, 0, 0, 0, F22, 0, 0, 0, f}, P[9], A[81], W;
        if (fol_tissue_point(3, F, m, FOL_TISSUE_BOTH, &W, P, A))
            return -1;
        double step = -P[8] / A[80];
        if (!isfinite(step))
            return -1;
        if (fabs(step) <= 1e-15 * f) {
            *f3 = f;
            return 0;
        }
        while (f + step <= 0.05 * f)
            step *= 0.5;
        f += step;
    }
    return -1;
}

/* The 3x3 blocks of the stiffness of one layer and part for the wave (k1, k2): with
 * A_iJkL the tangent, Q0_ik = A_iJkL k_J k_L (J, L in-plane), Q1_ik = A_iJk3 k_J,
 * R1_ik = A_i3kL k_L, Q2_ik = A_i3k3 (eqns of the file comment). */
static void blocks(const double A[81], double k1, double k2, double Q[4][9])
{
    const double k[2] = {k1, k2};
#define AT(i, J, kk, L) A[(((i) * 3 + (J)) * 3 + (kk)) * 3 + (L)]
    for (int i = 0; i < 3; i++)
        for (int kk = 0; kk < 3; kk++) {
            double q0 = 0.0, q1 = 0.0, r1 = 0.0;
            for (int J = 0; J < 2; J++) {
                q1 += AT(i, J, kk, 2) * k[J];
                r1 += AT(i, 2, kk, J) * k[J];
                for (int L = 0; L < 2; L++)
                    q0 += AT(i, J, kk, L) * k[J] * k[L];
            }
            Q[0][i * 3 + kk] = q0;
            Q[1][i * 3 + kk] = q1;
            Q[2][i * 3 + kk] = r1;
            Q[3][i * 3 + kk] = AT(i, 2, kk, 2);
        }
#undef AT
}

/* The banded stiffness (upper, column-major, ldab = kd + 1) of the wave (k1, k2) at the
 * load L.  For the wave's real form (u3 shifted by a quarter period)
 * K[(a,i),(b,k)] = int Q0_ik N_a N_b + Q2_ik N_a' N_b' + s_ik (Q1_ik N_a N_b' - R1_ik N_a' N_b),
 * s_ik = +1 for i in-plane and k = 3, -1 for i = 3 and k in-plane, 0 otherwise (where the
 * Q1, R1 terms vanish: orthotropy).  -1 when the prestate has no solution. */
static int stiffness(const reduced *r, const tissue_load *Lp, double k1, double k2, double *ab)
{
    const tissue_load L = *Lp;
    double Q[2][2][4][9]; /* layer, part (shear, bulk), block */
    for (int l = 0; l < 2; l++) {
        /* start: the elastic part volume-preserving (nu = 0.5) */
        const fol_tissue_mat *m = &L.mat[l];
        double f3 = m->g[0] * m->g[1] * m->g[2] / (L.Fbar[0] * L.Fbar[4]);
        if (layer_f3(L.Fbar[0], L.Fbar[4], &L.mat[l], &f3))
            return -1;
        double F[9] = {L.Fbar[0], 0, 0, 0, L.Fbar[4], 0, 0, 0, f3}, W, A[81];
        const int part[2] = {FOL_TISSUE_SHEAR, FOL_TISSUE_BULK};
        for (int s = 0; s < 2; s++) {
            if (fol_tissue_point(3, F, &L.mat[l], part[s], &W, NULL, A))
                return -1;
            blocks(A, k1, k2, Q[l][s]);
        }
    }
    const int p1 = r->p1, pp = p1 * p1, ld = r->kd + 1;
    static const double sgn[9] = {0, 0, 1, 0, 0, 1, -1, -1, 0};
    memset(ab, 0, (size_t)ld * r->n * sizeof *ab);
    for (int e = 0; e < r->sz.n_el; e++) {
        const int l = r->layer[e], f0 = r->sz.first[e];
        for (int s = 0; s < 2; s++) {
            const double *M = r->M + (size_t)(e * 2 + s) * 3 * pp, *q0 = Q[l][s][0], *q1 = Q[l][s][1],
                         *r1 = Q[l][s][2], *q2 = Q[l][s][3];
            for (int a = 0; a < p1; a++)
                for (int b = 0; b < p1; b++) {
                    const int A = f0 + a, B = f0 + b;
                    if (A == 0 || B == 0 || A > B)
                        continue; /* the clamped bottom; the upper band only (B > A holds both (a, b) orders) */
                    const double nn = M[NN * pp + a * p1 + b], dd = M[DD * pp + a * p1 + b];
                    const double nd = M[ND * pp + a * p1 + b], dn = M[ND * pp + b * p1 + a];
                    for (int i = 0; i < 3; i++)
                        for (int k = 0; k < 3; k++) {
                            const int I = 3 * (A - 1) + i, J = 3 * (B - 1) + k;
                            if (I > J)
                                continue; /* A == B: the lower triangle of the diagonal block */
                            const int ik = i * 3 + k;
                            ab[r->kd + I - J + (size_t)J * ld] +=
                                q0[ik] * nn + q2[ik] * dd + sgn[ik] * (q1[ik] * nd - r1[ik] * dn);
                        }
                }
        }
    }
    return 0;
}

/* The load at the search's stretches: the strains (1 - lambda, 1 - eta) of the path, or
 * for a given growth (tissue.g1: not a path of strains, so searched along eta = 1) the
 * path parameter t = 1 - lambda */
static void load_of(const fol_tissue_params *p, double lam, double eta, tissue_load *L)
{
    if (p->g1 > 0)
        tissue_load_at(p, 3, 1.0 - lam, L);
    else
        tissue_load_strains(p, 3, 1.0 - lam, 1.0 - eta, L);
}

/* the search's path: p's, or eta = 1 for a given growth (load_of) */
static int search_path(const fol_tissue_params *p, double *value)
{
    *value = p->g1 > 0 ? 1.0 : p->path_value;
    return p->g1 > 0 ? FOL_PATH_ETA : p->path;
}

/* The search's function (stab_search.h): the diagonally scaled determinant of the
 * stiffness, positive where every wave of that vector is stable. */
static double reduced_det(double lam, double eta, double H, double c, double s, const void *ctx)
{
    const reduced *r = ctx;
    double buf[4096];
    const size_t sz = (size_t)(r->kd + 1) * r->n;
    double *ab = sz <= sizeof buf / sizeof *buf ? buf : malloc(sz * sizeof *ab);
    double v = NAN, logabs = 0.0; /* NaN: no prestate, or no factor (the search reports it) */
    int sign = 0;
    fol_error e;
    tissue_load L;
    load_of(r->par, lam, eta, &L);
    if (ab && !stiffness(r, &L, H * c, H * s, ab) &&
        !fol_sym_band_det_colmajor(r->n, r->kd, ab, r->kd + 1, &sign, &logabs, &e))
        /* |.| <= 1 (Hadamard); kept off zero where exp underflows (that is no root) */
        v = sign == 0 ? 0.0 : sign * fmax(exp(logabs), 1e-300);
    if (ab != buf)
        free(ab);
    return v;
}

/* smallest eigenvalue of the stiffness of the wave (k1, k2) at path parameter t */
static int smallest_eig(const reduced *r, double t, double k1, double k2, double *lam, fol_error *err)
{
    tissue_load L;
    tissue_load_at(r->par, 3, t, &L);
    const size_t sz = (size_t)(r->kd + 1) * r->n;
    double *ab = malloc(sz * sizeof *ab);
    if (!ab)
        return fol_error_set(err, FOL_ENOMEM, "tissue: out of memory");
    int rc = stiffness(r, &L, k1, k2, ab)
                 ? fol_error_set(err, FOL_ENUMERIC, "tissue: reduced model: no homogeneous prestate at t = %g", t)
                 : fol_sym_band_eigmin_colmajor(r->n, r->kd, ab, r->kd + 1, lam, err);
    free(ab);
    return rc;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* the points the flat reduced model answers: the flat box (the cylinder: tissue_reduced_ring.c) */
static int reduced_check(const fol_tissue_params *p, fol_error *err)
{
    int rc = fol_tissue_check(p, err);
    if (rc)
        return rc;
    if (p->geometry != FOL_TISSUE_BOX)
        return fol_error_set(err, FOL_EINPUT, "tissue: the reduced model of the flat box does not take the cylinder");
    return FOL_OK;
}

static void stab_setup(const fol_tissue_params *p, fol_stab_params *sp)
{
    fol_stab_defaults(sp);
    sp->mu_ratio = p->mu_ratio;
    sp->root_tol = REDUCED_ROOT_TOL;
}

/* The column built into *r (out: the result it fills as the cell's build would) and the
 * stability stage's search on it: minimised over the wave vector (wave NULL) or at the
 * wave (k1, k2) = wave[0], wave[1].  On success *r is the caller's to free. */
static int reduced_search(const fol_tissue_params *p, fol_tissue_result *out, reduced *r, const double *wave,
                          fol_onset *o, fol_error *err)
{
    int rc = reduced_build(p, out, r, err);
    if (rc) {
        reduced_free(r);
        return rc;
    }
    fol_stab_params sp;
    stab_setup(p, &sp);
    const stab_model model = {reduced_det, r};
    double value;
    const int path = search_path(p, &value);
    rc = wave ? stab_critical_model(&sp, &model, path, value, wave[0], wave[1], o, err)
              : stab_onset_model(&sp, &model, path, value, 1, o, err);
    if (rc) {
        reduced_free(r);
        return fol_error_prefix(err, "tissue: reduced model: ");
    }
    return FOL_OK;
}

int fol_tissue_reduced_onset(const fol_tissue_params *p, fol_tissue_result *out, fol_error *err)
{
    double t0 = now();
    int rc = fol_tissue_check(p, err);
    if (!rc && p->geometry == FOL_TISSUE_CYLINDER)
        return tissue_reduced_ring_onset(p, out, err);
    if ((rc = rc ? rc : reduced_check(p, err)))
        return rc;
    memset(out, 0, sizeof *out);
    reduced r;
    fol_onset o;
    if ((rc = reduced_search(p, out, &r, NULL, &o, err)))
        return rc;
    /* the path parameter t = eps_xx; the bracket of tissue.tol around it, its ends'
     * smallest eigenvalues (stable, then unstable: an eigenvalue crossed) */
    const double t = o.eps_xx, k1 = o.kh, k2 = o.rho_h;
    out->t_lo = t * (1.0 - p->tol);
    out->t_hi = t * (1.0 + p->tol);
    if ((rc = smallest_eig(&r, out->t_lo, k1, k2, &out->eig_lo, err)) ||
        (rc = smallest_eig(&r, out->t_hi, k1, k2, &out->eig_hi, err))) {
        reduced_free(&r);
        return rc;
    }
    tissue_load L;
    load_of(p, o.lambda, o.eta, &L);
    const fol_tissue_mat *film = &L.mat[FILM];
    out->eps_xx = o.eps_xx;
    out->eps_yy = L.eps_yy;
    memcpy(out->g, L.g, sizeof out->g);
    /* wave numbers in the film's stress-free configuration (as the cell reports them) */
    out->kh = k1 * film->g[2] / film->g[0];
    out->rho_h = k2 * film->g[2] / film->g[1];
    out->mode = o.mode;
    out->tie = o.tie;
    out->mode_fraction = 1.0;
    out->el_z = r.sz.n_el;
    out->dofs = r.n;
    out->evals = o.evals;
    out->ranks = 1;
    out->model = FOL_TISSUE_MODEL_REDUCED;
    reduced_free(&r);
    out->seconds = now() - t0;
    return FOL_OK;
}

const char *fol_tissue_model_name(int model)
{
    switch (model) {
    case FOL_TISSUE_MODEL_AUTO: return "auto";
    case FOL_TISSUE_MODEL_REDUCED: return "reduced";
    case FOL_TISSUE_MODEL_CELL: return "cell";
    default: return "unknown";
    }
}

int fol_tissue_model_for(const fol_tissue_params *p, int post, fol_error *err)
{
    if (p->model == FOL_TISSUE_MODEL_CELL || (p->model == FOL_TISSUE_MODEL_AUTO && post))
        return FOL_TISSUE_MODEL_CELL;
    if (post)
        return -fol_error_set(err, FOL_EINPUT,
                              "tissue.model = reduced: post-buckling needs the cell (tissue.model = cell or auto)");
    return FOL_TISSUE_MODEL_REDUCED;
}

int fol_tissue_onset_auto(const fol_tissue_params *p, fol_tissue_result *out, fol_error *err)
{
    int m = fol_tissue_model_for(p, 0, err);
    if (m < 0)
        return -m;
    return m == FOL_TISSUE_MODEL_REDUCED ? fol_tissue_reduced_onset(p, out, err) : fol_tissue_onset(p, out, err);
}

int fol_tissue_reduced_critical(const fol_tissue_params *p, double k1, double k2, double *eps_xx, double *eps_yy,
                                fol_error *err)
{
    int rc = reduced_check(p, err);
    if (rc)
        return rc;
    fol_tissue_result scratch;
    memset(&scratch, 0, sizeof scratch);
    reduced r;
    fol_onset o;
    const double wave[2] = {k1, k2};
    if ((rc = reduced_search(p, &scratch, &r, wave, &o, err)))
        return rc;
    reduced_free(&r);
    tissue_load L;
    load_of(p, o.lambda, o.eta, &L);
    *eps_xx = o.eps_xx;
    *eps_yy = L.eps_yy;
    return FOL_OK;
}
