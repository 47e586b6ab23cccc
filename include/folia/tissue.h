/* folia: the numerical tissue model (Section 2.3, Fig 8): growth F = F^e F^g of a
 * neo-Hookean film/substrate bilayer, discretised with B-splines, solved by Newton's
 * method on PETSc, the onset where the tangent stiffness first has a negative
 * eigenvalue (inertia of a MUMPS LDL^T factor, bisected on the load), the mode from
 * SLEPc (shift-invert at zero) at the unstable end of the bracket.
 *
 * The cell: periodic in-plane, one or more wavelengths 2 pi h / kh wide (kh from the
 * analytical onset unless given), a substrate of depth `depth` wavelengths clamped at
 * the bottom, a film of thickness h = 1 with a free top; mu_s = 1, mu_f = mu_ratio.
 * Quadratic B-splines with a C0 knot at the interface, the bulk term on a reduced
 * Gauss rule (SRI).  dim = 2: plane strain in (X1, X3) with a prescribed out-of-plane
 * stretch (wrinkles along X1 only); dim = 3: the periodic cell, rho from the analytical
 * onset too (a zero component: a square cell), every mode; see doc/tissue.md.
 *
 * Loadings along a path with load parameter t (the path of include/folia/stability.h:
 * eps_xx = t, and eps_yy = 1 - eta or eps_yy = c t):
 *   compression     the cell compressed through its boundary: F = diag(1 - eps_xx,
 *                   1 - eps_yy) in-plane (the analytical setting, validation)
 *   film-growth     the cell held, the film grows F^g = diag(g1, g2, g3),
 *                   g1 = 1/(1 - eps_xx), g2 = 1/(1 - eps_yy)
 *   bilayer-growth  film and substrate grow so
 * with e3 growth g3 = sqrt(g1 g2), else g3 = 1.  eps_xx, eps_yy are then the
 * equivalent strains 1 - 1/g.
 *
 * Fig 9d (tissue.geometry = cylinder): the cell wrapped onto a cylinder with axis X2,
 * in its cross-section (r, theta) (dim 2) or as a segment periodic along the axis (dim
 * 3), the film the outer layer at radius tissue.radius, the core clamped inside; the
 * exact polar map, the displacement's polar components in
 * the B-spline space, a periodic sector (cyclic symmetry) or the full ring; growth in the
 * layer's (e_theta, e_axis, e_r) frame, given as tissue.g1, g2, g3 (the fit's F^g) or by
 * the path.  fol_tissue_postbuckle continues through the onset (box or cylinder) with
 * the mode as an imperfection force and hands each step's state to a callback (frames).
 *
 * PETSc is initialised by fol_tissue_init (only the tissue command and stage call it). */
#ifndef FOLIA_TISSUE_H
#define FOLIA_TISSUE_H

#include <stdio.h>

#include "folia/api.h"
#include "folia/error.h"
#include "folia/params.h"
#include "folia/tissue_params.h"

/* One converged load step of the onset search (the start t = 0 included). */
typedef struct fol_tissue_load_step {
    double t;          /* load parameter */
    int n_neg;         /* negative eigenvalues of the tangent (MUMPS inertia) */
    int newton_its;    /* Newton iterations of this step (its halvings included) */
    double eig;        /* smallest eigenvalue where computed (the bracket ends), else NaN */
} fol_tissue_load_step;

#define FOL_TISSUE_MAX_HISTORY 160

typedef struct fol_tissue_result {
    double eps_xx, eps_yy;  /* (equivalent) compressive strains at onset */
    double g[3];            /* growth of the growing layers at onset (1 for compression) */
    double t_lo, t_hi;      /* load bracket: stable at t_lo, unstable at t_hi */
    double eig_lo, eig_hi;  /* smallest eigenvalue of the tangent at the bracket ends */
    double kh, rho_h;       /* wave numbers of the mode (top surface Fourier content) x h,
                             * in the stress-free (grown) configuration of the film */
    int mode;               /* enum fol_mode of folia/stability.h, -1 unknown */
    int wave_m, wave_m2;    /* the mode's dominant Fourier indices across the cell (X1, X2) */
    double mode_fraction;   /* share of the top surface's wave energy in that component */
    int n_neg;              /* negative eigenvalues of the tangent at t_hi: a wave crossing
                             * is a cos/sin pair (the cell's translations), so 2 */
    int tie;                /* n_neg > 2: several waves cross within the bracket (the
                             * equi-biaxial onset: mirror or rotated modes tie) */
    double kh_cell;         /* 2 pi waves h / L of the cell in that configuration */
    double kh_analytic, rho_analytic, eps_analytic; /* the analytical onset along the same path */
    int mode_analytic;      /* and its mode */
    int tie_analytic;       /* and its tie flag */
    int el_x, el_y, el_z;   /* elements along X1, X2 (3-D) and X3 */
    long dofs;
    int steps;              /* converged load steps (Newton solves) */
    int newton_its;         /* Newton iterations over all steps */
    int ranks;              /* MPI processes */
    double seconds;         /* wall time */
    int model;              /* enum fol_tissue_model of folia/params.h: the model that answered
                             * (FOL_TISSUE_MODEL_REDUCED or FOL_TISSUE_MODEL_CELL) */
    long evals;             /* reduced model: stiffness determinants evaluated (cell: 0) */
    int mirrored;           /* plane-strain cell: 1 when it ran the mirror image (axes swapped:
                             * eps_yy > eps_xx, or the fit's F22 > F11); the result is in the
                             * point's axes, t_lo, t_hi, history and the field in the cell's */
    int unresolved;         /* plane-strain cell: 1 when the analytical onset is no wave along
                             * the cell's X1 (checkerboard, oblique, a tie: near equi-biaxial),
                             * so the cell cannot compare the competing modes; mode is then -1 */
    int n_history;          /* load steps in history (the first FOL_TISSUE_MAX_HISTORY) */
    fol_tissue_load_step history[FOL_TISSUE_MAX_HISTORY];
} fol_tissue_result;

/* The mode and the unstable state on the control net (natural order: X1 fastest, then
 * X2, then X3; n1 x n2 x n3 points, n2 = 1 in 2-D).  Every array is n x 3 (X, Y, Z with
 * Y = X2; in plane strain the X2 component is 0): X the control points' reference
 * positions (Greville abscissae: the net of the identity map), u the displacement
 * coefficients at t_hi, x = Fbar X + u the deformed control net at t_hi, mode the
 * eigenvector scaled to max |component| = 1.  u and mode are gathered on MPI rank 0 (zero
 * on the others). */
typedef struct fol_tissue_field {
    int n1, n2, n3;
    double *X, *u, *x, *mode;
} fol_tissue_field;
FOL_API void fol_tissue_field_free(fol_tissue_field *f);

/* PETSc and SLEPc up (idempotent; MPI_COMM_WORLD).  Errors return, never abort. */
FOL_API int fol_tissue_init(fol_error *err);
/* 1 when fol_tissue_init has brought PETSc up in this process (and it is not finalised). */
FOL_API int fol_tissue_initialized(void);
/* Shut them down (after the last tissue call of the process). */
FOL_API void fol_tissue_finalize(void);
/* 1 when folia was built with the tissue stage (PETSc and SLEPc found). */
FOL_API int fol_tissue_available(void);
/* 1 on MPI rank 0 (or before fol_tissue_init): the process that prints. */
FOL_API int fol_tissue_is_root(void);

/* Onset and mode of one point.  FOL_ENUMERIC (with the load step and what failed) when
 * a Newton solve or eigen-solve fails; *out is complete only on FOL_OK. */
FOL_API int fol_tissue_onset(const fol_tissue_params *p, fol_tissue_result *out, fol_error *err);
/* The same, and (field non-NULL) the mode and the unstable state on the control net;
 * free it with fol_tissue_field_free (also zeroed on failure). */
FOL_API int fol_tissue_onset_field(const fol_tissue_params *p, fol_tissue_result *out, fol_tissue_field *field,
                                   fol_error *err);
/* Progress of a cell's onset search, on rank 0 after each converged load step: the load
 * steps so far, the bracket [t_lo, t_hi] of the onset load (t_hi < 0 while the walk has
 * not yet met an unstable state), the bisection steps still needed to reach tissue.tol
 * (-1 while walking) and the point's seconds so far. */
typedef void (*fol_tissue_progress_fn)(void *ctx, int steps, double t_lo, double t_hi, int steps_left,
                                       double seconds);
/* fol_tissue_onset reporting its progress to fn (for a 3-D point of minutes). */
FOL_API int fol_tissue_onset_progress(const fol_tissue_params *p, fol_tissue_progress_fn fn, void *ctx,
                                      fol_tissue_result *out, fol_error *err);

/* ---- the reduced model (no PETSc) ------------------------------------------------- */

/* The onset of the flat box one Fourier mode at a time (along the path's loading or a given
 * growth tissue.g1; the cylinder: its axisymmetric prestate by Newton, one arc wave at a
 * time in the cross-section (dim 2), arc and axial waves in the segment (dim 3),
 * src/tissue/tissue_reduced_ring.c):
 * for each reference wave vector (k1, k2) the through-thickness problem on
 * the X3 space of the cell of p (degree, nf, ns, depth, interface, integration, nu as the
 * cell's), minimised over the wave vector by the stability stage's search with its snap
 * and tie rule.  Fills eps_xx, eps_yy, g, the bracket t_lo, t_hi = t (1 -+ tol) with its
 * smallest eigenvalues eig_lo > 0 > eig_hi, kh, rho_h (film's stress-free configuration),
 * mode, tie, the *_analytic fields, el_z, dofs (unknowns), evals, seconds, model; no cell
 * fields (el_x, kh_cell, wave_m, history).  Any dim and eps_ratio in [0, 1e3]; dim only
 * picks the cell whose X3 mesh is copied (its substrate depth). */
FOL_API int fol_tissue_reduced_onset(const fol_tissue_params *p, fol_tissue_result *out, fol_error *err);

/* The model that answers the onset of p (tissue.model): FOL_TISSUE_MODEL_REDUCED or _CELL.
 * auto: the reduced model for an onset alone (post = 0), the cell for post-buckling (it
 * needs the field).  FOL_EINPUT (negative return, message in err) for tissue.model =
 * reduced with post-buckling. */
FOL_API int fol_tissue_model_for(const fol_tissue_params *p, int post, fol_error *err);

/* The onset of p by the model fol_tissue_model_for(p, 0) picks (out->model says which). */
FOL_API int fol_tissue_onset_auto(const fol_tissue_params *p, fol_tissue_result *out, fol_error *err);

/* "auto", "reduced", "cell"; "unknown" otherwise. */
FOL_API const char *fol_tissue_model_name(int model);

/* The critical load of the fixed reference wave vector (k1, k2) h (not both 0) along p's
 * path: the strains at which its stiffness first becomes singular. */
FOL_API int fol_tissue_reduced_critical(const fol_tissue_params *p, double k1, double k2, double *eps_xx,
                                        double *eps_yy, fol_error *err);

/* ---- post-buckling (Fig 9d): continuation through the onset ------------------------- */

/* One continuation step. */
typedef struct fol_tissue_post_step {
    double t;          /* load parameter (the onset's t: eps_xx or 1 - 1/g1) */
    double factor;     /* t / t_c, t_c the middle of the onset bracket */
    double g[3];       /* growth of the growing layers */
    double amplitude;  /* wrinkle amplitude: (max - min) / 2 of the top surface's normal
                        * displacement over the cell, in h (the fundamental state's top
                        * is uniform along X1 / theta, so this is the buckled part) */
    int newton_its;    /* Newton iterations of this step (sub-steps included) */
    int n_neg;         /* negative eigenvalues of the tangent at the converged state (on
                        * the buckled branch 1 can be the wave's phase mode, a translation
                        * along the periodic cell: doc/tissue.md) */
    double alignment;  /* f.u / (|f| |u|) with f the imperfection force: > 0 on the
                        * branch the imperfection selects, < 0 on the complementary one
                        * (the wave shifted by half a wavelength) */
} fol_tissue_post_step;

/* The state of one step for frames (rank 0 only; arrays valid during the call).  In
 * plane strain (d = 2) the layout is (X1, X3) and n2 = s2 = 1; in 3-D (d = 3) every array
 * has the X2 (axis) index between X1 and X3 and three components (X1, X2, X3). */
typedef struct fol_tissue_frame {
    int d;               /* components of coef and of the positions: 2 or 3 */
    int n1, n2, n3;      /* control points along X1 / the arc and X2 / the axis (periodic: not
                          * repeated) and X3 */
    const double *coef;  /* displacement coefficients coef[((k n2 + j) n1 + i) d + c]: (u1, (u2,)
                          * u3) for the box, (u_theta, (u_axis,) u_r) for the cylinder */
    int s1, s2, s3;      /* sample grid: 2 points per element each way, both ends included */
    const double *X, *x; /* reference and deformed positions of the samples, (X1, (X2,) X3) at
                          * [((k s2 + j) s1 + i) d + c] (the box: x = Fbar X + u) */
} fol_tissue_frame;

/* Called after each step; a non-zero return stops the continuation with that code. */
typedef int (*fol_tissue_frame_fn)(void *ctx, const fol_tissue_post_step *step, const fol_tissue_frame *frame,
                                   fol_error *err);

/* Post-buckling of a cell (box or cylinder, plane strain or 3-D): the onset (*onset, as
 * fol_tissue_onset), then nsteps (>= 2) load steps t = t_c (from .. to) (e.g. 0.9 ..
 * 1.2), starting from the fundamental state at from t_c with an imperfection: the
 * constant force that deflects that state by `amplitude` (in h; 5e-3 keeps the path
 * stable, see doc/tissue.md) in the shape of the critical mode.  p->post_control =
 * FOL_TISSUE_POST_LOAD: Newton (full steps) at each load from the secant predictor; a
 * step that fails, or whose amplitude falls (back on the fundamental branch), is halved
 * up to 4 times.  FOL_TISSUE_POST_AMPLITUDE: each step prescribes the mode's projection
 * (its amplitude in h), Newton on the bordered system solves for the state and the load
 * (steps[k].t), the targets spaced evenly up to an estimate of the amplitude at to t_c
 * and the last step on to t_c; a failed step is halved up to 4 times.  steps[0..nsteps)
 * filled; frame (may
 * be NULL) called on rank 0 after each step, every rank calls this function.
 * FOL_ENUMERIC when a step fails (steps before it are filled, the rest zero). */
FOL_API int fol_tissue_postbuckle(const fol_tissue_params *p, double from, double to, int nsteps, double amplitude,
                                  fol_tissue_result *onset, fol_tissue_post_step *steps, fol_tissue_frame_fn frame,
                                  void *ctx, fol_error *err);
/* The same, and (field non-NULL) the onset's control net as fol_tissue_onset_field gives
 * it (the state at t_hi and the mode, before the continuation); zeroed on failure. */
FOL_API int fol_tissue_postbuckle_field(const fol_tissue_params *p, double from, double to, int nsteps,
                                        double amplitude, fol_tissue_result *onset, fol_tissue_field *field,
                                        fol_tissue_post_step *steps, fol_tissue_frame_fn frame, void *ctx,
                                        fol_error *err);

#endif
