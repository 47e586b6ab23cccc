/* folia: scene files.  The table `params` below is the one place where every scene
 * parameter is named, typed, documented, defaulted and range-checked. */
#include "folia/scene.h"
#include "core/hash.h"

#include "folia/tissue_params.h"

#include "params/tissue_points.h"

#include <ctype.h>
#include <errno.h>
#include <ini.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

enum ptype { T_NUM, T_INT, T_LONG, T_U64, T_BOOL, T_CHOICE, T_LIST, T_VEC3, T_STAGES, T_STRING };

typedef struct param {
    const char *section, *key;
    enum ptype type;
    const char *unit;   /* unit in scene files */
    double scale;       /* scene value * scale = SI value stored in fol_params */
    const char *def;    /* default, in scene syntax; NULL: required or "not set" */
    double lo, hi;      /* allowed range in scene units (numbers, integers, lists) */
    int open_lo, open_hi;
    const char *choices;/* "a|b|c" for T_CHOICE and T_STAGES */
    size_t off;         /* offset of the value in fol_params */
    size_t count_off;   /* T_LIST: offset of the int element count */
    int max_len;        /* T_LIST: maximum length; T_STRING: buffer size */
    int required;       /* 1: the scene must set it */
    const char *doc;
    int role;           /* enum prole */
    int cell;           /* 1: a tissue.KEY setting of the cell (also the tissue command's --set) */
} param;

/* What a parameter does to a checkpointed run.  TRAJ: it shapes a clone's trajectory, so
 * it enters the clone checkpoint's hash (fol_params_trajectory_hash) and must match on
 * resume.  RUN (the default): it must match on resume (the result would mix two scenes)
 * but no clone depends on it.  RESUMABLE: a resumed run may change it (when to stop,
 * how often to checkpoint). */
enum prole { RUN = 0, TRAJ = 1, RESUMABLE = 2 };

#define OFF(f) offsetof(fol_params, f)
/* The last arguments are the doc text and, optionally, the role (RUN when left out). */
#define DOC_ROLE(doc, role, ...) doc, role
#define NUM(s, k, u, sc, d, lo, hi, ol, oh, f, ...) \
    {s, k, T_NUM, u, sc, d, lo, hi, ol, oh, NULL, OFF(f), 0, 0, 0, DOC_ROLE(__VA_ARGS__, RUN, 0), 0}
#define INT(s, k, d, lo, hi, f, ...) \
    {s, k, T_INT, "", 1, d, lo, hi, 0, 0, NULL, OFF(f), 0, 0, 0, DOC_ROLE(__VA_ARGS__, RUN, 0), 0}
#define CHOICE(s, k, d, ch, f, ...) \
    {s, k, T_CHOICE, "", 1, d, 0, 0, 0, 0, ch, OFF(f), 0, 0, 0, DOC_ROLE(__VA_ARGS__, RUN, 0), 0}
#define BOOL(s, k, d, f, ...) \
    {s, k, T_BOOL, "", 1, d, 0, 1, 0, 0, NULL, OFF(f), 0, 0, 0, DOC_ROLE(__VA_ARGS__, RUN, 0), 0}

/* the tissue cell's mesh and solver settings (fol_tissue_params) */
#define TNUM(k, d, lo, hi, f, doc) {"tissue", k, T_NUM, "", 1, d, lo, hi, 0, 0, NULL, OFF(tissue.cell.f), 0, 0, 0, doc, RUN, 1}
#define TINT(k, d, lo, hi, f, doc) {"tissue", k, T_INT, "", 1, d, lo, hi, 0, 0, NULL, OFF(tissue.cell.f), 0, 0, 0, doc, RUN, 1}
#define TCHOICE(k, d, ch, f, doc) {"tissue", k, T_CHOICE, "", 1, d, 0, 0, 0, 0, ch, OFF(tissue.cell.f), 0, 0, 0, doc, RUN, 1}
#define TLIST(k, d, lo, hi, ol, f, doc) \
    {"tissue", k, T_LIST, "", 1, d, lo, hi, ol, 0, NULL, OFF(tissue.f), OFF(tissue.n_##f), FOL_MAX_LIST, 0, doc, RUN, 0}

static const param params[] = {
    {"scene", "name", T_STRING, "", 1, "", 0, 0, 0, 0, NULL, OFF(name), 0, 128, 0,
     "name of the scene (default: the file's base name)", RUN, 0},
    {"scene", "stages", T_STAGES, "", 1, NULL, 0, 0, 0, 0, "cells|fit|stability|planes|tissue", OFF(stages), 0, 0, 1,
     "stages to run, comma separated: cells (clone growth), fit (growth gradient F), stability (wrinkling onset), planes (Fig 4 division-plane statistics), tissue (numerical bilayer onset)", TRAJ, 0},
    CHOICE("scene", "accuracy", "paper", "draft|paper|reference", accuracy,
           "accuracy preset: sets every accuracy knob not set explicitly (see the preset table)"),
    {"scene", "seed", T_U64, "", 1, "1", 0, 18446744073709551615.0, 0, 0, NULL, OFF(seed), 0, 0, 0,
     "seed from which every random stream of the run derives", TRAJ, 0},

    NUM("mechanics", "E", "kPa", 1e3, "1", 0, 1e6, 1, 0, mech.E, "Young's modulus of a cell (Table 1)", TRAJ),
    NUM("mechanics", "nu", "", 1, "0.45", 0, 0.499, 0, 0, mech.nu,
        "Poisson ratio (Table 1); below 0.5 (K finite), not negative (auxetic cells collapse onto each other)", TRAJ),
    NUM("mechanics", "r0", "um", 1e-6, "10", 1e-3, 1e4, 0, 0, mech.r0, "initial cell radius r0 (Table 1, eqns 20, 25)", TRAJ),
    NUM("mechanics", "delta0", "", 1, "1.05", 1, 2, 1, 0, mech.delta0, "horizon factor delta0 of eqn 20 (Table 1)", TRAJ),
    NUM("mechanics", "s_max", "", 1, "1.15", 0, 10, 1, 0, mech.s_max, "bond-breaking stretch s_max of eqn 27 (Table 1)", TRAJ),

    NUM("relax", "tol", "", 1, "1e-4", 1e-14, 1, 0, 0, relax.tol,
        "stop relaxing when max_j |F_j| / (E r0^2) falls below this (dimensionless residual)", TRAJ),
    INT("relax", "max_iter", "20000", 1, 1e8, relax.max_iter, "iteration cap of one relaxation", TRAJ),
    CHOICE("relax", "on_cap", "warn", "warn|error", relax.on_cap,
           "what reaching max_iter does: warn (recorded in the results) or error (stops the run)", TRAJ),
    NUM("relax", "skin", "r0", 1, "0.5", 0, 2, 1, 0, relax.skin,
        "neighbour-list skin in units of r0 (lists rebuilt when the two largest moves add up to it)", TRAJ),
    NUM("relax", "max_move", "r0", 1, "4", 0, 1e6, 1, 0, relax.max_move,
        "a relaxation that moves a cell farther than this flags its clone (doc/validity.md: "
        "at most 2.2 r0 in the figure scenes, ejected cells moved 14 to 160 r0)"),
    NUM("relax", "growth_tol", "", 1, "1e-2", 0, 1, 0, 0, relax.growth_tol,
        "residual tolerance of the growth substep's relaxation when a division follows in the same "
        "step (below relax.tol: relax.tol); the division substep still relaxes to relax.tol "
        "(doc/performance.md)", TRAJ),
    NUM("relax", "stop_share", "", 1, "0", 0, 0.01, 0, 0, relax.stop_share,
        "a relaxation may also stop while at most this share of the cells is at or above relax.tol, "
        "if none is at stop_ceiling x relax.tol (0: every cell below relax.tol)", TRAJ),
    NUM("relax", "stop_ceiling", "", 1, "10", 1, 1e3, 0, 0, relax.stop_ceiling,
        "with stop_share: the residual no cell may reach at the stop, in units of relax.tol", TRAJ),
    CHOICE("relax", "masses", "bonds", "bonds|tangent", relax.masses,
           "fictitious masses of the relaxation: bonds (every bond's stiffness in absolute value) or "
           "tangent (the tangent's row sums state by state, 2-4x smaller inside a clone: larger "
           "pseudo-time steps; doc/performance.md)", TRAJ),
    CHOICE("relax", "joins", "horizon", "horizon|contact|none", relax.joins,
           "bonds that may join a horizon during a relaxation (each starts from eqn 21's horizons): "
           "horizon (any pair entering it), contact (only a pair closer than its stretch-free "
           "distance xi) or none; under each the statistics depend on the masses and the damping "
           "(doc/validity.md)", TRAJ),
    INT("relax", "refresh", "0", 0, 100, relax.refresh,
        "relax again from eqn 21's horizons at the relaxed positions while the bonds differ from "
        "them, at most this often (0: never; on grown clones it does not reach a fixed point: "
        "doc/validity.md)", TRAJ),
    NUM("relax", "damping", "", 1, "0.5", 0, 1, 1, 0, relax.damping,
        "scale s of the adaptive damping c = s 2 sqrt(u^T K u / u^T u); 1 is Kilic & Madenci's, "
        "which overdamps the slowest modes (doc/performance.md)", TRAJ),

    CHOICE("cells", "initial", "single", "single|block", cells.initial,
           "initial clone: one cell, or a block_n^3 block on a cubic lattice of spacing 2 r0", TRAJ),
    INT("cells", "block_n", "3", 1, 100, cells.block_n, "edge of the initial block (3: the 27 cells of Figs 6-7)", TRAJ),
    NUM("cells", "r_mean", "", 1, "0.01", 1e-6, 0.26, 0, 0, cells.r_mean, "mean growth rate per step (eqn 2)", TRAJ),
    NUM("cells", "r_std", "", 1, "0.005", 0, 1, 0, 0, cells.r_std, "standard deviation of the growth rate (eqn 2)", TRAJ),
    NUM("cells", "r_min", "", 1, "0.001", 1e-6, 0.26, 0, 0, cells.r_min, "smallest growth rate; lower draws are clamped (eqn 2)", TRAJ),
    {"cells", "mu", T_VEC3, "", 1, "1, 0, 0", -1e6, 1e6, 0, 0, NULL, OFF(cells.mu), 0, 3, 0,
     "mean division direction of the von Mises-Fisher distribution (eqn 5); any length, normalised when sampling", TRAJ, 0},
    CHOICE("cells", "sampler", "wood", "wood|inverse", cells.sampler,
           "vMF sampler: wood (Ulrich-Wood, as the paper) or inverse (exact inverse CDF)", TRAJ),
    {"cells", "kappa", T_LIST, "", 1, "2", 0, 1e8, 0, 0, NULL, OFF(cells.kappa), OFF(cells.n_kappa),
     FOL_MAX_LIST, 0, "vMF concentration(s) kappa (eqn 5); one set of clones per value", TRAJ, 0},
    BOOL("cells", "equal_initial", "false", cells.equal_initial,
         "start every initial cell at g = 0 instead of eqn 1's U(0, g_max) (with r_std = 0: synchronous growth)", TRAJ),
    INT("cells", "clones", "1", 1, 1e6, cells.clones, "clones per kappa (an ensemble when > 1)"),
    {"cells", "stop_cells", T_LONG, "", 1, "0", 0, 1e9, 0, 0, NULL, OFF(cells.stop_cells), 0, 0, 0,
     "stop a clone at this many cells (0: off)", RESUMABLE, 0},
    NUM("cells", "stop_factor", "", 1, "2", 0, 1e9, 0, 0, cells.stop_factor,
        "stop a clone at this multiple of its initial cell count (0: off; 2 = doubling)", RESUMABLE),
    INT("cells", "max_steps", "100000", 1, 1e8, cells.max_steps, "step cap of a clone", RESUMABLE),

    INT("fit", "every", "1", 1, 1e6, fit.every, "fit F (eqn 8) every this many steps", TRAJ),
    BOOL("fit", "keep_flagged", "false", fit.keep_flagged,
         "keep clones with a quality flag (detached cell, capped relaxation, too large a move, "
         "lost marker) in the F statistics; by default they are left out and counted"),

    NUM("stability", "mu_ratio", "", 1, "10", 1, 1e6, 0, 0, stab.mu_ratio, "film/substrate shear modulus ratio mu_f/mu_s"),
    CHOICE("stability", "path", "curve", "eta|ratio|curve|fit", stab.path,
           "loading: fixed eta, proportional eps_yy = c eps_xx, the whole onset curve, or c from the fit stage"),
    NUM("stability", "eta", "", 1, NULL, 0, 1, 1, 0, stab.eta, "fixed stretch along X2 (path = eta; required there)"),
    NUM("stability", "eps_ratio", "", 1, NULL, 0, 1e6, 0, 0, stab.eps_ratio,
        "c = eps_yy/eps_xx of a proportional path (path = ratio; required there)"),
    INT("stability", "points", "121", 2, 100000, stab.points, "points on the onset curve (path = curve)"),
    NUM("stability", "root_tol", "", 1, "1e-10", 1e-15, 0.1, 1, 1, stab.root_tol, "relative tolerance of the onset root in eps"),
    NUM("stability", "min_tol", "", 1, "1e-5", 1e-15, 0.1, 1, 1, stab.min_tol, "relative tolerance of the wave-vector minimisation"),
    INT("stability", "grid", "8", 3, 200, stab.grid, "coarse grid points per wave-vector axis used to bracket the minimum"),

    {"planes", "samples", T_LONG, "", 1, "100000", 1, 1e10, 0, 0, NULL, OFF(planes.samples), 0, 0, 0,
     "vMF directions drawn per kappa for the division-plane statistics (planes stage)", RUN, 0},
    INT("planes", "bins", "90", 1, 360, planes.bins, "histogram bins of the division-plane angle over [0, 90] degrees"),

    NUM("tissue", "mu_ratio", "", 1, "10", 1, 1e4, 0, 0, tissue.cell.mu_ratio, "mu_f / mu_s of the numerical bilayer (tissue stage)"),
    CHOICE("tissue", "loading", "compression", "compression|film-growth|bilayer-growth", tissue.cell.loading,
           "compression through the boundary, growth of the film, or of film and substrate (doc/tissue.md)"),
    BOOL("tissue", "e3_growth", "false", tissue.cell.e3_growth, "the growing layers also grow along X3, g3 = sqrt(g1 g2)"),
    TLIST("cases", NULL, 0, 4, 0, cases,
          "Fig 8 cases (they override loading and e3_growth), one set of points each: 0 compression, 1 film growth with e3 growth, 2 without, 3 film and substrate with, 4 without"),
    CHOICE("tissue", "path", "eta", "eta|ratio", tissue.cell.path,
           "load path of the points: eps_yy = 1 - eta held (etas), or eps_yy = c eps_xx (eps_ratios)"),
    TLIST("etas", NULL, 0, 1, 1, etas, "path = eta: one point per value, in (0, 1] (required there)"),
    TLIST("eps_ratios", NULL, 0, 1e3, 0, eps_ratios,
          "path = ratio: one point per c = eps_yy/eps_xx ([0, 1] in plane strain; required there)"),
    CHOICE("tissue", "growth", "path", "path|fit", tissue.growth,
           "path: the loading along the path; fit: the fit's mean final F as the given growth g1, g2, g3 (reached at t = 1 - 1/g1), one point per kappa"),
    INT("tissue", "post_steps", "0", 0, 1000, tissue.post_steps,
        "post-buckling: 0 none, >= 2 load steps from post_from to post_to times the onset load, per point (plane strain or 3-D; Fig 9d)"),
    NUM("tissue", "post_from", "", 1, "0.9", 0, 10, 1, 0, tissue.post_from, "post-buckling: the first load, times the onset's"),
    NUM("tissue", "post_to", "", 1, "1.2", 0, 10, 1, 0, tissue.post_to, "post-buckling: the last load, times the onset's (> post_from)"),
    NUM("tissue", "post_amplitude", "", 1, "5e-3", 0, 1, 1, 0, tissue.post_amplitude,
        "post-buckling: the imperfection in the critical mode's shape, in h (5e-3 keeps the path stable; doc/tissue.md)"),
    TINT("dim", "2", 2, 3, dim, "2: plane strain in (X1, X3), wrinkles along X1; 3: the periodic cell, every mode"),
    TINT("degree", "2", 2, 3, degree, "B-spline degree"),
    TINT("nx", "24", 4, 1024, nx, "elements per wavelength along X1"),
    TINT("nf", "3", 1, 64, nf, "elements through the film thickness h"),
    TINT("ns", "24", 2, 1024, ns, "elements through the substrate, graded from the film's size"),
    TNUM("depth", "2", 0.25, 100, depth, "substrate depth in wavelengths (at least 10 h)"),
    TNUM("kh", "0", 0, 100, kh, "cell wavenumber k h; 0: the analytical critical kh (0.25 when that is < 0.01, the Biot limit)"),
    TINT("waves", "1", 1, 64, waves, "wavelengths across the cell"),
    TNUM("shrink", "0", 0, 0.9, shrink,
         "the reference cell is (1 - shrink) times one wavelength per wave (growth on a pre-shrunk cell)"),
    TNUM("nu", "0.4999", 0.3, 0.49999, nu, "Poisson ratio of film and substrate (the analytical model is incompressible)"),
    TCHOICE("integration", "sri", "sri|full", integration,
            "sri: bulk term on the reduced Gauss rule (p points); full: p + 1 points (locks)"),
    TCHOICE("interface", "c0", "c1|c0", interface_c0, "continuity of the basis at the film/substrate interface"),
    TCHOICE("newton_pc", "lagged", "lagged|fresh", newton_pc,
            "Newton's linear solve: GMRES preconditioned by the last inertia factor (lagged) or a new LDL^T per iteration (fresh)"),
    TINT("blas_threads", "1", 1, 256, blas_threads, "OpenMP threads of the BLAS inside MUMPS and SLEPc (per MPI rank)"),
    TNUM("tol", "1e-4", 1e-9, 0.1, tol, "relative width of the final load bracket"),
    TCHOICE("geometry", "box", "box|cylinder", geometry,
            "box: the flat cell; cylinder: the cell wrapped onto a cylinder (axis X2), the film outside, the core clamped inside (growth loadings; Fig 9d)"),
    TNUM("radius", "50", 3, 1e6, radius, "cylinder: radius of the outer surface in h"),
    TNUM("angle", "0", 0, 6.2832, angle,
         "cylinder: opening angle of the periodic sector (radians; 2 pi .. 6.2832: the full ring); 0: `waves` wavelengths along the film's mid-surface"),
    TNUM("g1", "0", 0, 10, g1,
         "given growth F^g = diag(g1, g2, g3) of the growing layers in their local frame (g1 > 1; growth = fit sets it); 0: the path's growth"),
    TNUM("g2", "1", 0.1, 10, g2, "given growth along X2 (the cylinder's axis), with g1"),
    TNUM("g3", "1", 0.1, 10, g3, "given growth along X3 (e_r), with g1"),
    TCHOICE("post_control", "load", "load|amplitude", post_control,
            "post-buckling: each step prescribes the load, or the amplitude along the critical mode with the load solved for (cannot fall back onto the fundamental branch; doc/tissue.md)"),

    BOOL("output", "series", "true", out.series, "write per-step series (cell count, Delta CN, relaxation, F)"),
    INT("output", "frame_every", "0", 0, 1e8, out.frame_every, "write a cell frame every this many steps (0: none)"),
    BOOL("output", "final_frame", "true", out.final_frame, "write the final clone of each run as a frame"),
    NUM("output", "checkpoint_minutes", "min", 1, "5", 0, 1e6, 0, 0, out.checkpoint_min,
        "checkpoint interval of runs with the cells stage, and of the tissue stage between a point's load steps (0: only on SIGINT/SIGTERM)", RESUMABLE),
};

#define N_PARAMS (sizeof params / sizeof params[0])
/* Longest value text: a full list (FOL_MAX_LIST numbers of up to 24 characters). */
#define LIST_TEXT_MAX (FOL_MAX_LIST * 26 + 64)
/* Resolved lines are wrapped before this many characters (inih reads lines of < 200). */
#define WRAP_AT 150

/* Accuracy presets: the value of each accuracy knob under draft, paper and reference.
 * The paper column equals the knob's default above (a test checks it).  The measured
 * cost and error of each preset are in the README (bench/bench_tradeoff). */
static const struct preset {
    const char *section, *key;
    const char *value[3]; /* draft, paper, reference */
} presets[] = {
    {"relax", "tol", {"1e-3", "1e-4", "1e-7"}},
    {"relax", "growth_tol", {"1e-2", "1e-2", "0"}},
    {"stability", "root_tol", {"1e-8", "1e-10", "1e-13"}},
    {"stability", "min_tol", {"1e-3", "1e-5", "1e-8"}},
    {"stability", "grid", {"5", "8", "16"}},
};
#define N_PRESETS (sizeof presets / sizeof presets[0])

/* ---- small helpers --------------------------------------------------------------- */

static char *trim(char *s)
{
    while (isspace((unsigned char)*s))
        s++;
    char *e = s + strlen(s);
    while (e > s && isspace((unsigned char)e[-1]))
        *--e = '\0';
    return s;
}

static int edit_distance(const char *a, const char *b)
{
    size_t la = strlen(a), lb = strlen(b);
    if (la > 40 || lb > 40)
        return 99;
    int d[41][41];
    for (size_t i = 0; i <= la; i++)
        d[i][0] = (int)i;
    for (size_t j = 0; j <= lb; j++)
        d[0][j] = (int)j;
    for (size_t i = 1; i <= la; i++)
        for (size_t j = 1; j <= lb; j++) {
            int c = tolower((unsigned char)a[i - 1]) != tolower((unsigned char)b[j - 1]);
            int v = d[i - 1][j - 1] + c;
            if (d[i - 1][j] + 1 < v) v = d[i - 1][j] + 1;
            if (d[i][j - 1] + 1 < v) v = d[i][j - 1] + 1;
            d[i][j] = v;
        }
    return d[la][lb];
}

static int known_section(const char *s)
{
    for (size_t i = 0; i < N_PARAMS; i++)
        if (!strcmp(params[i].section, s))
            return 1;
    return 0;
}

static long find_param(const char *section, const char *key)
{
    for (size_t i = 0; i < N_PARAMS; i++)
        if (!strcmp(params[i].section, section) && !strcmp(params[i].key, key))
            return (long)i;
    return -1;
}

/* " (did you mean 'x'?)" for the closest candidate within edit distance 2, else "". */
static void suggest_section(const char *s, char *buf, size_t len)
{
    buf[0] = '\0';
    int best = 3;
    for (size_t i = 0; i < N_PARAMS; i++) {
        int d = edit_distance(s, params[i].section);
        if (d < best) {
            best = d;
            snprintf(buf, len, " (did you mean [%s]?)", params[i].section);
        }
    }
}

static void suggest_key(const char *section, const char *key, char *buf, size_t len)
{
    buf[0] = '\0';
    int best = 3;
    for (size_t i = 0; i < N_PARAMS; i++) {
        int d = edit_distance(key, params[i].key);
        int same = !strcmp(section, params[i].section);
        if (!same && d > 0)
            continue; /* other sections: only exact names ("tol lives in [relax]") */
        if (d < best || (d == best && same)) {
            best = d;
            snprintf(buf, len, " (did you mean [%s] %s?)", params[i].section, params[i].key);
        }
    }
}

/* "a|b|c" as "a, b, c" (bars would break the README's Markdown table). */
static void choice_list(const char *choices, char *buf, size_t len)
{
    size_t u = 0;
    for (const char *c = choices; *c && u + 3 < len; c++) {
        if (*c == '|') {
            buf[u++] = ',';
            buf[u++] = ' ';
        } else {
            buf[u++] = *c;
        }
    }
    buf[u] = '\0';
}

static void allowed_text(const param *q, char *buf, size_t len)
{
    const char *u = q->unit[0] ? " " : "";
    char ch[128] = "";
    if (q->choices)
        choice_list(q->choices, ch, sizeof ch);
    switch (q->type) {
    case T_NUM:
        snprintf(buf, len, "a finite number in %s%g, %g%s%s%s", q->open_lo ? "(" : "[", q->lo, q->hi,
                 q->open_hi ? ")" : "]", u, q->unit);
        break;
    case T_INT:
    case T_LONG:
        snprintf(buf, len, "an integer in [%.0f, %.0f]", q->lo, q->hi);
        break;
    case T_U64:
        snprintf(buf, len, "an integer in [0, 2^64 - 1]");
        break;
    case T_BOOL:
        snprintf(buf, len, "true or false");
        break;
    case T_CHOICE:
        snprintf(buf, len, "one of %s", ch);
        break;
    case T_STAGES:
        snprintf(buf, len, "a comma-separated list of %s", ch);
        break;
    case T_LIST:
        snprintf(buf, len, "1 to %d comma-separated numbers in %s%g, %g]", q->max_len, q->open_lo ? "(" : "[", q->lo, q->hi);
        break;
    case T_VEC3:
        snprintf(buf, len, "3 comma-separated finite numbers, not all zero");
        break;
    case T_STRING:
        snprintf(buf, len, "up to %d letters, digits or . _ + -", q->max_len - 1);
        break;
    }
}

/* Parse one finite number (whole token).  Returns 0 ok, -1 malformed, -2 NaN/inf. */
static int parse_number(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s)
        return -1;
    while (isspace((unsigned char)*end))
        end++;
    if (*end)
        return -1;
    if (!isfinite(v) || errno == ERANGE)
        return -2;
    *out = v;
    return 0;
}

static int in_range(const param *q, double v)
{
    if (q->open_lo ? !(v > q->lo) : !(v >= q->lo))
        return 0;
    if (q->open_hi ? !(v < q->hi) : !(v <= q->hi))
        return 0;
    return 1;
}

/* Index of word in "a|b|c", or -1. */
static int choice_index(const char *choices, const char *word)
{
    int idx = 0;
    const char *p = choices;
    size_t wl = strlen(word);
    while (*p) {
        const char *bar = strchr(p, '|');
        size_t l = bar ? (size_t)(bar - p) : strlen(p);
        if (l == wl && !strncmp(p, word, l))
            return idx;
        idx++;
        if (!bar)
            break;
        p = bar + 1;
    }
    return -1;
}

/* Split s at commas (and whitespace) into at most max tokens; returns count or -1. */
static int split_list(char *s, char **tok, int max)
{
    if (!*trim(s))
        return 0;
    int n = 0;
    for (char *t = s;;) {
        char *comma = strchr(t, ',');
        if (comma)
            *comma = '\0';
        char *item = trim(t);
        if (!*item)
            return -1;
        if (n == max)
            return max + 1;
        tok[n++] = item;
        if (!comma)
            return n;
        t = comma + 1;
    }
}

/* Set parameter q of p from text.  where = "file:line" for messages. */
/* The value parsers of set_value, one per type: each stores v at base and returns NULL,
 * or returns what is wrong with v (in `what` when it needs the element or value). */
typedef const char *(*value_parser)(const param *q, const char *v, char *base, char *what, size_t wlen);

static const char *parse_num(const param *q, const char *v, char *base, char *what, size_t wlen)
{
    (void)what, (void)wlen;
    double x;
    int rc = parse_number(v, &x);
    if (rc == -1) return "not a number";
    if (rc == -2) return "not finite";
    if (!in_range(q, x)) return "out of range";
    *(double *)base = x * q->scale;
    return NULL;
}

static const char *parse_integer(const param *q, const char *v, char *base, char *what, size_t wlen)
{
    (void)what, (void)wlen;
    double x;
    int rc = parse_number(v, &x);
    if (rc == -1) return "not a number";
    if (rc == -2) return "not finite";
    if (x != floor(x)) return "not an integer";
    if (!in_range(q, x)) return "out of range";
    if (q->type == T_U64) {
        char *end;
        errno = 0;
        unsigned long long u = strtoull(v, &end, 10);
        if (errno || *trim(end) || v[0] == '-') return "not a plain unsigned integer";
        *(uint64_t *)base = (uint64_t)u;
    } else if (q->type == T_LONG) {
        *(long *)base = (long)x;
    } else {
        *(int *)base = (int)x;
    }
    return NULL;
}

static const char *parse_bool(const param *q, const char *v, char *base, char *what, size_t wlen)
{
    (void)q, (void)what, (void)wlen;
    if (!strcmp(v, "true") || !strcmp(v, "yes") || !strcmp(v, "1")) *(int *)base = 1;
    else if (!strcmp(v, "false") || !strcmp(v, "no") || !strcmp(v, "0")) *(int *)base = 0;
    else return "not a boolean";
    return NULL;
}

static const char *parse_choice(const param *q, const char *v, char *base, char *what, size_t wlen)
{
    (void)what, (void)wlen;
    int c = choice_index(q->choices, v);
    if (c < 0) return "unknown choice";
    *(int *)base = c;
    return NULL;
}

static const char *parse_stages(const param *q, const char *v, char *base, char *what, size_t wlen)
{
    char *tok[8];
    char tmp[LIST_TEXT_MAX];
    snprintf(tmp, sizeof tmp, "%s", v);
    int n = split_list(tmp, tok, 7), stages = 1;
    for (const char *c = q->choices; *c; c++)
        stages += *c == '|';
    if (n <= 0) return "empty list";
    if (n > stages) return "too many stages";
    int set = 0;
    for (int i = 0; i < n; i++) {
        int c = choice_index(q->choices, tok[i]);
        if (c < 0) {
            snprintf(what, wlen, "unknown stage '%.60s'", tok[i]);
            return what;
        }
        if (set & (1 << c)) return "a stage is named twice";
        set |= 1 << c;
    }
    *(int *)base = set; /* bit order = the choices' order = FOL_STAGE_* */
    return NULL;
}

/* T_LIST and T_VEC3: comma-separated numbers, each range-checked. */
static const char *parse_list(const param *q, const char *v, char *base, char *what, size_t wlen)
{
    char *tok[FOL_MAX_LIST + 2];
    char tmp[LIST_TEXT_MAX];
    snprintf(tmp, sizeof tmp, "%s", v);
    int want = q->type == T_VEC3 ? 3 : q->max_len;
    int n = split_list(tmp, tok, want);
    if (n < 0) return "empty list element";
    if (n == 0) return "empty list";
    if ((q->type == T_VEC3 && n != 3) || n > want) {
        snprintf(what, wlen, "wrong list length (%s%d values)", n > want ? "more than " : "", n > want ? want : n);
        return what;
    }
    double vals[FOL_MAX_LIST];
    for (int i = 0; i < n; i++) {
        int rc = parse_number(tok[i], &vals[i]);
        if (rc == -1) { snprintf(what, wlen, "element %d ('%.40s') is not a number", i + 1, tok[i]); return what; }
        if (rc == -2) { snprintf(what, wlen, "element %d ('%.40s') is not finite", i + 1, tok[i]); return what; }
        if (!in_range(q, vals[i])) { snprintf(what, wlen, "element %d (%g) out of range", i + 1, vals[i]); return what; }
    }
    if (q->type == T_VEC3) {
        /* kept as written (the sampler normalises), so the resolved text round-trips */
        double nn = sqrt(vals[0] * vals[0] + vals[1] * vals[1] + vals[2] * vals[2]);
        if (!(nn > 0) || !isfinite(nn)) return "zero or overflowing vector";
        for (int i = 0; i < 3; i++)
            ((double *)base)[i] = vals[i];
        return NULL;
    }
    for (int i = 0; i < n; i++)
        ((double *)base)[i] = vals[i] * q->scale;
    *(int *)(base - q->off + q->count_off) = n;
    return NULL;
}

static const char *parse_string(const param *q, const char *v, char *base, char *what, size_t wlen)
{
    (void)what, (void)wlen;
    if ((int)strlen(v) >= q->max_len) return "too long";
    /* the name becomes the default output file name, and must survive the resolved text */
    for (const char *ch = v; *ch; ch++)
        if (!isalnum((unsigned char)*ch) && !strchr("._+-", *ch)) return "character not allowed";
    snprintf(base, (size_t)q->max_len, "%s", v);
    return NULL;
}

static const value_parser parsers[] = {
    [T_NUM] = parse_num, [T_INT] = parse_integer, [T_LONG] = parse_integer, [T_U64] = parse_integer,
    [T_BOOL] = parse_bool, [T_CHOICE] = parse_choice, [T_LIST] = parse_list, [T_VEC3] = parse_list,
    [T_STAGES] = parse_stages, [T_STRING] = parse_string,
};

static int set_value(fol_params *p, const param *q, const char *text, const char *where, fol_error *err)
{
    char buf[LIST_TEXT_MAX], what[160];
    snprintf(buf, sizeof buf, "%s", text);
    char *v = trim(buf);
    const char *bad = parsers[q->type](q, v, (char *)p + q->off, what, sizeof what);
    if (!bad)
        return FOL_OK;
    char allowed[256];
    allowed_text(q, allowed, sizeof allowed);
    return fol_error_set(err, FOL_EINPUT, "%s: [%s] %s = '%s': %s; expected %s", where, q->section, q->key, v, bad,
                         allowed);
}

void fol_params_defaults(fol_params *p)
{
    memset(p, 0, sizeof *p);
    for (size_t i = 0; i < N_PARAMS; i++) {
        const param *q = &params[i];
        if (q->def) {
            int rc = set_value(p, q, q->def, "default", NULL);
            (void)rc; /* defaults are checked by the tests */
        } else if (q->type == T_NUM) {
            *(double *)((char *)p + q->off) = NAN; /* "not set" */
        }
    }
}

/* ---- parsing ---------------------------------------------------------------------- */

typedef struct parse_ctx {
    fol_scene *sc;
    const char *label;
    const char *cursor;  /* reader position in the text */
    int line;            /* line last handed to inih */
    int set_line[sizeof params / sizeof params[0]]; /* 0: default, >0: file line, -1: --set */
    fol_error *err;
    int failed;
    int indented;        /* the line last read starts with blank space: a continuation */
    long last;           /* parameter of the previous key line (-1: none) */
    char list[LIST_TEXT_MAX]; /* a list value gathered over continuation lines */
} parse_ctx;

static char *reader(char *str, int num, void *stream)
{
    parse_ctx *c = stream;
    if (!*c->cursor)
        return NULL;
    const char *nl = strchr(c->cursor, '\n');
    size_t l = nl ? (size_t)(nl - c->cursor + 1) : strlen(c->cursor);
    size_t copy = l < (size_t)num - 1 ? l : (size_t)num - 1; /* long lines are refused earlier */
    memcpy(str, c->cursor, copy);
    str[copy] = '\0';
    c->cursor += l;
    c->line++;
    c->indented = copy > 0 && (str[0] == ' ' || str[0] == '\t');
    return str;
}

static int handler(void *user, const char *section, const char *name, const char *value)
{
    parse_ctx *c = user;
    if (c->failed)
        return 1; /* keep the first error */
    char where[1100];
    snprintf(where, sizeof where, "%s:%d", c->label, c->line);
    char hint[160];
    if (!known_section(section)) {
        suggest_section(section, hint, sizeof hint);
        fol_error_set(c->err, FOL_EINPUT, "%s: unknown section [%s]%s; sections are scene, mechanics, relax, cells, fit, stability, planes, tissue, output",
                      where, section, hint);
        c->failed = 1;
        return 1;
    }
    long i = find_param(section, name);
    if (i < 0) {
        suggest_key(section, name, hint, sizeof hint);
        fol_error_set(c->err, FOL_EINPUT, "%s: unknown key '%s' in [%s]%s", where, name, section, hint);
        c->failed = 1;
        return 1;
    }
    /* A list may go on over indented lines (inih hands them over under the same key). */
    int cont = c->indented && c->last == i && params[i].type == T_LIST;
    if (c->set_line[i] > 0 && !cont) {
        fol_error_set(c->err, FOL_EINPUT, "%s: [%s] %s is set twice (first on line %d)", where, section, name,
                      c->set_line[i]);
        c->failed = 1;
        return 1;
    }
    if (params[i].type == T_LIST) {
        size_t l = cont ? strlen(c->list) : 0;
        while (l > 0 && (c->list[l - 1] == ',' || isspace((unsigned char)c->list[l - 1])))
            l--; /* "0, 1," + "2" reads as "0, 1, 2" */
        if (l + strlen(value) + 3 >= sizeof c->list) {
            fol_error_set(c->err, FOL_EINPUT, "%s: [%s] %s: list too long", where, section, name);
            c->failed = 1;
            return 1;
        }
        snprintf(c->list + l, sizeof c->list - l, "%s%s", cont ? ", " : "", value);
        /* a trailing comma announces a continuation line; parse what is there so far */
        static const char trail[] = ", \t";
        size_t e = strlen(c->list);
        while (e > 0 && strchr(trail, c->list[e - 1]))
            e--;
        char now[LIST_TEXT_MAX];
        snprintf(now, sizeof now, "%.*s", (int)e, c->list);
        if (set_value(&c->sc->p, &params[i], now, where, c->err)) {
            c->failed = 1;
            return 1;
        }
        if (!cont)
            c->set_line[i] = c->line;
        c->last = i;
        return 1;
    }
    if (set_value(&c->sc->p, &params[i], value, where, c->err)) {
        c->failed = 1;
        return 1;
    }
    c->set_line[i] = c->line;
    c->last = i;
    return 1;
}

/* "file:line" of where [tissue] KEY was set ("--set", or the file when not set) */
static void tissue_where(const parse_ctx *c, const char *key, char *buf, size_t len)
{
    int line = c->set_line[find_param("tissue", key)];
    if (line > 0)
        snprintf(buf, len, "%s:%d", c->label, line);
    else
        snprintf(buf, len, "%s", line < 0 ? "--set" : c->label);
}

/* The post-buckling keys: a step count the continuation takes and a load range, said
 * before anything runs (the continuation takes either cell, plane strain or 3-D). */
static int validate_post(parse_ctx *c)
{
    const fol_tissue_stage_params *tp = &c->sc->p.tissue;
    char w[1100];
    if (tp->post_steps == 0)
        return FOL_OK;
    tissue_where(c, "post_steps", w, sizeof w);
    if (tp->post_steps < 2)
        return fol_error_set(c->err, FOL_EINPUT, "%s: [tissue] post_steps = %d: expected 0 (no post-buckling) or at least 2 load steps",
                             w, tp->post_steps);
    tissue_where(c, c->set_line[find_param("tissue", "post_to")] ? "post_to" : "post_from", w, sizeof w);
    if (!(tp->post_to > tp->post_from))
        return fol_error_set(c->err, FOL_EINPUT, "%s: [tissue] post_to = %g is not above post_from = %g (the continuation goes up through the onset)",
                             w, tp->post_to, tp->post_from);
    return FOL_OK;
}

/* The [tissue] keys that go together, and each onset point the stage will compute. */
static int validate_tissue(parse_ctx *c)
{
    const fol_tissue_stage_params *tp = &c->sc->p.tissue;
    const int stages = c->sc->p.stages;
    fol_error *err = c->err;
    char w[1100];
    int ratio = tp->cell.path == FOL_PATH_RATIO;
    int rc0 = validate_post(c);
    if (rc0)
        return rc0;
    tissue_where(c, ratio ? "etas" : "eps_ratios", w, sizeof w);
    if (c->set_line[find_param("tissue", ratio ? "etas" : "eps_ratios")])
        return fol_error_set(err, FOL_EINPUT, "%s: [tissue] %s is set, but path = %s takes %s", w, ratio ? "etas" : "eps_ratios",
                             ratio ? "ratio" : "eta", ratio ? "eps_ratios" : "etas");
    if (tp->growth == FOL_TISSUE_GROWTH_PATH && (ratio ? tp->n_eps_ratios : tp->n_etas) == 0)
        return fol_error_set(err, FOL_EINPUT, "%s: missing required key '%s' in [tissue] (required when path = %s); expected a list of numbers in %s",
                             c->label, ratio ? "eps_ratios" : "etas", ratio ? "ratio" : "eta", ratio ? "[0, 1e3]" : "(0, 1]");
    tissue_where(c, "cases", w, sizeof w);
    for (int i = 0; i < tp->n_cases; i++)
        if (tp->cases[i] != floor(tp->cases[i]))
            return fol_error_set(err, FOL_EINPUT, "%s: [tissue] cases: element %d (%g) is not a case number 0, 1, 2, 3 or 4", w, i + 1, tp->cases[i]);
    if (tp->growth == FOL_TISSUE_GROWTH_FIT) {
        tissue_where(c, "growth", w, sizeof w);
        if (!(stages & FOL_STAGE_FIT))
            return fol_error_set(err, FOL_EINPUT, "%s: [tissue] growth = fit needs the fit stage in [scene] stages", w);
        if (tp->n_cases || tp->cell.loading == FOL_TISSUE_COMPRESSION)
            return fol_error_set(err, FOL_EINPUT, "%s: [tissue] growth = fit grows the layers of a growth loading: set loading = film-growth or bilayer-growth (not cases)", w);
        return FOL_OK; /* the points come from the fit */
    }
    fol_tissue_stage_point *pts = malloc(FOL_TISSUE_MAX_POINTS * sizeof *pts);
    if (!pts)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    int n = fol_tissue_points(tp, pts, FOL_TISSUE_MAX_POINTS), rc = FOL_OK;
    tissue_where(c, ratio ? "eps_ratios" : "etas", w, sizeof w);
    if (n < 0)
        rc = fol_error_set(err, FOL_EINPUT, "%s: [tissue] more than %d onset points (cases x path values)", w, FOL_TISSUE_MAX_POINTS);
    for (int i = 0; !rc && i < n; i++)
        if ((rc = fol_tissue_check(&pts[i].par, err)))
            fol_error_prefix(err, "%s: [tissue] point %d (%s %g): ", w, i + 1, ratio ? "eps_ratio" : "eta", pts[i].par.path_value);
    free(pts);
    return rc;
}

/* Checks that involve several parameters, run after the file and the overrides. */
static int validate(parse_ctx *c)
{
    fol_params *p = &c->sc->p;
    fol_error *err = c->err;
    long st = find_param("scene", "stages");
    if (!c->set_line[st])
        return fol_error_set(err, FOL_EINPUT, "%s: missing required key 'stages' in [scene]; expected a comma-separated list of cells, fit, stability, planes, tissue",
                             c->label);
    if ((p->stages & FOL_STAGE_FIT) && !(p->stages & FOL_STAGE_CELLS))
        return fol_error_set(err, FOL_EINPUT, "%s: [scene] stages: the fit stage needs the cells stage (add 'cells')", c->label);
    if ((p->stages & FOL_STAGE_FIT) &&
        (p->cells.initial == FOL_INIT_SINGLE || p->cells.block_n * p->cells.block_n * p->cells.block_n < 8))
        return fol_error_set(err, FOL_EINPUT,
                             "%s: the fit stage needs at least 4 non-coplanar fiducial markers at the start: use [cells] initial = block with block_n >= 2 (markers are the initial cells, section 2.2)",
                             c->label);
    if (p->stages & FOL_STAGE_STABILITY) {
        if (p->stab.path == FOL_PATH_FIT && !(p->stages & FOL_STAGE_FIT))
            return fol_error_set(err, FOL_EINPUT, "%s: [stability] path = fit needs the fit stage in [scene] stages", c->label);
        if (p->stab.path == FOL_PATH_ETA && isnan(p->stab.eta))
            return fol_error_set(err, FOL_EINPUT, "%s: missing required key 'eta' in [stability] (required when path = eta); expected a number in (0, 1]", c->label);
        if (p->stab.path == FOL_PATH_RATIO && isnan(p->stab.eps_ratio))
            return fol_error_set(err, FOL_EINPUT, "%s: missing required key 'eps_ratio' in [stability] (required when path = ratio); expected a number in [0, 1e6]", c->label);
    }
    if (p->stages & FOL_STAGE_TISSUE) {
        int rc = validate_tissue(c);
        if (rc)
            return rc;
    }
    if (p->cells.r_min > p->cells.r_mean + 5 * p->cells.r_std)
        return fol_error_set(err, FOL_EINPUT, "%s: [cells] r_min = %g is far above r_mean = %g: every rate would be clamped", c->label,
                             p->cells.r_min, p->cells.r_mean);
    if (p->accuracy != FOL_ACCURACY_PAPER)
        for (size_t k = 0; k < N_PRESETS; k++) {
            long i = find_param(presets[k].section, presets[k].key);
            if (!c->set_line[i] && set_value(p, &params[i], presets[k].value[p->accuracy], "accuracy preset", err))
                return err ? err->code : FOL_EINPUT;
        }
    if (!p->name[0]) {
        const char *b = strrchr(c->sc->path, '/');
        b = b ? b + 1 : c->sc->path;
        snprintf(p->name, sizeof p->name, "%.*s", (int)strcspn(b, "."), b);
    }
    return FOL_OK;
}

/* Sections named in the text, with no key, are still checked (inih only reports keys). */
static int check_lines(parse_ctx *c, const char *text)
{
    int line = 0;
    const char *s = text;
    while (*s) {
        line++;
        const char *nl = strchr(s, '\n');
        size_t l = nl ? (size_t)(nl - s) : strlen(s);
        if (l > 190)
            return fol_error_set(c->err, FOL_EINPUT, "%s:%d: line is %zu characters long; at most 190 are allowed", c->label, line, l);
        char buf[256];
        snprintf(buf, sizeof buf, "%.*s", (int)l, s);
        char *t = trim(buf);
        if (*t == '[') {
            char *e = strchr(t, ']');
            if (e) {
                *e = '\0';
                char *name = trim(t + 1);
                if (!known_section(name)) {
                    char hint[160];
                    suggest_section(name, hint, sizeof hint);
                    return fol_error_set(c->err, FOL_EINPUT, "%s:%d: unknown section [%s]%s; sections are scene, mechanics, relax, cells, fit, stability, planes, tissue, output",
                                         c->label, line, name, hint);
                }
            }
        }
        s += l + (nl ? 1 : 0);
    }
    return FOL_OK;
}

static int apply_override(parse_ctx *c, const char *assignment)
{
    char buf[1024];
    snprintf(buf, sizeof buf, "%s", assignment);
    char *eq = strchr(buf, '=');
    char *dot = strchr(buf, '.');
    if (!eq || !dot || dot > eq)
        return fol_error_set(c->err, FOL_EINPUT, "--set '%s': expected section.key=value", assignment);
    *eq = '\0';
    *dot = '\0';
    char *section = trim(buf), *key = trim(dot + 1), *value = eq + 1;
    char hint[160];
    if (!known_section(section)) {
        suggest_section(section, hint, sizeof hint);
        return fol_error_set(c->err, FOL_EINPUT, "--set %s.%s: unknown section [%s]%s", section, key, section, hint);
    }
    long i = find_param(section, key);
    if (i < 0) {
        suggest_key(section, key, hint, sizeof hint);
        return fol_error_set(c->err, FOL_EINPUT, "--set %s.%s: unknown key '%s' in [%s]%s", section, key, key, section, hint);
    }
    int rc = set_value(&c->sc->p, &params[i], value, "--set", c->err);
    if (!rc)
        c->set_line[i] = -1;
    return rc;
}

/* The stages that read parameter q (the planes stage draws from [cells] kappa, mu and
 * sampler; [output] is the clone and tissue stages' output; [scene] is every stage's). */
static int read_by(const param *q)
{
    const char *s = q->section;
    if (!strcmp(s, "scene"))
        return ~0;
    if (!strcmp(s, "cells") && (!strcmp(q->key, "kappa") || !strcmp(q->key, "mu") || !strcmp(q->key, "sampler")))
        return FOL_STAGE_CELLS | FOL_STAGE_PLANES;
    if (!strcmp(s, "mechanics") || !strcmp(s, "relax") || !strcmp(s, "cells"))
        return FOL_STAGE_CELLS;
    if (!strcmp(s, "output"))
        return FOL_STAGE_CELLS | FOL_STAGE_TISSUE;
    static const struct { const char *section; int stage; } own[] = {
        {"fit", FOL_STAGE_FIT}, {"stability", FOL_STAGE_STABILITY}, {"planes", FOL_STAGE_PLANES},
        {"tissue", FOL_STAGE_TISSUE}};
    for (size_t k = 0; k < sizeof own / sizeof *own; k++)
        if (!strcmp(s, own[k].section))
            return own[k].stage;
    return ~0;
}

/* sc->unused: the parameters set explicitly (by --set alone: options_only) that the
 * scene's stages do not read. */
static int note_unused(fol_scene *sc, int options_only, fol_error *err)
{
    size_t cap = 0, used = 0;
    free(sc->unused);
    sc->unused = NULL;
    for (size_t i = 0; i < N_PARAMS; i++) {
        const int line = sc->set_line[i];
        if (!line || (options_only && line > 0) || (read_by(&params[i]) & sc->p.stages))
            continue;
        char line_text[256], where[1100];
        if (line > 0)
            snprintf(where, sizeof where, "%s:%d", sc->path, line);
        else
            snprintf(where, sizeof where, "--set");
        int n = snprintf(line_text, sizeof line_text, "[%s] %s (%s)\n", params[i].section, params[i].key, where);
        if (used + (size_t)n + 1 > cap) {
            char *t = realloc(sc->unused, cap = 2 * cap + sizeof line_text);
            if (!t)
                return fol_error_set(err, FOL_ENOMEM, "out of memory");
            sc->unused = t;
        }
        memcpy(sc->unused + used, line_text, (size_t)n + 1);
        used += (size_t)n;
    }
    return FOL_OK;
}

int fol_scene_option(fol_params *p, const char *option, const char *section, const char *key, const char *value,
                     fol_error *err)
{
    long i = find_param(section, key);
    if (i < 0)
        return fol_error_set(err, FOL_EINPUT, "%s: no scene parameter [%s] %s", option, section, key);
    return set_value(p, &params[i], value, option, err);
}

int fol_scene_parse(fol_scene *sc, const char *text, const char *label, const char *const *overrides,
                    int n_overrides, fol_error *err)
{
    memset(sc, 0, sizeof *sc);
    snprintf(sc->path, sizeof sc->path, "%s", label);
    sc->text = strdup(text);
    if (!sc->text)
        return fol_error_set(err, FOL_ENOMEM, "out of memory reading %s", label);
    fol_params_defaults(&sc->p);
    parse_ctx c = {.sc = sc, .label = label, .cursor = text, .err = err, .last = -1};
    int rc = check_lines(&c, text);
    if (!rc) {
        int r = ini_parse_stream(reader, &c, handler, &c);
        if (c.failed)
            rc = FOL_EINPUT;
        else if (r > 0)
            rc = fol_error_set(err, FOL_EINPUT, "%s:%d: not 'key = value', a [section] header or a comment", label, r);
        else if (r < 0)
            rc = fol_error_set(err, FOL_ENOMEM, "%s: could not parse (out of memory)", label);
    }
    for (int i = 0; !rc && i < n_overrides; i++)
        rc = apply_override(&c, overrides[i]);
    if (!rc)
        rc = validate(&c);
    if (!rc && !(sc->set_line = malloc(sizeof c.set_line)))
        rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
    if (!rc) {
        memcpy(sc->set_line, c.set_line, sizeof c.set_line);
        rc = note_unused(sc, 0, err);
    }
    if (rc)
        fol_scene_free(sc);
    return rc;
}

void fol_scene_unused_options_only(fol_scene *sc)
{
    if (sc->set_line && note_unused(sc, 1, NULL)) { /* out of memory: no warning rather than a wrong one */
        free(sc->unused);
        sc->unused = NULL;
    }
}

int fol_scene_load(fol_scene *sc, const char *path, const char *const *overrides, int n_overrides,
                   fol_error *err)
{
    memset(sc, 0, sizeof *sc);
    FILE *f = fopen(path, "rb");
    if (!f)
        return fol_error_set(err, FOL_EINPUT, "%s: cannot read scene file: %s", path, strerror(errno));
    size_t cap = 4096, n = 0;
    char *text = malloc(cap);
    size_t got;
    while (text && (got = fread(text + n, 1, cap - n - 1, f)) > 0) {
        n += got;
        if (n + 1 == cap) {
            if (cap > (64u << 20)) {
                free(text);
                fclose(f);
                return fol_error_set(err, FOL_EINPUT, "%s: scene file larger than 64 MB", path);
            }
            char *t = realloc(text, cap *= 2);
            if (!t) { free(text); text = NULL; }
            else text = t;
        }
    }
    int bad = ferror(f);
    fclose(f);
    if (!text)
        return fol_error_set(err, FOL_ENOMEM, "%s: out of memory reading the scene", path);
    if (bad) {
        free(text);
        return fol_error_set(err, FOL_EINPUT, "%s: cannot read scene file", path);
    }
    text[n] = '\0';
    if (strlen(text) != n) {
        free(text);
        return fol_error_set(err, FOL_EINPUT, "%s: contains a NUL byte; expected a text (INI) file", path);
    }
    int rc = fol_scene_parse(sc, text, path, overrides, n_overrides, err);
    free(text);
    return rc;
}

void fol_scene_free(fol_scene *sc)
{
    free(sc->text);
    sc->text = NULL;
    free(sc->unused);
    sc->unused = NULL;
    free(sc->set_line);
    sc->set_line = NULL;
}

/* ---- documentation and formatting ---------------------------------------------------- */

size_t fol_scene_param_count(void) { return N_PARAMS; }

static const char *type_name(enum ptype t)
{
    static const char *names[] = {"number", "integer", "integer", "integer", "bool", "choice", "list", "vector", "stages", "text"};
    return names[t];
}

int fol_scene_param_doc(size_t i, fol_param_doc *out)
{
    if (i >= N_PARAMS)
        return -1;
    const param *q = &params[i];
    out->section = q->section;
    out->key = q->key;
    out->type = type_name(q->type);
    out->unit = q->unit;
    out->def = q->def ? q->def : (q->required ? "(required)" : "(unset)");
    allowed_text(q, out->range, sizeof out->range);
    out->doc = q->doc;
    return 0;
}

/* The shortest of %.15g, %.16g, %.17g of v / scale that reads back (times scale) to v
 * exactly, so the resolved text of a scene parses to the same parameters. */
static void format_number(double v, double scale, char *buf, size_t len)
{
    for (int digits = 15; digits <= 17; digits++) {
        snprintf(buf, len, "%.*g", digits, v / scale);
        if (strtod(buf, NULL) * scale == v)
            return;
    }
}

static void format_choice(const char *choices, int idx, char *buf, size_t len)
{
    const char *p = choices;
    for (int i = 0; i < idx && p; i++) {
        p = strchr(p, '|');
        if (p)
            p++;
    }
    if (!p) {
        snprintf(buf, len, "?");
        return;
    }
    snprintf(buf, len, "%.*s", (int)strcspn(p, "|"), p);
}

void fol_scene_format_value(const fol_params *p, size_t i, char *buf, size_t len)
{
    const param *q = &params[i];
    const char *base = (const char *)p + q->off;
    buf[0] = '\0';
    switch (q->type) {
    case T_NUM: {
        double v = *(const double *)base;
        if (isnan(v)) snprintf(buf, len, "(unset)");
        else format_number(v, q->scale, buf, len);
        break;
    }
    case T_INT:
        snprintf(buf, len, "%d", *(const int *)base);
        break;
    case T_LONG:
        snprintf(buf, len, "%ld", *(const long *)base);
        break;
    case T_U64: snprintf(buf, len, "%llu", (unsigned long long)*(const uint64_t *)base); break;
    case T_BOOL: snprintf(buf, len, "%s", *(const int *)base ? "true" : "false"); break;
    case T_CHOICE: format_choice(q->choices, *(const int *)base, buf, len); break;
    case T_STAGES: fol_stages_format(*(const int *)base, buf, len); break;
    case T_LIST: {
        int n = *(const int *)((const char *)p + q->count_off);
        size_t used = 0;
        if (n == 0) /* a list without a default, not set */
            snprintf(buf, len, "(unset)");
        char num[40];
        for (int k = 0; k < n && used < len; k++) {
            format_number(((const double *)base)[k], q->scale, num, sizeof num);
            used += (size_t)snprintf(buf + used, len - used, "%s%s", k ? ", " : "", num);
        }
        break;
    }
    case T_VEC3: {
        const double *v = (const double *)base;
        char a[40], b[40], c[40];
        format_number(v[0], 1, a, sizeof a);
        format_number(v[1], 1, b, sizeof b);
        format_number(v[2], 1, c, sizeof c);
        snprintf(buf, len, "%s, %s, %s", a, b, c);
        break;
    }
    case T_STRING: snprintf(buf, len, "%s", base); break;
    }
}

void fol_stages_format(int stages, char *buf, size_t len)
{
    static const char *names[] = {"cells", "fit", "stability", "planes", "tissue"};
    size_t used = 0;
    buf[0] = '\0';
    for (int b = 0; b < 5 && used < len; b++)
        if (stages & (1 << b))
            used += (size_t)snprintf(buf + used, len - used, "%s%s", used ? ", " : "", names[b]);
}

char *fol_scene_resolved_text(const fol_scene *sc)
{
    size_t cap = 16384, used = 0;
    char *out = malloc(cap);
    if (!out)
        return NULL;
    const char *cur = "";
    char val[LIST_TEXT_MAX];
    for (size_t i = 0; i < N_PARAMS; i++) {
        const param *q = &params[i];
        fol_scene_format_value(&sc->p, i, val, sizeof val);
        if (!strcmp(val, "(unset)"))
            continue;
        if (cap - used < 2 * LIST_TEXT_MAX) {
            char *t = realloc(out, cap *= 2);
            if (!t) { free(out); return NULL; }
            out = t;
        }
        if (strcmp(cur, q->section)) {
            used += (size_t)snprintf(out + used, cap - used, "%s[%s]\n", used ? "\n" : "", q->section);
            cur = q->section;
        }
        /* wrap long lists after a comma; continuation lines are indented */
        size_t col = (size_t)snprintf(out + used, cap - used, "%s =", q->key);
        used += col;
        for (char *tok = val, *next; tok; tok = next) {
            next = strstr(tok, ", ");
            if (next) {
                *next = '\0';
                next += 2;
            }
            size_t l = strlen(tok);
            if (col + l + 2 > WRAP_AT) {
                used += (size_t)snprintf(out + used, cap - used, "\n   ");
                col = 3;
            }
            col += (size_t)snprintf(out + used, cap - used, " %s%s", tok, next ? "," : "");
            used += strlen(out + used);
        }
        used += (size_t)snprintf(out + used, cap - used, "\n");
    }
    return out;
}

/* The value bytes of parameter q in p (a list: its count, then its elements). */
static uint64_t hash_param(uint64_t h, const fol_params *p, const param *q)
{
    const char *base = (const char *)p + q->off;
    switch (q->type) {
    case T_NUM: return fol_fnv1a(h, base, sizeof(double));
    case T_INT: case T_BOOL: case T_CHOICE: case T_STAGES: return fol_fnv1a(h, base, sizeof(int));
    case T_LONG: return fol_fnv1a(h, base, sizeof(long));
    case T_U64: return fol_fnv1a(h, base, sizeof(uint64_t));
    case T_VEC3: return fol_fnv1a(h, base, 3 * sizeof(double));
    case T_LIST: {
        int n = *(const int *)((const char *)p + q->count_off);
        h = fol_fnv1a(h, &n, sizeof n);
        return fol_fnv1a(h, base, (size_t)(n > 0 ? n : 0) * sizeof(double));
    }
    case T_STRING: return fol_fnv1a(h, base, strlen(base));
    }
    return h;
}

uint64_t fol_params_trajectory_hash(const fol_params *p)
{
    uint64_t h = FOL_FNV_INIT;
    for (size_t i = 0; i < N_PARAMS; i++)
        if (params[i].role == TRAJ)
            h = hash_param(h, p, &params[i]);
    return h;
}

int fol_scene_check_resume(const fol_scene *saved, const fol_scene *now, fol_error *err)
{
    static char a[LIST_TEXT_MAX], b[LIST_TEXT_MAX];
    for (size_t i = 0; i < N_PARAMS; i++) {
        if (params[i].role == RESUMABLE)
            continue;
        fol_scene_format_value(&saved->p, i, a, sizeof a);
        fol_scene_format_value(&now->p, i, b, sizeof b);
        if (strcmp(a, b)) {
            /* the new value's origin: the option, the file's line, or the file (a default) */
            const int line = now->set_line ? now->set_line[i] : 0;
            char where[1100];
            if (line < 0)
                snprintf(where, sizeof where, "given by --set %s.%s", params[i].section, params[i].key);
            else if (line > 0)
                snprintf(where, sizeof where, "in %s:%d", now->path, line);
            else
                snprintf(where, sizeof where, "in %s (its default)", now->path);
            char may[256] = "";
            for (size_t k = 0; k < N_PARAMS; k++)
                if (params[k].role == RESUMABLE)
                    snprintf(may + strlen(may), sizeof may - strlen(may), "%s%s.%s", may[0] ? ", " : "",
                             params[k].section, params[k].key);
            return fol_error_set(err, FOL_EINPUT,
                                 "checkpoint is from a different scene: %s.%s is %s in the "
                                 "checkpoint but %s %s (a resumed run may change only %s)",
                                 params[i].section, params[i].key, a, b, where, may);
        }
    }
    return FOL_OK;
}

size_t fol_scene_preset_count(void) { return N_PRESETS; }

int fol_scene_preset(size_t i, const char **section, const char **key, const char *values[3])
{
    if (i >= N_PRESETS)
        return -1;
    *section = presets[i].section;
    *key = presets[i].key;
    for (int a = 0; a < 3; a++)
        values[a] = presets[i].value[a];
    return 0;
}

void fol_scene_write_reference(FILE *f)
{
    fprintf(f, "| section | key | type | unit | default | allowed | meaning |\n");
    fprintf(f, "|---|---|---|---|---|---|---|\n");
    for (size_t i = 0; i < N_PARAMS; i++) {
        fol_param_doc doc, *d = &doc;
        fol_scene_param_doc(i, d);
        fprintf(f, "| %s | %s | %s | %s | %s | %s | %s |\n", d->section, d->key, d->type, d->unit[0] ? d->unit : "-",
                d->def[0] ? d->def : "(file name)", d->range, d->doc);
    }
    fprintf(f, "\nAccuracy presets (`[scene] accuracy`): each knob not set in the scene takes the preset's value.\n\n");
    fprintf(f, "| knob | draft | paper (default) | reference |\n|---|---|---|---|\n");
    for (size_t k = 0; k < N_PRESETS; k++)
        fprintf(f, "| %s.%s | %s | %s | %s |\n", presets[k].section, presets[k].key, presets[k].value[0], presets[k].value[1],
                presets[k].value[2]);
}

/* ---- the tissue command's view of the [tissue] cell settings ----------------------------- */

void fol_tissue_defaults(fol_tissue_params *p)
{
    fol_params d;
    fol_params_defaults(&d);
    *p = d.tissue.cell;
    p->path_value = 1.0; /* eta = 1: plane strain */
}

int fol_tissue_set(fol_tissue_params *p, const char *key, const char *value, fol_error *err)
{
    char list[512] = "";
    for (size_t i = 0; i < N_PARAMS; i++) {
        if (!params[i].cell)
            continue;
        if (!strcmp(params[i].key, key)) {
            fol_params q; /* the table's offsets are into fol_params */
            q.tissue.cell = *p;
            int rc = set_value(&q, &params[i], value, "tissue", err);
            if (!rc)
                *p = q.tissue.cell;
            return rc;
        }
        snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", list[0] ? ", " : "", params[i].key);
    }
    return fol_error_set(err, FOL_EINPUT, "tissue: unknown key '%s'; keys are %s", key, list);
}

void fol_tissue_write_keys(FILE *f)
{
    for (size_t i = 0; i < N_PARAMS; i++) {
        const param *q = &params[i];
        if (!q->cell)
            continue;
        char range[256];
        if (q->type == T_CHOICE)
            snprintf(range, sizeof range, "%s", q->choices);
        else
            snprintf(range, sizeof range, "[%g, %g]", q->lo, q->hi);
        fprintf(f, "  tissue.%-13s %-7s %-16s %s\n", q->key, q->def, range, q->doc);
    }
}
