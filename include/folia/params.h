/* folia: the parameters of every stage, in SI units.
 *
 * These structs are plain values: a scene fills them (src/params/scene.c, through the
 * parameter table of src/params/param_table.c, the single place that documents name,
 * unit, default and range of each field), and library code reads them.  Library entry
 * points take the sub-struct they need, so a module never sees parameters it does not
 * use. */
#ifndef FOLIA_PARAMS_H
#define FOLIA_PARAMS_H

#include <stdint.h>

#define FOL_MAX_LIST 64

/* Peridynamic cell mechanics, appendix A.1, Table 1. */
typedef struct fol_mech_params {
    double E;       /* Young's modulus [Pa] (1 kPa) */
    double nu;      /* Poisson ratio (0.45) */
    double r0;      /* initial cell radius [m] (10 um) */
    double delta0;  /* horizon factor of eqn 20 (1.05) */
    double s_max;   /* bond-breaking stretch of eqn 27 (1.15) */
} fol_mech_params;

enum fol_on_cap { FOL_CAP_WARN = 0, FOL_CAP_ERROR = 1 };

/* The stiffness bounds of fol_peri_stiffness (the relaxation's fictitious masses).
 * BONDS: bond by bond, every term in absolute value.  TANGENT: the Gershgorin row sums of
 * the tangent d F / d y assembled state by state, with the terms of one state (one centre
 * node and its bonds) summed with their signs before the absolute value is taken; an upper
 * bound of the true row sums still (states are added in absolute value), 2 to 4 times
 * below BONDS inside a clone, where a state's bonds point every way and cancel
 * (doc/performance.md). */
enum fol_masses { FOL_MASSES_BONDS = 0, FOL_MASSES_TANGENT = 1 };

/* Which bonds may join a horizon during a relaxation (the sticky flags of src/cells/peri.h):
 * any that enters it, only pairs in contact (distance below xi), or none. */
enum fol_joins { FOL_JOINS_HORIZON = 0, FOL_JOINS_CONTACT = 1, FOL_JOINS_NONE = 2 };

/* How a clone reaches equilibrium (src/cells/relax.c): the overdamped motion of the cells
 * (the model), or the paper's adaptive dynamic relaxation (for reproducing it). */
enum fol_dynamics { FOL_DYNAMICS_OVERDAMPED = 0, FOL_DYNAMICS_ADR = 1 };
/* What integrates the overdamped motion: Runge-Kutta-Chebyshev with step control (the
 * default), or explicit Euler at the stability bound (the independent reference). */
enum fol_integrator { FOL_INTEGRATOR_RKC = 0, FOL_INTEGRATOR_EULER = 1 };

/* The relaxation of a clone to the equilibrium of eqn 23. */
typedef struct fol_relax_params {
    int dynamics;      /* enum fol_dynamics */
    int integrator;    /* enum fol_integrator (overdamped) */
    double path_tol;   /* overdamped: local error of a step over the step's largest move */
    int calm_steps;    /* overdamped: settle once this many accepted steps passed without a
                        * bond joining, at a residual below 1 (0: only below path_tol) */
    double tol;        /* stop when max_j |F_j| / (E r0^2) < tol (dimensionless residual) */
    int max_iter;      /* iteration cap per relaxation */
    int on_cap;        /* enum fol_on_cap */
    double skin;       /* neighbour-list skin, in units of r0 */
    double damping;    /* adr: scale s of the adaptive damping c = s 2 sqrt(u^T K u / u^T u), (0, 1] */
    double max_move;   /* a larger move of one cell in one relaxation flags the clone [r0] */
    double growth_tol; /* tol of the growth substep's relaxation when a division follows in
                        * the same step (<= tol: tol) */
    double stop_share; /* a relaxation also stops with at most this share of the cells at or
                        * above tol when none is at stop_ceiling tol (0: every cell below tol) */
    double stop_ceiling;
    int masses;        /* enum fol_masses: the stiffness bound (adr: the fictitious masses;
                        * overdamped: the step's stability bound) */
    int joins;         /* enum fol_joins: bonds that may join a horizon during a relaxation */
    int refresh;       /* after a converged relaxation whose bonds differ from eqn 21's at its
                        * final positions, relax again from those, at most this often (0: off) */
    /* How to compute, not what (not a scene parameter, in no hash or result): */
    int kernel;        /* force kernel, FOL_KERNEL_* of folia/kernel.h; 0 (auto): the best this
                        * CPU runs.  Every kernel gives bitwise the same results. */
} fol_relax_params;

enum fol_sampler { FOL_VMF_WOOD = 0, FOL_VMF_INVERSE = 1 };
enum fol_initial { FOL_INIT_SINGLE = 0, FOL_INIT_BLOCK = 1 };

/* Growth, division and the clone runs (section 2.1). */
typedef struct fol_cells_params {
    int initial;                  /* enum fol_initial */
    int block_n;                  /* n of the n x n x n initial block */
    double r_mean, r_std, r_min;  /* growth-rate distribution of eqn 2 */
    double mu[3];                 /* vMF mean direction (unit vector) */
    int sampler;                  /* enum fol_sampler */
    double kappa[FOL_MAX_LIST];   /* vMF concentrations, one clone set per value */
    int n_kappa;
    int clones;                   /* clones per kappa */
    long stop_cells;              /* stop at this many cells (0: off) */
    double stop_factor;           /* stop at this multiple of the initial count (0: off) */
    int max_steps;                /* step cap */
    int equal_initial;            /* 1: initial cells all start at g = 0, not eqn 1 (synchrony tests; 0 = paper) */
} fol_cells_params;

/* Fit of the growth deformation gradient (section 2.2). */
typedef struct fol_fit_params {
    int every;        /* compute F every this many steps (1 = every step) */
    int keep_flagged; /* 1: clones with quality flags stay in the F statistics */
} fol_fit_params;

enum fol_load_path { FOL_PATH_ETA = 0, FOL_PATH_RATIO = 1, FOL_PATH_CURVE = 2, FOL_PATH_FIT = 3 };

/* Film/substrate wrinkling onset (section 2.3, appendix A.2). */
typedef struct fol_stab_params {
    double mu_ratio;   /* mu_f / mu_s */
    int path;          /* enum fol_load_path */
    double eta;        /* fixed transverse stretch for path = eta */
    double eps_ratio;  /* c in eps_yy = c eps_xx for path = ratio */
    int points;        /* points on the onset curve for path = curve */
    double root_tol;   /* relative tolerance of the onset root in eps */
    double min_tol;    /* relative tolerance of the wave-vector minimisation */
    int grid;          /* coarse bracketing grid per wave-vector axis */
} fol_stab_params;

/* What a run writes. */
typedef struct fol_output_params {
    int series;             /* per-step series (cell count, Delta CN, relaxation) */
    int frame_every;        /* write a cell frame every this many steps (0: none) */
    int final_frame;        /* write the final state as a frame */
    double checkpoint_min;  /* checkpoint interval [min] (0: never) */
} fol_output_params;

/* Division-plane statistics of the vMF distribution (Fig 4), for each cells.kappa. */
typedef struct fol_planes_params {
    long samples;     /* directions drawn per kappa */
    int bins;         /* histogram bins over [0, 90] degrees */
} fol_planes_params;

/* The numerical tissue model (folia/tissue.h): one onset point's parameters. */
enum fol_tissue_loading { FOL_TISSUE_COMPRESSION = 0, FOL_TISSUE_FILM_GROWTH = 1, FOL_TISSUE_BILAYER_GROWTH = 2 };
enum fol_tissue_integration { FOL_TISSUE_SRI = 0, FOL_TISSUE_FULL = 1 };
enum fol_tissue_newton_pc { FOL_TISSUE_PC_LAGGED = 0, FOL_TISSUE_PC_FRESH = 1 };
enum fol_tissue_geometry { FOL_TISSUE_BOX = 0, FOL_TISSUE_CYLINDER = 1 };
/* the post-buckling continuation's control: the load prescribed per step, or the mode's
 * amplitude (the load an unknown: passes load limit points, cannot fall back onto the
 * fundamental branch) */
enum fol_tissue_post_control { FOL_TISSUE_POST_LOAD = 0, FOL_TISSUE_POST_AMPLITUDE = 1 };

typedef struct fol_tissue_params {
    double mu_ratio;   /* mu_f / mu_s, >= 1 */
    int path;          /* FOL_PATH_ETA or FOL_PATH_RATIO */
    double path_value; /* eta in (0, 1] or eps_ratio >= 0 */
    int loading;       /* enum fol_tissue_loading */
    int e3_growth;     /* 1: the growing layers also grow along X3 */
    /* tissue.KEY settings (fol_tissue_set): */
    int dim;           /* 2 (plane strain) */
    int degree;        /* B-spline degree */
    int nx;            /* elements per wavelength along X1 */
    int nf;            /* elements through the film thickness */
    int ns;            /* elements through the substrate (graded towards the bottom) */
    double depth;      /* substrate depth in wavelengths (at least 10 h) */
    double kh;         /* cell wavenumber k h; 0: from the analytical onset */
    int waves;         /* wavelengths in the cell */
    double shrink;     /* reference cell width times (1 - shrink) (growth on a pre-shrunk cell) */
    double nu;         /* Poisson ratio of both layers (bulk modulus) */
    int integration;   /* enum fol_tissue_integration */
    int interface_c0;  /* 1: a C0 knot at the film/substrate interface */
    double tol;        /* relative width of the final load bracket */
    int blas_threads;  /* OpenMP threads of the BLAS in MUMPS / SLEPc, per MPI rank */
    int newton_pc;     /* enum fol_tissue_newton_pc */
    /* Fig 9d (tissue.geometry = cylinder; dim 2: the cross-section, 3: the segment,
     * periodic along the axis): the cell wrapped onto a cylinder whose axis is X2, the
     * film the outer layer, the core clamped at its inner radius (src/tissue/tissue_curved.h,
     * doc/tissue.md) */
    int geometry;      /* enum fol_tissue_geometry */
    double radius;     /* outer radius in h */
    double angle;      /* opening angle of the sector (radians, periodic: cyclic symmetry;
                        * 2 pi (up to 6.2832) the full ring); 0: `waves` wavelengths along
                        * the film's mid-surface */
    /* a given growth F^g = diag(g1, g2, g3) of the growing layers (the fit's mean F^g),
     * in the layer's local frame (e_theta or X1, the cylinder axis or X2, e_r or X3);
     * g1 = 0: the path's growth.  Given, the load follows g1(t) = 1/(1 - t) and
     * g_i(t) = g_i^s with s = ln g1(t) / ln g1, so t = 1 - 1/g1 is the given F^g. */
    double g1, g2, g3;
    int post_control;  /* enum fol_tissue_post_control (fol_tissue_postbuckle only) */
    int model;         /* enum fol_tissue_model: which model answers an onset */
} fol_tissue_params;

/* The model of an onset (tissue.model): auto takes the reduced model (one Fourier mode at
 * a time, src/tissue/tissue_reduced.c) for an onset alone and the cell (tissue_cell.h)
 * where a point needs the field (post-buckling); reduced and cell force one. */
enum fol_tissue_model { FOL_TISSUE_MODEL_AUTO = 0, FOL_TISSUE_MODEL_REDUCED = 1, FOL_TISSUE_MODEL_CELL = 2 };

enum fol_tissue_growth { FOL_TISSUE_GROWTH_PATH = 0, FOL_TISSUE_GROWTH_FIT = 1 };

/* The tissue stage (section 2.3, Fig 8): numerical onset points of the bilayer, one per
 * loading (or Fig 8 case) and path value, or one per kappa of the fit (growth = fit). */
typedef struct fol_tissue_stage_params {
    fol_tissue_params cell;          /* mu_ratio, path, loading, e3_growth and the mesh and
                                      * solver settings; path_value and g1, g2, g3 are set
                                      * per point */
    double etas[FOL_MAX_LIST];       /* path = eta: the values of eta */
    int n_etas;
    double eps_ratios[FOL_MAX_LIST]; /* path = ratio: the values of eps_yy / eps_xx */
    int n_eps_ratios;
    double cases[FOL_MAX_LIST];      /* Fig 8 cases 0-4 (0: compression); 0 entries: loading */
    int n_cases;
    int growth;                      /* enum fol_tissue_growth */
    /* post-buckling of each point (fol_tissue_postbuckle; plane strain or 3-D): */
    int post_steps;                  /* 0: none; >= 2: load steps from post_from to post_to t_c */
    double post_from, post_to;       /* the continuation's first and last load, times the onset's */
    double post_amplitude;           /* the imperfection, in h */
} fol_tissue_stage_params;

enum fol_stage { FOL_STAGE_CELLS = 1, FOL_STAGE_FIT = 2, FOL_STAGE_STABILITY = 4, FOL_STAGE_PLANES = 8,
                 FOL_STAGE_TISSUE = 16 };

enum fol_accuracy { FOL_ACCURACY_DRAFT = 0, FOL_ACCURACY_PAPER = 1, FOL_ACCURACY_REFERENCE = 2 };

typedef struct fol_params {
    char name[128];      /* scene name */
    int accuracy;        /* enum fol_accuracy: the preset of the accuracy knobs */
    int stages;          /* bitwise OR of enum fol_stage */
    uint64_t seed;
    fol_mech_params mech;
    fol_relax_params relax;
    fol_cells_params cells;
    fol_fit_params fit;
    fol_stab_params stab;
    fol_planes_params planes;
    fol_tissue_stage_params tissue;
    fol_output_params out;
} fol_params;

#endif
