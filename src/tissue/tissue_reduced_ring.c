/* folia: the reduced model of the curved domain's cross-section (Fig 9d, tissue.geometry
 * = cylinder, tissue.dim = 2): the ring's onset one arc wave number at a time
 * (include/folia/tissue.h, doc/tissue.md).
 *
 * The prestate is axisymmetric: the periodic sector (or the full ring) under growth that
 * is uniform in each layer's (e_theta, e_r) frame has a rotation-invariant equilibrium,
 * u = u_r(r) e_r (u_theta = 0), so in the local frame F = diag(1 + u_r / r, 1 + u_r')
 * (src/tissue/tissue_curved.h) varies with r only.  It is a one-dimensional nonlinear
 * problem on the cell's radial B-splines (the X3 space of tissue_column.h, r = R - 1 + z,
 * the core clamped), solved by Newton's method with the cell's rules (SRI).  The tangent
 * of a diagonal F is orthotropic, so the increment separates into arc waves u_r = c_r(r)
 * cos(n theta), u_theta = c_theta(r) sin(n theta) (n = 2 pi j / Phi on a sector of
 * angle Phi), whose strains (F_tt, F_rr) ~ cos and (F_tr, F_rt) ~ sin do not mix: per j
 * a real symmetric banded problem in r,
 *   u_r: dF_tt = N/r, dF_rr = N', dF_rt = -n N/r;  u_theta: dF_tt = n N/r, dF_tr = N', dF_rt = -N/r,
 * the curved element's strains (tissue_curved.c) with d/dtheta -> n.  Its onset: the
 * first load at which that stiffness is singular (the stability stage's root search,
 * stab_critical_model, on its scaled determinant), minimised over j from the cell's wave
 * count downhill to either side. */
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

enum { FILM = TISSUE_FILM };
#define RING_MAX_J 100000 /* arc wave indices: j waves across the sector */
#define RING_QP 8       /* quadrature points per element at most (p + 1 <= 4) */

typedef struct ring {
    const fol_tissue_params *par;
    fol_spline sz;
    int *layer;
    int d;              /* 2: the cross-section; 3: the segment (axial waves too) */
    double R, Phi;      /* outer radius; the sector's angle (2 pi: the ring) */
    double kh;          /* the cell's wave (tissue_cell_wave) */
    int p1, nb, nrule[2];
    double *z, *w;      /* per element, rule, point: z and weight r dz (per radian) */
    double *N, *dN;     /* ... and the p + 1 basis functions' values and derivatives */
    /* the prestate: u_r's coefficients (basis 1 .. nb - 1) at load t_pre */
    double *ur, t_pre;
    int have_pre;
} ring;

static size_t at(const ring *g, int e, int r, int q)
{
    (void)g;
    return ((size_t)e * 2 + r) * RING_QP + q;
}

static void ring_free(ring *g)
{
    fol_spline_free(&g->sz);
    free(g->layer);
    free(g->z);
    free(g->w);
    free(g->N);
    free(g->dN);
    free(g->ur);
    memset(g, 0, sizeof *g);
}

/* the cell's radial space and sector (tissue_mesh.c builds the same), the rules' points */
static int ring_build(const fol_tissue_params *p, fol_tissue_result *out, ring *g, fol_error *err)
{
    memset(g, 0, sizeof *g);
    g->par = p;
    double kh = 1.0, rho = 0.0, L, D;
    int rc = tissue_cell_wave(p, out, &kh, &rho, err);
    if (rc)
        return rc;
    tissue_cell_size(p, 2, kh, rho, &L, &D);
    D = fmin(D, 0.9 * (p->radius - 1.0));
    if ((rc = tissue_x3_space(p, L, D, &g->sz, &g->layer, err)))
        return rc;
    g->R = p->radius;
    g->kh = kh;
    g->d = p->dim;
    const double Rm = p->radius - 0.5;
    g->Phi = p->angle > 0 ? fmin(p->angle, 2.0 * M_PI) : p->waves * (2.0 * M_PI / kh) * (1.0 - p->shrink) / Rm;
    g->p1 = p->degree + 1;
    g->nb = g->sz.n_basis;
    g->nrule[0] = g->p1;
    g->nrule[1] = p->integration == FOL_TISSUE_SRI ? p->degree : g->p1;
    const size_t nq = (size_t)g->sz.n_el * 2 * RING_QP;
    g->z = calloc(nq, sizeof *g->z);
    g->w = calloc(nq, sizeof *g->w);
    g->N = calloc(nq * g->p1, sizeof *g->N);
    g->dN = calloc(nq * g->p1, sizeof *g->dN);
    g->ur = calloc((size_t)g->nb, sizeof *g->ur);
    if (!g->z || !g->w || !g->N || !g->dN || !g->ur)
        return fol_error_set(err, FOL_ENOMEM, "tissue: out of memory");
    for (int e = 0; e < g->sz.n_el; e++)
        for (int r = 0; r < 2; r++) {
            double x[8], wq[8];
            fol_gauss_legendre(g->nrule[r], x, wq);
            const double z0 = fol_spline_el_lo(&g->sz, e), hz = fol_spline_el_hi(&g->sz, e) - z0;
            for (int q = 0; q < g->nrule[r]; q++) {
                const size_t k = at(g, e, r, q);
                g->z[k] = z0 + x[q] * hz;
                g->w[k] = wq[q] * hz * (g->R - 1.0 + g->z[k]); /* r dz */
                fol_spline_eval(&g->sz, e, g->z[k], g->N + k * g->p1, g->dN + k * g->p1);
            }
        }
    return FOL_OK;
}

/* the prestate's local F = diag(F_tt, F_rr) at point k of element e */
static void pre_F(const ring *g, const double *ur, int e, size_t k, double F[4])
{
    const double r = g->R - 1.0 + g->z[k];
    double u = 0.0, du = 0.0;
    for (int a = 0; a < g->p1; a++) {
        const int A = g->sz.first[e] + a;
        u += ur[A] * g->N[k * g->p1 + a];
        du += ur[A] * g->dN[k * g->p1 + a];
    }
    F[0] = 1.0 + u / r;
    F[1] = F[2] = 0.0;
    F[3] = 1.0 + du;
}

/* Newton on the axisymmetric prestate at load state L from ur (in place; basis 0 clamped):
 * residual int (P_tt N/r + P_rr N') r dz; 0, or -1 when it does not converge */
static int prestate_newton(const ring *g, const tissue_load *L, double *ur)
{
    const int n = g->nb - 1;
    double *K = malloc((size_t)n * n * sizeof *K), *f = malloc((size_t)n * sizeof *f);
    int rc = -1;
    for (int it = 0; K && f && it < 30; it++) {
        memset(K, 0, (size_t)n * n * sizeof *K);
        memset(f, 0, (size_t)n * sizeof *f);
        double fbig = 0.0, scale = 0.0;
        int bad = 0;
        for (int e = 0; e < g->sz.n_el && !bad; e++)
            for (int r = 0; r < 2 && !bad; r++)
                for (int q = 0; q < g->nrule[r] && !bad; q++) {
                    const size_t k = at(g, e, r, q);
                    const double rr = g->R - 1.0 + g->z[k], *N = g->N + k * g->p1, *dN = g->dN + k * g->p1;
                    double F[4], P[4], A[16], W;
                    pre_F(g, ur, e, k, F);
                    if (fol_tissue_point(2, F, &L->mat[g->layer[e]], r == 0 ? FOL_TISSUE_SHEAR : FOL_TISSUE_BULK, &W, P,
                                         A)) {
                        bad = 1;
                        break;
                    }
                    for (int a = 0; a < g->p1; a++) {
                        const int I = g->sz.first[e] + a - 1;
                        if (I < 0)
                            continue;
                        const double ba[2] = {N[a] / rr, dN[a]}; /* dF_tt, dF_rr */
                        f[I] += g->w[k] * (P[0] * ba[0] + P[3] * ba[1]);
                        scale += g->w[k] * (fabs(P[0] * ba[0]) + fabs(P[3] * ba[1]));
                        for (int b = 0; b < g->p1; b++) {
                            const int J = g->sz.first[e] + b - 1;
                            if (J < 0)
                                continue;
                            const double bb[2] = {N[b] / rr, dN[b]};
                            /* A[(iJ)*4 + kL]: tt = 0, rr = 3 */
                            K[(size_t)I * n + J] += g->w[k] * (ba[0] * (A[0] * bb[0] + A[3] * bb[1]) +
                                                               ba[1] * (A[12] * bb[0] + A[15] * bb[1]));
                        }
                    }
                }
        if (bad)
            break;
        for (int i = 0; i < n; i++)
            fbig = fmax(fbig, fabs(f[i]));
        if (fbig <= 1e-12 * fmax(scale, 1e-300)) {
            rc = 0;
            break;
        }
        fol_error e;
        if (fol_solve(n, 1, K, n, f, 1, NULL, &e))
            break;
        double dmax = 0.0, umax = 0.0;
        for (int i = 0; i < n; i++) {
            ur[i + 1] -= f[i];
            dmax = fmax(dmax, fabs(f[i]));
            umax = fmax(umax, fabs(ur[i + 1]));
        }
        /* the residual's floor is rounding in lam ln J (lam = 5e3 mu at nu = 0.4999): a
         * step below 1e-12 (of u, or of h where u is smaller) is convergence too */
        if (dmax <= 1e-12 * (umax + 1.0)) {
            rc = 0;
            break;
        }
    }
    free(K);
    free(f);
    return rc;
}

/* the prestate at path parameter t into g->ur: from the last one (the search walks in
 * small steps), else from u = 0 in load steps */
static int prestate(ring *g, double t, tissue_load *L)
{
    tissue_load_at(g->par, 2, t, L);
    double *u = malloc((size_t)g->nb * sizeof *u);
    if (!u)
        return -1;
    memcpy(u, g->ur, (size_t)g->nb * sizeof *u);
    if (g->have_pre && !prestate_newton(g, L, u)) {
        memcpy(g->ur, u, (size_t)g->nb * sizeof *u);
        g->t_pre = t;
        free(u);
        return 0;
    }
    memset(u, 0, (size_t)g->nb * sizeof *u);
    int rc = 0;
    for (int s = 1; s <= 8 && !rc; s++) {
        tissue_load_at(g->par, 2, t * s / 8.0, L);
        rc = prestate_newton(g, L, u);
    }
    if (!rc) {
        memcpy(g->ur, u, (size_t)g->nb * sizeof *u);
        g->t_pre = t;
        g->have_pre = 1;
    }
    free(u);
    return rc;
}

/* The strain amplitudes of basis function a (value N, derivative dN, at radius r) for the
 * wave (n, k): B[c][iJ] per component c of the local frame (d = 2: theta, r; d = 3:
 * theta, axis, r), F's iJ row-major in it.  With u_theta and u_axis a quarter period out
 * of phase with u_r, each group of F's components that the orthotropic tangent couples
 * ((tt, yy, rr), (ty, yt), (tr, rt), (yr, ry)) has one phase, so the amplitudes are real:
 *   u_t: tt n N/r, ty k N, tr -N', rt N/r;  u_y: yt n N/r, yy k N, yr -N';
 *   u_r: tt N/r, rt n N/r, ry k N, rr N'
 * (the curved element's strains, tissue_curved.c, with d/dtheta -> n, d/dy -> k). */
static void amplitudes(int d, double N, double dN, double r, double nw, double kax, double B[3][9])
{
    memset(B, 0, 3 * 9 * sizeof B[0][0]);
    const double Nr = N / r;
    const int t = 0, y = 1, R = d - 1; /* (y only in 3-D) */
#define IJ(i, J) ((i) * d + (J))
    B[0][IJ(t, t)] = nw * Nr;
    B[0][IJ(t, R)] = -dN;
    B[0][IJ(R, t)] = Nr;
    B[d - 1][IJ(t, t)] = Nr;
    B[d - 1][IJ(R, t)] = nw * Nr;
    B[d - 1][IJ(R, R)] = dN;
    if (d == 3) {
        B[0][IJ(t, y)] = kax * N;
        B[1][IJ(y, t)] = nw * Nr;
        B[1][IJ(y, y)] = kax * N;
        B[1][IJ(y, R)] = -dN;
        B[2][IJ(R, y)] = kax * N;
    }
#undef IJ
}

/* the banded stiffness (upper, column-major) of the wave (arc n, axis k) at the prestate
 * in g; unknowns (a, c) -> d (a - 1) + c (2-D k = 0).  L2: the cross-section's load (the
 * prestate's), L: the element's (d-D) */
static int ring_stiffness(const ring *g, const tissue_load *L, double nw, double kax, double *ab, int kd)
{
    const int d = g->d, dd = d * d, n = d * (g->nb - 1), ld = kd + 1;
    memset(ab, 0, (size_t)ld * n * sizeof *ab);
    for (int e = 0; e < g->sz.n_el; e++)
        for (int r = 0; r < 2; r++)
            for (int q = 0; q < g->nrule[r]; q++) {
                const size_t k = at(g, e, r, q);
                const double rr = g->R - 1.0 + g->z[k], *N = g->N + k * g->p1, *dN = g->dN + k * g->p1;
                double F2[4], F[9] = {0}, A[81], W;
                pre_F(g, g->ur, e, k, F2);
                /* the prestate's diag(F_tt, (1,) F_rr): the segment is held along the axis */
                F[0] = F2[0];
                F[dd - 1] = F2[3];
                if (d == 3)
                    F[4] = 1.0;
                if (fol_tissue_point(d, F, &L->mat[g->layer[e]], r == 0 ? FOL_TISSUE_SHEAR : FOL_TISSUE_BULK, &W, NULL, A))
                    return -1;
                double B[FOL_SPLINE_MAX_P + 1][3][9];
                for (int a = 0; a < g->p1; a++)
                    amplitudes(d, N[a], dN[a], rr, nw, kax, B[a]);
                for (int a = 0; a < g->p1; a++)
                    for (int b = 0; b < g->p1; b++) {
                        const int Aa = g->sz.first[e] + a, Bb = g->sz.first[e] + b;
                        if (Aa == 0 || Bb == 0 || Aa > Bb)
                            continue;
                        for (int c = 0; c < d; c++)
                            for (int cc = 0; cc < d; cc++) {
                                const int I = d * (Aa - 1) + c, J = d * (Bb - 1) + cc;
                                if (I > J)
                                    continue;
                                double v = 0.0;
                                for (int iJ = 0; iJ < dd; iJ++)
                                    if (B[a][c][iJ] != 0.0)
                                        for (int kL = 0; kL < dd; kL++)
                                            v += B[a][c][iJ] * A[iJ * dd + kL] * B[b][cc][kL];
                                ab[kd + I - J + (size_t)J * ld] += g->w[k] * v;
                            }
                    }
            }
    return 0;
}

typedef struct ring_ctx {
    ring *g;    /* mutable: the prestate's cache (one thread) */
    double nw;  /* arc wave number (per radian) */
    double kax; /* axial wave number (per h; 3-D) */
} ring_ctx;

/* the search's function: the scaled determinant of wave nw's stiffness at t = 1 - lambda */
static double ring_det(double lam, double eta, double H, double c, double s, const void *ctx)
{
    (void)eta, (void)H, (void)c, (void)s;
    const ring_ctx *x = ctx;
    ring *g = x->g;
    const double t = 1.0 - lam;
    tissue_load L, Ld;
    const int n = g->d * (g->nb - 1), kd = g->d * g->p1 - 1;
    double *ab = malloc((size_t)(kd + 1) * n * sizeof *ab), v = NAN, logabs = 0.0;
    int sign = 0;
    fol_error e;
    if (t == 0.0) { /* the unstrained ring (the search's reference sign) */
        memset(g->ur, 0, (size_t)g->nb * sizeof *g->ur);
        tissue_load_at(g->par, 2, 0.0, &L);
        g->have_pre = 0;
    }
    tissue_load_at(g->par, g->d, t, &Ld);
    if (ab && (t == 0.0 || !prestate(g, t, &L)) && !ring_stiffness(g, &Ld, x->nw, x->kax, ab, kd) &&
        !fol_sym_band_det_colmajor(n, kd, ab, kd + 1, &sign, &logabs, &e))
        v = sign == 0 ? 0.0 : sign * fmax(exp(logabs), 1e-300);
    free(ab);
    return v;
}

/* the smallest eigenvalue of the arc wave j's stiffness at load t */
static int ring_eig(ring *g, int j, double kax, double t, double *lam, fol_error *err)
{
    tissue_load L, Ld;
    const int n = g->d * (g->nb - 1), kd = g->d * g->p1 - 1;
    tissue_load_at(g->par, g->d, t, &Ld);
    double *ab = malloc((size_t)(kd + 1) * n * sizeof *ab);
    if (!ab)
        return fol_error_set(err, FOL_ENOMEM, "tissue: out of memory");
    int rc = prestate(g, t, &L) || ring_stiffness(g, &Ld, 2.0 * M_PI * j / g->Phi, kax, ab, kd)
                 ? fol_error_set(err, FOL_ENUMERIC, "tissue: reduced ring: no axisymmetric prestate at t = %g", t)
                 : fol_sym_band_eigmin_colmajor(n, kd, ab, kd + 1, lam, err);
    free(ab);
    return rc;
}

/* the critical load t of the arc wave j (j waves across the sector); -1: no root */
static int ring_critical(ring *g, const fol_stab_params *sp, int j, double kax, double *t, long *evals)
{
    ring_ctx x = {g, 2.0 * M_PI * j / g->Phi, kax};
    const stab_model model = {ring_det, &x};
    fol_onset o;
    fol_error e;
    g->have_pre = 0;
    if (stab_critical_model(sp, &model, FOL_PATH_ETA, 1.0, 1.0, 0.0, &o, &e))
        return -1;
    *t = o.eps_xx;
    *evals = o.evals;
    return 0;
}

/* 3-D: the least critical load of arc wave j over the axial wave k >= 0 (j = 0: k > 0), a
 * log grid about the cell's wave and golden sections between the best's neighbours; k = 0
 * (the cross-section's wave) when it is within the tie rule's 4 root_tol */
static int ring_best_axial(ring *g, const fol_stab_params *sp, int j, double *t, double *kax, long *evals)
{
    enum { NG = 13 };
    double kg[NG], tg[NG];
    int ib = -1;
    *t = INFINITY;
    for (int m = 0; m < NG; m++) {
        long ev = 0;
        kg[m] = g->kh * pow(2.0, 0.5 * (m - NG / 2));
        tg[m] = INFINITY;
        if (!ring_critical(g, sp, j, kg[m], &tg[m], &ev)) {
            *evals += ev;
            if (tg[m] < *t)
                *t = tg[m], ib = m;
        }
    }
    if (ib < 0)
        return -1;
    *kax = kg[ib];
    if (ib > 0 && ib < NG - 1) { /* golden sections on log k */
        double a = log(kg[ib - 1]), b = log(kg[ib + 1]);
        const double gr = 0.5 * (sqrt(5.0) - 1.0);
        for (int it = 0; it < 14; it++) {
            double x1 = b - gr * (b - a), x2 = a + gr * (b - a), t1, t2;
            long e1 = 0, e2 = 0;
            if (ring_critical(g, sp, j, exp(x1), &t1, &e1) || ring_critical(g, sp, j, exp(x2), &t2, &e2))
                break;
            *evals += e1 + e2;
            if (t1 < t2)
                b = x2;
            else
                a = x1;
            const double tm = fmin(t1, t2);
            if (tm < *t)
                *t = tm, *kax = exp(t1 < t2 ? x1 : x2);
        }
    }
    double t0;
    long e0 = 0;
    if (j > 0 && !ring_critical(g, sp, j, 0.0, &t0, &e0)) {
        *evals += e0;
        if (t0 <= *t * (1.0 + 4.0 * sp->root_tol))
            *t = t0, *kax = 0.0;
    }
    return 0;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int tissue_reduced_ring_onset(const fol_tissue_params *p, fol_tissue_result *out, fol_error *err)
{
    const double t0 = now();
    memset(out, 0, sizeof *out);
    ring g;
    int rc = ring_build(p, out, &g, err);
    /* the root search along t = 1 - lambda (path eta = 1: lambda = 1 - t) */
    fol_stab_params sp;
    fol_stab_defaults(&sp);
    sp.mu_ratio = p->mu_ratio;
    sp.root_tol = 1e-6;
    /* the critical load over j: from the cell's wave count (waves across the sector at
     * the analytical kh), downhill to either side (3-D: each j at its best axial wave,
     * j = 0 the axisymmetric axial waves) */
    double best = INFINITY, kbest = 0.0;
    int jbest = 0;
    long evals = 0;
    const int j0 = (int)fmax(1.0, lround(g.Phi * (p->radius - 0.5) * g.kh / (2.0 * M_PI)));
    for (int dir = -1; !rc && dir <= 1; dir += 2)
        for (int j = dir < 0 ? j0 : j0 + 1; j >= (g.d == 3 ? 0 : 1) && j <= RING_MAX_J; j += dir) {
            double t, kax = 0.0;
            long ev = 0;
            if (g.d == 3 ? ring_best_axial(&g, &sp, j, &t, &kax, &ev) : ring_critical(&g, &sp, j, 0.0, &t, &ev))
                break; /* no root: this side only grows stiffer */
            evals += ev;
            if (t < best) {
                best = t;
                jbest = j;
                kbest = kax;
            } else if (t > best) {
                break;
            }
        }
    if (!rc && !isfinite(best))
        rc = fol_error_set(err, FOL_ENUMERIC, "tissue: reduced ring: no arc wave of 1 .. %d buckles before t = 0.98",
                           RING_MAX_J);
    if (!rc) {
        const double t = best;
        tissue_load L;
        tissue_load_at(p, 2, t, &L);
        const fol_tissue_mat *film = &L.mat[FILM];
        out->t_lo = t * (1.0 - p->tol);
        out->t_hi = t * (1.0 + p->tol);
        out->eps_xx = 1.0 - 1.0 / L.g[0];
        out->eps_yy = L.eps_yy;
        memcpy(out->g, L.g, sizeof out->g);
        /* the arc wave in the film's stress-free configuration, as the cell reports it:
         * 2 pi j h_free / (Phi R_m g_theta) */
        out->kh = 2.0 * M_PI * jbest * film->g[1] / (g.Phi * (p->radius - 0.5) * film->g[0]);
        out->kh_cell = out->kh / jbest;
        out->wave_m = jbest;
        /* the axial wave in the grown film (the flat cell's X2: k g_r / g_axis; L.g is the
         * film's growth (theta, axis, r): it always grows here) */
        out->rho_h = kbest * L.g[2] / L.g[1];
        out->mode = kbest == 0.0 ? FOL_MODE_UNIAXIAL_X1 : jbest == 0 ? FOL_MODE_UNIAXIAL_X2
                  : fabs(out->kh - out->rho_h) <= 1e-9 * out->kh ? FOL_MODE_CHECKERBOARD : FOL_MODE_OBLIQUE;
        out->mode_fraction = 1.0;
        out->el_z = g.sz.n_el;
        out->dofs = 2 * (g.nb - 1);
        out->evals = evals;
        out->ranks = 1;
        out->model = FOL_TISSUE_MODEL_REDUCED;
        g.have_pre = 0;
        if (!(rc = ring_eig(&g, jbest, kbest, out->t_lo, &out->eig_lo, err)))
            rc = ring_eig(&g, jbest, kbest, out->t_hi, &out->eig_hi, err);
    }
    ring_free(&g);
    out->seconds = now() - t0;
    return rc;
}
