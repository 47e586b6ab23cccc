/* stability: wrinkling onset of a neo-Hookean film on a half-space (appendix A.2).
 *
 * Derivation (checked against eqns 37, 38 and independently in the tests).
 * Neo-Hookean W = mu/2 (F:F - 3), G = J - 1 (eqn 35), so d2W/dF2 : dF = mu dF in eqn 13.
 * With F = diag(f1, f2, f3) = diag(lambda, eta, gamma) (eqn 36), p = mu gamma^2 and
 * incompressibility (eqn 38), the incremental equilibrium (eqn 37) reduces to
 *     mu Lap(u_i) = dp_,i / f_i,      sum_i u_i,i / f_i = 0,
 * and the traction on a plane X3 = const is (eqn 13)
 *     dP_13 = mu (u_1,3 - (gamma/lambda) u_3,1),  dP_23 = mu (u_2,3 - (gamma/eta) u_3,2),
 *     dP_33 = mu (2 u_3,3 - dp/(mu gamma)).
 * With the ansatz of eqn 39 and q = |(k, rho)|, write the in-plane amplitude (U1, U2)
 * along a = (k/lambda, rho/eta) (component V) and across it (W).  W obeys
 * W'' = q^2 W, never feels the pressure, and its traction is mu W': film (W'(h) = 0)
 * and substrate (decaying) can only match for mu_f tanh(qh) = -mu_s, which never
 * happens, so that 3x3 block of Q is never singular.  The other block, in units
 * q = 1 (zeta = q X3, H = q h), is
 *     V'' - V = -a P,  U3'' - U3 = P'/gamma,  a V + U3'/gamma = 0,
 *     T_V = V' - gamma a U3,  T_3 = 2 U3' - P/gamma,
 * with a = |a|/q and beta = gamma a (r1/r2 of eqn 40).  The decay rates are 1 and
 * beta: modes "a" (P = 0, rate 1) and "c" (pressure mode, rate beta, minus a multiple
 * of mode a so that it stays independent as beta -> 1, which is the unstrained state).
 * det Q = 0 of eqn 48 is the vanishing of the 6x6 determinant of this block:
 * 4 film modes + 2 decaying substrate modes, against traction-free top (2),
 * continuity of displacement (2) and traction (2) at the interface.  Film modes
 * growing upward are referred to the top face, the others to the interface, so
 * every entry is bounded. */
#include "folia/stability.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_min.h>
#include <gsl/gsl_multimin.h>
#include <gsl/gsl_roots.h>

#include "core/linalg.h"
#include "folia/scene.h"
#include "stability/stab_search.h"

#define ST_PI_2 1.57079632679489661923
#define ST_PI_4 0.78539816339744830962
#define ST_SQRT1_2 0.70710678118654752440

#define STAB_T_MAX 0.98     /* largest path parameter: stretch >= 0.02 */
#define STAB_T_STEP 0.01   /* largest step of the bracketing scan in t */
#define STAB_T_MIN 1e-12    /* a root below this means the path starts unstable */
#define STAB_H_MIN 1e-4     /* search range of |(k, rho)| h */
#define STAB_H_MAX 1e3
#define STAB_NO_ROOT 10.0   /* objective value of a wave vector that never buckles */

const char *fol_mode_name(int mode)
{
    switch (mode) {
    case FOL_MODE_UNIAXIAL_X1: return "uniaxial-x1";
    case FOL_MODE_UNIAXIAL_X2: return "uniaxial-x2";
    case FOL_MODE_CHECKERBOARD: return "checkerboard";
    case FOL_MODE_OBLIQUE: return "oblique";
    default: return "unknown";
    }
}

const char *fol_mode_meaning(int mode)
{
    switch (mode) {
    case FOL_MODE_UNIAXIAL_X1:
        return "wave vector along X1, the dominant expansion direction; folds run along X2, perpendicular to it";
    case FOL_MODE_UNIAXIAL_X2:
        return "wave vector along X2; folds run along X1, parallel to the dominant expansion direction";
    case FOL_MODE_CHECKERBOARD:
        return "wave vectors at +-45 degrees to X1, the dominant expansion direction; a checkerboard of bumps, no fold direction";
    case FOL_MODE_OBLIQUE:
        return "wave vector oblique to X1, the dominant expansion direction; folds run at an angle to it (and mirrored)";
    default: return "unknown mode";
    }
}

void fol_stab_defaults(fol_stab_params *p)
{
    fol_params all; /* the scene table's defaults: one source */
    fol_params_defaults(&all);
    *p = all.stab;
}

/* Every entry point that reaches GSL: GSL's default handler aborts the process on an
 * error; folia checks the return codes instead.  (Once per process: the handler is
 * GSL's one global, set under a lock because ensembles call in from several threads.) */
static int stab_enter(const fol_stab_params *p, fol_error *err)
{
    static int quiet;
#pragma omp critical(fol_gsl_handler)
    if (!quiet) {
        gsl_set_error_handler_off();
        quiet = 1;
    }
    return fol_stab_check(p, err);
}

int fol_stab_check(const fol_stab_params *p, fol_error *err)
{
    if (!p)
        return fol_error_set(err, FOL_EINPUT, "stability: no parameters given");
    if (!(p->mu_ratio >= 1.0 && p->mu_ratio <= 1e6))
        return fol_error_set(err, FOL_EINPUT,
                             "stability: mu_ratio = %g must be in [1, 1e6] (film stiffer than substrate)",
                             p->mu_ratio);
    if (!(p->root_tol > 0.0 && p->root_tol < 0.1))
        return fol_error_set(err, FOL_EINPUT, "stability: root_tol = %g must be in (0, 0.1)",
                             p->root_tol);
    if (!(p->min_tol > 0.0 && p->min_tol < 0.1))
        return fol_error_set(err, FOL_EINPUT, "stability: min_tol = %g must be in (0, 0.1)",
                             p->min_tol);
    if (p->grid < 3 || p->grid > 200)
        return fol_error_set(err, FOL_EINPUT, "stability: grid = %d must be in [3, 200]", p->grid);
    return FOL_OK;
}

/* ---- the determinant ------------------------------------------------------------- */

/* State (V, U3, T_V, T_3) of mode "a" (P = 0, V = s e, U3 = -beta e) of side s = +-1
 * at a point where e = e^{-tau}, tau the distance from the mode's reference face.
 * Solves eqns 37-38 with the r2 = q exponential of eqns 39-40 (r2 or r3 = -r2). */
static void mode_a(double s, double beta, double e1, double v[4])
{
    v[0] = s * e1;
    v[1] = -beta * e1;
    v[2] = (1.0 + beta * beta) * e1;
    v[3] = -2.0 * s * beta * e1;
}

/* Mode "c": P = e^{s beta zeta}, V = -a E, U3 = (s beta/gamma)(E - e/(beta+1)) with
 * E = (e^{s beta zeta} - e^{s zeta})/(beta^2 - 1), smooth through beta = 1: the
 * pressure solution of eqns 37-39 with r1 (or r4 = -r1) of eqn 40, whose paper form
 * carries 1/alpha_1 and degenerates as alpha_1 = r1^2 - r2^2 -> 0. */
static void mode_c(double s, double beta, double gamma, double e1, double E, double v[4])
{
    double a = beta / gamma;
    v[0] = -a * E;
    v[1] = (s * beta / gamma) * (E - e1 / (beta + 1.0));
    v[2] = s * a * (-2.0 * beta * E + ((beta - 1.0) / (beta + 1.0)) * e1);
    v[3] = ((beta * beta + 1.0) * E - e1) / gamma;
}

/* E at distance tau >= 0 from the reference face:
 * (e^{-beta tau} - e^{-tau})/(beta^2 - 1) = -e^{-min(beta,1) tau} (1 - e^{-|beta-1| tau})
 * / (|beta-1| (beta+1)), evaluated without cancellation. */
static double mode_E(double beta, double tau)
{
    double d = fabs(beta - 1.0), m = beta < 1.0 ? beta : 1.0;
    double x = d * tau;
    double g = x < 1e-12 ? tau * (1.0 - 0.5 * x) : -expm1(-x) / d;
    return -exp(-m * tau) * g / (beta + 1.0);
}

/* The 6x6 determinant of the pressure-coupled block (see the file comment) for decay
 * ratio beta = r1/r2 (eqn 40), gamma, film thickness H = q h and mu_ratio mr.
 * Rows: traction-free top (eqn 41), displacement continuity (eqn 47), traction
 * continuity mu_f dP^f = mu_s dP^s (eqns 45, 46) with decaying substrate modes.
 * Its zeros are those of det Q (eqn 48): Q differs by the never-vanishing SH factor
 * and nonsingular changes of basis. */
static double bilayer_det(double beta, double gamma, double H, double mr)
{
    double eH = exp(-H), EH = mode_E(beta, H);
    double top[4][4], bot[4][4], sub[2][4];
    /* film columns: a+, c+ (referred to the top), a-, c- (referred to the interface) */
    mode_a(+1.0, beta, 1.0, top[0]);
    mode_a(+1.0, beta, eH, bot[0]);
    mode_c(+1.0, beta, gamma, 1.0, 0.0, top[1]);
    mode_c(+1.0, beta, gamma, eH, EH, bot[1]);
    mode_a(-1.0, beta, eH, top[2]);
    mode_a(-1.0, beta, 1.0, bot[2]);
    mode_c(-1.0, beta, gamma, eH, EH, top[3]);
    mode_c(-1.0, beta, gamma, 1.0, 0.0, bot[3]);
    /* substrate columns: a+, c+ decaying into X3 < 0, referred to the interface */
    mode_a(+1.0, beta, 1.0, sub[0]);
    mode_c(+1.0, beta, gamma, 1.0, 0.0, sub[1]);

    double m[6][6];
    double w = 1.0 / (1.0 + mr);
    for (int j = 0; j < 4; j++) {
        m[0][j] = top[j][2];            /* T_V = 0 at the top */
        m[1][j] = top[j][3];            /* T_3 = 0 at the top */
        m[2][j] = bot[j][0];            /* V continuous */
        m[3][j] = bot[j][1];            /* U3 continuous */
        m[4][j] = w * mr * bot[j][2];   /* mu_f T_V^f = mu_s T_V^s, scaled by 1/(mu_f+mu_s) */
        m[5][j] = w * mr * bot[j][3];
    }
    for (int j = 0; j < 2; j++) {
        m[0][4 + j] = 0.0;
        m[1][4 + j] = 0.0;
        m[2][4 + j] = -sub[j][0];
        m[3][4 + j] = -sub[j][1];
        m[4][4 + j] = -w * sub[j][2];
        m[5][4 + j] = -w * sub[j][3];
    }
    return fol_det_small(6, &m[0][0]);
}

/* beta = r1/r2 = gamma |(k/lambda, rho/eta)| / |(k, rho)| (eqn 40) for the wave
 * direction (c, s). */
static double stab_beta(double lam, double eta, double c, double s)
{
    double ck = c / lam, sr = s / eta;
    return sqrt(ck * ck + sr * sr) / (lam * eta);
}

/* the analytical bilayer as a model of the search (stab_search.h) */
static double analytic_det(double lam, double eta, double H, double c, double s, const void *ctx)
{
    return bilayer_det(stab_beta(lam, eta, c, s), 1.0 / (lam * eta), H, *(const double *)ctx);
}

int fol_stability_det(double lambda, double eta, double kh, double rho_h, double mu_ratio,
                      double *det, fol_error *err)
{
    if (!(lambda > 0.0 && eta > 0.0 && isfinite(lambda) && isfinite(eta)))
        return fol_error_set(err, FOL_EINPUT, "stability: stretches lambda = %g, eta = %g must be positive",
                             lambda, eta);
    if (!(kh >= 0.0 && rho_h >= 0.0 && kh + rho_h > 0.0 && isfinite(kh + rho_h)))
        return fol_error_set(err, FOL_EINPUT,
                             "stability: wave numbers kh = %g, rho_h = %g must be >= 0, finite, not both 0",
                             kh, rho_h);
    if (!(mu_ratio > 0.0 && isfinite(mu_ratio)))
        return fol_error_set(err, FOL_EINPUT, "stability: mu_ratio = %g must be positive", mu_ratio);
    double H = hypot(kh, rho_h);
    double d = bilayer_det(stab_beta(lambda, eta, kh / H, rho_h / H), 1.0 / (lambda * eta), H,
                           mu_ratio);
    if (!isfinite(d))
        return fol_error_set(err, FOL_ENUMERIC,
                             "stability: determinant not finite at lambda = %g, eta = %g, kh = %g, rho_h = %g",
                             lambda, eta, kh, rho_h);
    *det = d;
    return FOL_OK;
}

/* ---- critical compression of one wave vector ------------------------------------ */

typedef struct {
    int eta_path;     /* 1: lambda = 1 - t, eta = eta0; 0: eps = t (dx, dy) */
    double eta0, dx, dy;
} load_path;

/* Stretches along a path at parameter t; gamma = 1/(lambda eta) (eqn 36). */
static void path_stretch(const load_path *lp, double t, double *lam, double *eta)
{
    if (lp->eta_path) {
        *lam = 1.0 - t;
        *eta = lp->eta0;
    } else {
        *lam = 1.0 - t * lp->dx;
        *eta = 1.0 - t * lp->dy;
    }
}

typedef struct {
    load_path lp;
    const stab_model *model; /* the function whose first root along the path is sought */
    double mr;
    double H, c, s;   /* wave vector: |.| h and direction (cos, sin) */
    double sign0;     /* sign of the determinant on the stable side */
    long evals;
    int bad;          /* a non-finite determinant was met */
    double root_tol;
    gsl_root_fsolver *solver;
    gsl_min_fminimizer *minimizer;
} stab_ctx;

static double ctx_det(double t, void *vp)
{
    stab_ctx *c = vp;
    double lam, eta;
    path_stretch(&c->lp, t, &lam, &eta);
    double d = c->model->f(lam, eta, c->H, c->c, c->s, c->model->ctx);
    c->evals++;
    if (!isfinite(d)) {
        c->bad = 1;
        d = c->sign0;   /* keep GSL away from non-finite values; the caller reports it */
    }
    return d;
}

enum { ROOT_OK = 0, ROOT_NONE = 1, ROOT_START = 2, ROOT_FAIL = 3 };

static double ctx_gdet(double t, void *vp)
{
    stab_ctx *c = vp;
    return c->sign0 * ctx_det(t, c);
}

/* s0 D has a local minimum at m between a < m < b, all of sign s0: look for a pair of
 * nearby roots hidden between samples by minimising s0 D (GSL Brent).  Returns 1 with
 * *x where s0 D(*x) <= 0, or 0 when the minimum stays positive. */
static int hidden_pair(stab_ctx *c, double a, double fa, double m, double fm, double b, double fb,
                       double *x, double *fx)
{
    gsl_function G = {ctx_gdet, c};
    double s0 = c->sign0;
    if (gsl_min_fminimizer_set_with_values(c->minimizer, &G, m, s0 * fm, a, s0 * fa, b, s0 * fb) !=
        GSL_SUCCESS)
        return 0;
    for (int it = 0; it < 100; it++) {
        if (gsl_min_fminimizer_iterate(c->minimizer) != GSL_SUCCESS)
            return 0; /* no minimum found: no hidden pair claimed */
        double xm = gsl_min_fminimizer_x_minimum(c->minimizer);
        double gm = gsl_min_fminimizer_f_minimum(c->minimizer);
        if (gm <= 0.0) {
            *x = xm;
            *fx = s0 * gm;
            return 1;
        }
        if (gsl_min_test_interval(gsl_min_fminimizer_x_lower(c->minimizer),
                                  gsl_min_fminimizer_x_upper(c->minimizer), 0.0, 1e-13) == GSL_SUCCESS)
            break;
    }
    return 0;
}

/* First root t_c in (0, STAB_T_MAX) of the determinant along the path for the wave
 * vector in c.  The bracket starts at hint (1 -+ w) (hint <= 0: a cold scan from
 * t = 1e-4); the scan then grows its step up to 15% of t and STAB_T_STEP, steps down
 * when it starts past a root, and searches every local minimum of s0 D between
 * samples for a hidden pair of roots; GSL Brent refines to relative tolerance tol.
 * c->sign0 is the sign of the determinant where the path is stable. */
static int crit_root(stab_ctx *c, double hint, double w, double tol, double *tc)
{
    double s0 = c->sign0;
    double lo, flo, h;
    if (!(hint > 0.0) || hint >= STAB_T_MAX) {
        lo = 1e-4;
        h = 0.5e-4;
    } else {
        if (!(w > 0.0)) w = 1e-3;
        if (w > 0.15) w = 0.15;
        lo = hint * (1.0 - w);
        h = 2.0 * w * hint;
    }
    flo = ctx_det(lo, c);
    double hi, fhi;
    if (flo * s0 <= 0.0) {
        /* already past a root: step down until the stable sign returns */
        hi = lo; fhi = flo;
        for (;;) {
            if (flo == 0.0) { *tc = lo; return ROOT_OK; }
            h *= 4.0;
            lo = hi - h > 0.5 * hi ? hi - h : 0.5 * hi;
            if (lo < STAB_T_MIN)
                return ROOT_START;
            flo = ctx_det(lo, c);
            if (flo * s0 > 0.0)
                break;
            hi = lo; fhi = flo;
        }
    } else {
        double tp = -1.0, fp = 0.0;   /* the sample before lo, if any */
        for (;;) {
            hi = lo + h;
            if (hi >= STAB_T_MAX)
                hi = STAB_T_MAX;
            fhi = ctx_det(hi, c);
            if (fhi * s0 <= 0.0)
                break;
            if (tp >= 0.0 && s0 * flo < s0 * fp && s0 * flo < s0 * fhi) {
                double x, fx;
                if (hidden_pair(c, tp, fp, lo, flo, hi, fhi, &x, &fx)) {
                    lo = tp; flo = fp; hi = x; fhi = fx;
                    break;
                }
            }
            if (hi >= STAB_T_MAX)
                return ROOT_NONE;
            tp = lo; fp = flo;
            lo = hi; flo = fhi;
            h *= 3.0;
            if (h > 0.15 * lo) h = 0.15 * lo;
            if (h > STAB_T_STEP) h = STAB_T_STEP;
        }
    }
    if (c->bad)
        return ROOT_FAIL;
    if (fhi == 0.0) { *tc = hi; return ROOT_OK; }

    gsl_function F = {ctx_det, c};
    if (gsl_root_fsolver_set(c->solver, &F, lo, hi) != GSL_SUCCESS)
        return ROOT_FAIL;
    for (int it = 0; it < 200; it++) {
        if (gsl_root_fsolver_iterate(c->solver) != GSL_SUCCESS)
            return ROOT_FAIL;
        lo = gsl_root_fsolver_x_lower(c->solver);
        hi = gsl_root_fsolver_x_upper(c->solver);
        if (gsl_root_test_interval(lo, hi, 0.0, tol) == GSL_SUCCESS) {
            *tc = gsl_root_fsolver_root(c->solver);
            return c->bad ? ROOT_FAIL : ROOT_OK;
        }
    }
    return ROOT_FAIL;
}

static void ctx_free(stab_ctx *c)
{
    if (c->solver) gsl_root_fsolver_free(c->solver);
    if (c->minimizer) gsl_min_fminimizer_free(c->minimizer);
    c->solver = NULL;
    c->minimizer = NULL;
}

static int ctx_init(stab_ctx *c, const fol_stab_params *p, const load_path *lp, const stab_model *model,
                    fol_error *err)
{
    memset(c, 0, sizeof *c);
    c->lp = *lp;
    c->model = model;
    c->mr = p->mu_ratio;
    c->root_tol = p->root_tol;
    c->solver = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    c->minimizer = gsl_min_fminimizer_alloc(gsl_min_fminimizer_brent);
    if (!c->solver || !c->minimizer) {
        ctx_free(c);
        return fol_error_set(err, FOL_ENOMEM, "stability: cannot allocate the root solver");
    }
    /* The determinant of the unstrained (stable) bilayer has one sign for every wave
     * vector and mu_ratio (it never vanishes and is continuous); a stable start of a
     * path has that sign too (fol_stability_onset checks the eta path's start).  A
     * model's function has that property too (stab_search.h). */
    double d0 = model->f(1.0, 1.0, 1.0, 1.0, 0.0, model->ctx);
    c->sign0 = d0 > 0.0 ? 1.0 : -1.0;
    return FOL_OK;
}

static void ctx_set_wave(stab_ctx *c, double H, double theta)
{
    c->H = H;
    /* exact axes and diagonal so that modes are classified exactly */
    if (theta <= 0.0) { c->c = 1.0; c->s = 0.0; }
    else if (theta >= ST_PI_2) { c->c = 0.0; c->s = 1.0; }
    else if (theta == ST_PI_4) { c->c = ST_SQRT1_2; c->s = ST_SQRT1_2; }
    else { c->c = cos(theta); c->s = sin(theta); }
}

static int path_from(int path, double value, load_path *lp, fol_error *err)
{
    memset(lp, 0, sizeof *lp);
    if (path == FOL_PATH_ETA) {
        if (!(value > 0.0 && value <= 1.0))
            return fol_error_set(err, FOL_EINPUT,
                                 "stability: eta = %g must be in (0, 1] (a compressive stretch)", value);
        lp->eta_path = 1;
        lp->eta0 = value;
        lp->dx = 1.0;
    } else if (path == FOL_PATH_RATIO) {
        if (!(value >= 0.0 && isfinite(value)))
            return fol_error_set(err, FOL_EINPUT,
                                 "stability: eps_ratio = %g must be finite and >= 0 (eps_yy = c eps_xx)", value);
        if (value <= 1.0) { lp->dx = 1.0; lp->dy = value; }
        else { lp->dx = 1.0 / value; lp->dy = 1.0; }
    } else {
        return fol_error_set(err, FOL_EINPUT,
                             "stability: path %d is not a single loading (use eta or ratio)", path);
    }
    return FOL_OK;
}

/* stab_enter for the entry points that follow one of the named paths. */
static int stab_enter_path(const fol_stab_params *p, int path, double value, load_path *lp, fol_error *err)
{
    int rc = stab_enter(p, err);
    return rc ? rc : path_from(path, value, lp, err);
}

static int classify(double kh, double rho_h)
{
    if (rho_h == 0.0) return FOL_MODE_UNIAXIAL_X1;
    if (kh == 0.0) return FOL_MODE_UNIAXIAL_X2;
    if (kh == rho_h) return FOL_MODE_CHECKERBOARD;
    return FOL_MODE_OBLIQUE;
}

static void fill_onset(const load_path *lp, double t, double H, double cth, double sth,
                       fol_onset *out)
{
    double lam, eta;
    path_stretch(lp, t, &lam, &eta);
    out->lambda = lam;
    out->eta = eta;
    out->eps_xx = 1.0 - lam;
    out->eps_yy = 1.0 - eta;
    out->kh = H * cth;
    out->rho_h = H * sth;
    out->mode = classify(out->kh, out->rho_h);
}

static int root_error(int rc, const stab_ctx *c, fol_error *err)
{
    const char *what = rc == ROOT_NONE ? "no instability before a stretch of 0.02 (failed to bracket)"
                     : rc == ROOT_START ? "the loading path is already unstable at its start"
                                        : "root finding failed (non-finite determinant or no convergence)";
    return fol_error_set(err, FOL_ENUMERIC, "stability: %s at |k|h = %g, direction (%g, %g), mu_ratio = %g",
                         what, c->H, c->c, c->s, c->mr);
}

int fol_stability_critical(const fol_stab_params *p, int path, double value, double kh,
                           double rho_h, fol_onset *out, fol_error *err)
{
    const stab_model an = {analytic_det, p ? &p->mu_ratio : NULL}; /* p NULL: refused there */
    return stab_critical_model(p, &an, path, value, kh, rho_h, out, err);
}

int stab_critical_model(const fol_stab_params *p, const stab_model *model, int path, double value, double kh,
                        double rho_h, fol_onset *out, fol_error *err)
{
    load_path lp;
    int rc = stab_enter_path(p, path, value, &lp, err);
    if (rc)
        return rc;
    if (!(kh >= 0.0 && rho_h >= 0.0 && kh + rho_h > 0.0 && isfinite(kh + rho_h)))
        return fol_error_set(err, FOL_EINPUT,
                             "stability: wave numbers kh = %g, rho_h = %g must be >= 0, finite, not both 0",
                             kh, rho_h);
    stab_ctx c;
    if ((rc = ctx_init(&c, p, &lp, model, err)))
        return rc;
    double H = hypot(kh, rho_h);
    c.H = H;
    c.c = kh / H;
    c.s = rho_h / H;
    double t = 0.0;
    int r = crit_root(&c, 0.0, 0.0, p->root_tol, &t);   /* cold start: scan from t = 1e-4 */
    ctx_free(&c);
    if (r != ROOT_OK)
        return root_error(r, &c, err);
    memset(out, 0, sizeof *out);
    fill_onset(&lp, t, 1.0, kh, rho_h, out);
    out->evals = c.evals;
    return FOL_OK;
}

/* ---- minimisation over the wave vector ------------------------------------------ */

typedef struct {
    stab_ctx *c;
    double hint;       /* last critical t found: the next bracket starts there */
    double w;          /* relative half-width of the first bracket around hint */
    double tol;        /* relative root tolerance of this phase */
    int fail;          /* first hard failure of a root solve */
} min_ctx;

/* theta in [0, pi/2] from an unconstrained phi; the axes (theta = 0, pi/2) are smooth
 * interior points in phi, where the minimum of the uniaxial modes lies. */
static double theta_of_phi(double phi) { return ST_PI_4 * (1.0 - cos(phi)); }

static double crit_at(min_ctx *m, double H, double theta)
{
    if (H < STAB_H_MIN) H = STAB_H_MIN;
    if (H > STAB_H_MAX) H = STAB_H_MAX;
    ctx_set_wave(m->c, H, theta);
    double t;
    int r = crit_root(m->c, m->hint, m->w, m->tol, &t);
    if (r == ROOT_OK) {
        m->hint = t;
        return t;
    }
    if (r != ROOT_NONE && !m->fail)
        m->fail = r;
    return STAB_NO_ROOT;
}

static double nm_obj(const gsl_vector *x, void *vp)
{
    min_ctx *m = vp;
    double u = gsl_vector_get(x, 0);
    double lo = log(STAB_H_MIN), hi = log(STAB_H_MAX);
    double pen = 0.0;   /* outside the range: a gentle slope back in */
    if (u < lo) { pen = 1e-3 * (lo - u); u = lo; }
    if (u > hi) { pen = 1e-3 * (u - hi); u = hi; }
    return crit_at(m, exp(u), theta_of_phi(gsl_vector_get(x, 1))) + pen;
}

/* The coarse grid on (log qh, theta): t_c changes little with theta, so each column of
 * theta is swept from the previous root, and each column starts from the first root of
 * the column before.  The first angle of every column is therefore a serial chain (run
 * first, on the caller's context); the rest of each column depends only on that root, so
 * the columns then run as a batch, each on its own context, and give the values of one
 * serial sweep. */
typedef struct {
    const fol_stab_params *p;
    const load_path *lp;
    const stab_model *model;
    int n;
    double ulo, uhi, tol;
    double *hint;        /* per column: the hint after its first angle */
    double *t;           /* n x n critical t: t[i n + j] at column i (|k|h), angle j */
    int *fail;           /* per column: its first hard failure (0: none) ... */
    double *wave;        /* ... and that wave vector (H, cos, sin) */
    long *evals;         /* per column: determinant evaluations */
} grid_ctx;

static double grid_u(const grid_ctx *g, int i) { return g->ulo + (g->uhi - g->ulo) * i / (g->n - 1); }

static double grid_theta(int j, int n)
{
    return (j == n - 1) ? ST_PI_2 : (2 * j == n - 1) ? ST_PI_4 : ST_PI_2 * j / (n - 1);
}

static void keep_wave(const stab_ctx *c, double *wave)
{
    wave[0] = c->H;
    wave[1] = c->c;
    wave[2] = c->s;
}

/* Column i of the grid after its first angle (a fol_batch_item). */
static int grid_column(size_t i, void *vp, fol_error *err)
{
    grid_ctx *g = vp;
    int n = g->n;
    stab_ctx c;
    int rc = ctx_init(&c, g->p, g->lp, g->model, err);
    if (rc)
        return rc;
    min_ctx m = {&c, g->hint[i], 0.15, g->tol, 0};
    double H = exp(grid_u(g, (int)i));
    for (int j = 1; j < n && !m.fail; j++)
        g->t[i * n + j] = crit_at(&m, H, grid_theta(j, n));
    g->fail[i] = m.fail;
    if (m.fail)
        keep_wave(&c, g->wave + 3 * i);
    g->evals[i] = c.evals;
    ctx_free(&c);
    return FOL_OK;
}

/* Fill g->t over the whole grid (m: the caller's context, with its starting hint).
 * *fail receives 0, or the first hard root failure in the order of a serial sweep (its
 * wave vector in fail_wave).  Returns FOL_OK, or FOL_ENOMEM with a message. */
static int grid_search(grid_ctx *g, min_ctx *m, int threads, int *fail, double fail_wave[3],
                       fol_error *err)
{
    int n = g->n, k = n; /* k: first column whose first angle failed (n: none) */
    *fail = 0;
    for (int i = 0; i < n; i++) {
        g->t[i * n] = crit_at(m, exp(grid_u(g, i)), grid_theta(0, n));
        g->hint[i] = m->hint;
        if (m->fail) {
            k = i;
            keep_wave(m->c, fail_wave);
            break;
        }
    }
    int rc = fol_batch_run((size_t)k, threads, grid_column, g, err);
    if (rc)
        return rc;
    for (int i = 0; i < k; i++) {
        m->c->evals += g->evals[i];
        if (g->fail[i]) {
            memcpy(fail_wave, g->wave + 3 * i, 3 * sizeof *fail_wave);
            *fail = g->fail[i];
            return FOL_OK;
        }
    }
    *fail = m->fail;
    return FOL_OK;
}

/* The best wave vector of the coarse grid: *best = t_c at (u, theta) = (*bu, *bth). */
static int grid_best(const fol_stab_params *p, const load_path *lp, min_ctx *m, int threads,
                     double *best, double *bu, double *bth, fol_error *err)
{
    int n = p->grid;
    double *buf = malloc((size_t)n * (n + 4) * sizeof *buf);
    int *fail = calloc((size_t)n, sizeof *fail);
    long *evals = calloc((size_t)n, sizeof *evals);
    int rc = FOL_OK, gf = 0;
    double fail_wave[3];
    grid_ctx g = {p, lp, m->c->model, n, log(STAB_H_MIN), log(STAB_H_MAX), m->tol, buf + n * n, buf, fail,
                  buf + n * n + n, evals};
    if (!buf || !fail || !evals)
        rc = fol_error_set(err, FOL_ENOMEM, "stability: cannot allocate a %d x %d grid", n, n);
    if (!rc)
        rc = grid_search(&g, m, threads, &gf, fail_wave, err);
    *best = INFINITY;
    for (int i = 0; i < n && !rc && !gf; i++)
        for (int j = 0; j < n; j++)
            if (g.t[i * n + j] < *best) {
                *best = g.t[i * n + j];
                *bu = grid_u(&g, i);
                *bth = grid_theta(j, n);
            }
    free(buf); free(fail); free(evals);
    if (rc)
        return rc;
    if (gf) {
        stab_ctx at = *m->c;   /* the failing wave vector, for the message */
        at.H = fail_wave[0]; at.c = fail_wave[1]; at.s = fail_wave[2];
        return root_error(gf, &at, err);
    }
    if (!(*best < STAB_NO_ROOT))
        return fol_error_set(err, FOL_ENUMERIC,
                             "stability: failed to bracket an onset: no wave vector with |k|h in [%g, %g] "
                             "buckles before a stretch of 0.02 (mu_ratio = %g)",
                             STAB_H_MIN, STAB_H_MAX, p->mu_ratio);
    return FOL_OK;
}

/* Nelder-Mead on (u, phi) from the grid's best (best at bu, bth): the wave vector (*H,
 * *th) and its t_c (*tbest) to root_tol. */
static int refine(const fol_stab_params *p, min_ctx *m, double best, double bu, double bth,
                  double *H, double *th, double *tbest, fol_error *err)
{
    int n = p->grid;
    double ulo = log(STAB_H_MIN), uhi = log(STAB_H_MAX);
    const gsl_multimin_fminimizer_type *T = gsl_multimin_fminimizer_nmsimplex2;
    gsl_multimin_fminimizer *s = gsl_multimin_fminimizer_alloc(T, 2);
    gsl_vector *x = gsl_vector_alloc(2), *step = gsl_vector_alloc(2);
    if (!s || !x || !step) {
        if (s) gsl_multimin_fminimizer_free(s);
        if (x) gsl_vector_free(x);
        if (step) gsl_vector_free(step);
        return fol_error_set(err, FOL_ENOMEM, "stability: cannot allocate the minimiser");
    }
    gsl_vector_set(x, 0, bu);
    gsl_vector_set(x, 1, acos(1.0 - bth / ST_PI_4));
    gsl_vector_set(step, 0, 0.5 * (uhi - ulo) / (n - 1));
    gsl_vector_set(step, 1, ST_PI_2 / (n - 1));
    gsl_multimin_function F = {nm_obj, 2, m};
    m->hint = best;
    m->w = 0.02;
    m->tol = p->root_tol;
    /* a failed set leaves iters = 0: the grid's point, refined below, is the answer */
    int set = gsl_multimin_fminimizer_set(s, &F, x, step) == GSL_SUCCESS;
    double fbest = INFINITY;   /* (s->fval is only set by the first iteration) */
    int stall = 0, iters = 0;
    for (int it = 0; set && it < 500 && !m->fail; it++) {
        if (gsl_multimin_fminimizer_iterate(s) != GSL_SUCCESS)
            break;
        iters++;
        double size = gsl_multimin_fminimizer_size(s);
        if (gsl_multimin_test_size(size, p->min_tol) == GSL_SUCCESS)
            break;
        /* a flat valley (mu_ratio -> 1: every kh buckles at Biot's strain) never
         * shrinks the simplex; stop once the value has stalled at the root tolerance */
        if (s->fval < fbest - p->root_tol * fbest) {
            fbest = s->fval;
            stall = 0;
        } else if (++stall >= 40) {
            break;
        }
        /* vertices differ in t by about size^2: bracket the next root that tightly */
        m->w = fmin(fmax(20.0 * size * size, 1e-9), 0.05);
        m->hint = s->fval;
    }
    double u = bu, phi = acos(1.0 - bth / ST_PI_4);
    if (iters > 0) {
        u = gsl_vector_get(s->x, 0);
        phi = gsl_vector_get(s->x, 1);
        *tbest = s->fval;
    } else {   /* the grid value was found at the loose tolerance */
        m->hint = best;
        *tbest = crit_at(m, exp(bu), bth);
    }
    gsl_multimin_fminimizer_free(s);
    gsl_vector_free(x);
    gsl_vector_free(step);
    if (m->fail)
        return root_error(m->fail, m->c, err);
    *H = exp(fmin(fmax(u, ulo), uhi));
    *th = theta_of_phi(phi);
    return FOL_OK;
}

/* Snap to an axis or the diagonal when that costs nothing within the tolerance, flag a
 * tie of those shapes, and fill out. */
static int snap_and_fill(const fol_stab_params *p, const load_path *lp, min_ctx *m, double H,
                         double th, double tbest, fol_onset *out, fol_error *err)
{
    double tie_tol = 4.0 * p->root_tol * tbest + 1e-15;
    const double special[3] = {0.0, ST_PI_2, ST_PI_4};
    const int smode[3] = {FOL_MODE_UNIAXIAL_X1, FOL_MODE_UNIAXIAL_X2, FOL_MODE_CHECKERBOARD};
    double tsp[3];
    m->hint = tbest;
    m->w = 1e-4;
    for (int k = 0; k < 3; k++)
        tsp[k] = crit_at(m, H, special[k]);
    if (m->fail)
        return root_error(m->fail, m->c, err);
    int near = -1;
    for (int k = 0; k < 3; k++)
        if (fabs(th - special[k]) < 1e-3 && tsp[k] <= tbest + tie_tol)
            near = k;
    if (near >= 0) {
        th = special[near];
        tbest = tsp[near];
    }
    int ntie = 0, has_cb = 0;
    for (int k = 0; k < 3; k++)
        if (fabs(tsp[k] - tbest) <= tie_tol) {
            ntie++;
            if (k == 2) has_cb = 1;
        }
    memset(out, 0, sizeof *out);
    out->tie = ntie >= 2;
    if (out->tie && has_cb) {
        th = ST_PI_4;
        tbest = tsp[2];
    }
    ctx_set_wave(m->c, H, th);
    fill_onset(lp, tbest, H, m->c->c, m->c->s, out);
    if (near >= 0 || (out->tie && has_cb))
        out->mode = smode[th == 0.0 ? 0 : th == ST_PI_2 ? 1 : 2];
    return FOL_OK;
}

/* The onset along one path: the coarse grid, Nelder-Mead, then the snap to a shape. */
static int onset_path(const fol_stab_params *p, const load_path *lp, const stab_model *model, int threads,
                      fol_onset *out, fol_error *err)
{
    stab_ctx c;
    int rc = ctx_init(&c, p, lp, model, err);
    if (rc)
        return rc;
    /* the grid only ranks wave vectors: a loose root tolerance will do */
    min_ctx m = {&c, 0.0, 0.15, fmax(p->root_tol, 1e-4), 0};
    /* a first guess from the stiff-film limit, capped near Biot's value */
    double g0 = 0.25 * pow(3.0 / p->mu_ratio, 2.0 / 3.0);
    m.hint = g0 < 0.3 ? g0 : 0.3;
    double best = INFINITY, bu = 0.0, bth = 0.0, H = 0.0, th = 0.0, tbest = 0.0;
    rc = grid_best(p, lp, &m, threads, &best, &bu, &bth, err);
    if (!rc)
        rc = refine(p, &m, best, bu, bth, &H, &th, &tbest, err);
    if (!rc)
        rc = snap_and_fill(p, lp, &m, H, th, tbest, out, err);
    if (!rc)
        out->evals = c.evals;
    ctx_free(&c);
    return rc;
}

/* onset along the unit-max direction (dx, dy) of the model's function */
static int onset_dir(const fol_stab_params *p, double dx, double dy, const stab_model *model, int threads,
                     fol_onset *out, fol_error *err)
{
    int rc = stab_enter(p, err);
    if (rc)
        return rc;
    if (!(dx >= 0.0 && dy >= 0.0 && dx <= 1.0 && dy <= 1.0 && (dx == 1.0 || dy == 1.0)))
        return fol_error_set(err, FOL_EINPUT,
                             "stability: direction (%g, %g) must be >= 0 with max component 1", dx, dy);
    load_path lp = {0, 1.0, dx, dy};
    return onset_path(p, &lp, model, threads, out, err);
}

int fol_stability_onset_dir(const fol_stab_params *p, double dx, double dy, int threads,
                            fol_onset *out, fol_error *err)
{
    const stab_model an = {analytic_det, p ? &p->mu_ratio : NULL}; /* p NULL: refused there */
    return onset_dir(p, dx, dy, &an, threads, out, err);
}

int stab_onset_model(const fol_stab_params *p, const stab_model *model, int path, double value, int threads,
                     fol_onset *out, fol_error *err)
{
    load_path lp;
    int rc = stab_enter_path(p, path, value, &lp, err);
    if (rc)
        return rc;
    if (lp.eta_path && value < 1.0) {
        /* the start (lambda = 1, eta) must itself be stable: compare with the onset of
         * compression along X2 alone */
        fol_onset o2;
        if ((rc = onset_dir(p, 0.0, 1.0, model, threads, &o2, err)))
            return fol_error_prefix(err, "checking the start of the eta path: ");
        if (1.0 - value >= o2.eps_yy)
            return fol_error_set(err, FOL_EINPUT,
                                 "stability: eta = %g is already past the onset at lambda = 1 "
                                 "(compression along X2 alone buckles at eta = %.9g)", value, o2.eta);
        rc = onset_path(p, &lp, model, threads, out, err);
        if (rc == FOL_OK)
            out->evals += o2.evals;
        return rc;
    }
    return onset_path(p, &lp, model, threads, out, err);
}

int fol_stability_onset(const fol_stab_params *p, int path, double value, int threads,
                        fol_onset *out, fol_error *err)
{
    const stab_model an = {analytic_det, p ? &p->mu_ratio : NULL}; /* p NULL: refused there */
    return stab_onset_model(p, &an, path, value, threads, out, err);
}

typedef struct {
    const fol_stab_params *p;
    int n;
    const volatile sig_atomic_t *stop;
    fol_onset *out;
} curve_ctx;

/* Point i of the curve (a fol_batch_item): direction angle psi_i = (pi/2) i/(n-1), the
 * ends and the diagonal exact. */
static int curve_point(size_t k, void *vp, fol_error *err)
{
    const curve_ctx *cv = vp;
    int i = (int)k, n = cv->n;
    if (cv->stop && *cv->stop) /* a point takes a millisecond or so */
        return fol_error_set(err, FOL_EINTERRUPT, "interrupted at curve point %d of %d", i, n);
    double dx, dy;
    if (i == 0) { dx = 1.0; dy = 0.0; }
    else if (i == n - 1) { dx = 0.0; dy = 1.0; }
    else if (2 * i == n - 1) { dx = 1.0; dy = 1.0; }
    else {
        double psi = ST_PI_2 * i / (n - 1), cs = cos(psi), sn = sin(psi);
        if (cs >= sn) { dx = 1.0; dy = sn / cs; }
        else { dx = cs / sn; dy = 1.0; }
    }
    int rc = fol_stability_onset_dir(cv->p, dx, dy, 1, &cv->out[i], err);
    if (rc)
        fol_error_prefix(err, "curve point %d of %d: ", i, n);
    return rc;
}

int fol_stability_curve(const fol_stab_params *p, int n, int threads, const volatile sig_atomic_t *stop,
                        fol_onset *out, fol_error *err)
{
    int rc = stab_enter(p, err);
    if (rc)
        return rc;
    if (n < 2)
        return fol_error_set(err, FOL_EINPUT, "stability: curve needs at least 2 points, got %d", n);
    curve_ctx cv = {p, n, stop, out};
    return fol_batch_run((size_t)n, threads, curve_point, &cv, err);
}
