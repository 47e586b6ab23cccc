/* folia: the scene parameter table.  The table `fol_param_rows` below is the one place where every
 * scene parameter is named, typed, documented, defaulted and range-checked; beside it the
 * accuracy presets, the value parsers and formatters, the defaults, the trajectory hash,
 * the scene reference (`folia help scene`) and the tissue command's tissue.KEY settings.
 * The scene parser that fills fol_params from text with it is src/params/scene.c. */
#include "folia/scene.h"
#include "folia/tissue_params.h"

#include "core/hash.h"
#include "params/param_table.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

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

const param fol_param_rows[] = {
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

    CHOICE("relax", "dynamics", "overdamped", "overdamped|adr", relax.dynamics,
           "how a clone reaches equilibrium: overdamped (the cells' overdamped motion, drag "
           "zeta0 (1+g) r, the model; where it ends does not depend on the solver) or adr (the "
           "paper's adaptive dynamic relaxation, for reproducing it; its end depends on "
           "relax.masses and relax.damping: doc/validity.md)", TRAJ),
    CHOICE("relax", "integrator", "rkc", "rkc|euler", relax.integrator,
           "overdamped: what integrates the motion: rkc (Runge-Kutta-Chebyshev with step "
           "control by relax.path_tol, then settled) or euler (explicit Euler at "
           "min(1, 100 path_tol) of the stability bound, the independent check; about 20x the "
           "force evaluations)", TRAJ),
    NUM("relax", "path_tol", "", 1, "1e-2", 1e-8, 1, 0, 0, relax.path_tol,
        "overdamped: accuracy of the path: the largest local error of an RKC step in r0 (in "
        "its largest cell move where that exceeds r0); below a residual of path_tol the rest "
        "of the motion is settled fast (smaller "
        "follows the motion more closely; the reference preset: 2.5e-3; doc/validity.md)", TRAJ),
    INT("relax", "calm_steps", "3", 0, 1e6, relax.calm_steps,
        "overdamped: settle the rest of the motion fast once this many accepted RKC steps in a "
        "row joined no bond and the residual is below 1 (0: only below path_tol, the reference "
        "preset; doc/tradeoff.md)", TRAJ),
    NUM("relax", "tol", "", 1, "1e-4", 1e-14, 1, 0, 0, relax.tol,
        "stop relaxing when max_j |F_j| / (E r0^2) falls below this (dimensionless residual)", TRAJ),
    INT("relax", "max_iter", "200000", 1, 1e8, relax.max_iter, "cap on the force evaluations (iterations) of one relaxation", TRAJ),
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
           "stiffness bound (adr: the fictitious masses; overdamped: the stability bound of a step): bonds (every bond's stiffness in absolute value) or "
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
        "adr: scale s of the adaptive damping c = s 2 sqrt(u^T K u / u^T u); 1 is Kilic & Madenci's, "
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
          "path = ratio: one point per c = eps_yy/eps_xx (required there; c > 1 in plane strain: the cell runs the mirror image)"),
    CHOICE("tissue", "growth", "path", "path|fit", tissue.growth,
           "path: the loading along the path; fit: the fit's mean final F as the given growth g1, g2, g3 (reached at t = 1 - 1/g1), one point per kappa"),
    INT("tissue", "post_steps", "0", 0, 1000, tissue.post_steps,
        "post-buckling: 0 none, >= 2 load steps from post_from to post_to times the onset load, per point (plane strain or 3-D; Fig 9d)"),
    NUM("tissue", "post_from", "", 1, "0.9", 0, 10, 1, 0, tissue.post_from, "post-buckling: the first load, times the onset's"),
    NUM("tissue", "post_to", "", 1, "1.2", 0, 10, 1, 0, tissue.post_to, "post-buckling: the last load, times the onset's (> post_from)"),
    NUM("tissue", "post_amplitude", "", 1, "5e-3", 0, 1, 1, 0, tissue.post_amplitude,
        "post-buckling: the imperfection in the critical mode's shape, in h (5e-3 keeps the path stable; doc/tissue.md)"),
    TCHOICE("model", "auto", "auto|reduced|cell", model,
            "onset model: auto the reduced one (one Fourier mode at a time, milliseconds) for onsets without post-buckling, else the cell; reduced or cell forced (doc/tissue.md)"),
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
const size_t fol_param_nrows = sizeof fol_param_rows / sizeof fol_param_rows[0];
_Static_assert(sizeof fol_param_rows / sizeof fol_param_rows[0] <= FOL_PARAM_MAX, "more rows than FOL_PARAM_MAX (param_table.h)");

/* Accuracy presets: the value of each accuracy knob under draft, paper and reference.
 * The paper column equals the knob's default above (a test checks it).  The measured
 * cost and error of each preset are in the README (bench/bench_tradeoff). */
const struct preset fol_param_presets[] = {
    {"relax", "tol", {"1e-3", "1e-4", "1e-7"}},
    {"relax", "path_tol", {"4e-2", "1e-2", "2.5e-3"}},
    {"relax", "calm_steps", {"1", "3", "0"}},
    {"relax", "growth_tol", {"1e-2", "1e-2", "0"}},
    {"stability", "root_tol", {"1e-8", "1e-10", "1e-13"}},
    {"stability", "min_tol", {"1e-3", "1e-5", "1e-8"}},
    {"stability", "grid", {"5", "8", "16"}},
};
const size_t fol_param_npresets = sizeof fol_param_presets / sizeof fol_param_presets[0];

/* ---- small helpers --------------------------------------------------------------- */

char *fol_param_trim(char *s)
{
    while (isspace((unsigned char)*s))
        s++;
    char *e = s + strlen(s);
    while (e > s && isspace((unsigned char)e[-1]))
        *--e = '\0';
    return s;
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
    if (!*fol_param_trim(s))
        return 0;
    int n = 0;
    for (char *t = s;;) {
        char *comma = strchr(t, ',');
        if (comma)
            *comma = '\0';
        char *item = fol_param_trim(t);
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

/* The value parsers of fol_param_set, one per type: each stores v at base and returns NULL,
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
        if (errno || *fol_param_trim(end) || v[0] == '-') return "not a plain unsigned integer";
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

int fol_param_set(fol_params *p, const param *q, const char *text, const char *where, fol_error *err)
{
    char buf[LIST_TEXT_MAX], what[160];
    snprintf(buf, sizeof buf, "%s", text);
    char *v = fol_param_trim(buf);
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
    for (size_t i = 0; i < fol_param_nrows; i++) {
        const param *q = &fol_param_rows[i];
        if (q->def) {
            int rc = fol_param_set(p, q, q->def, "default", NULL);
            (void)rc; /* defaults are checked by the tests */
        } else if (q->type == T_NUM) {
            *(double *)((char *)p + q->off) = NAN; /* "not set" */
        }
    }
}

/* ---- documentation and formatting ---------------------------------------------------- */

size_t fol_scene_param_count(void) { return fol_param_nrows; }

static const char *type_name(enum ptype t)
{
    static const char *names[] = {"number", "integer", "integer", "integer", "bool", "choice", "list", "vector", "stages", "text"};
    return names[t];
}

int fol_scene_param_doc(size_t i, fol_param_doc *out)
{
    if (i >= fol_param_nrows)
        return -1;
    const param *q = &fol_param_rows[i];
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
    const param *q = &fol_param_rows[i];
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
    for (size_t i = 0; i < fol_param_nrows; i++)
        if (fol_param_rows[i].role == TRAJ)
            h = hash_param(h, p, &fol_param_rows[i]);
    return h;
}

size_t fol_scene_preset_count(void) { return fol_param_npresets; }

int fol_scene_preset(size_t i, const char **section, const char **key, const char *values[3])
{
    if (i >= fol_param_npresets)
        return -1;
    *section = fol_param_presets[i].section;
    *key = fol_param_presets[i].key;
    for (int a = 0; a < 3; a++)
        values[a] = fol_param_presets[i].value[a];
    return 0;
}

void fol_scene_write_reference(FILE *f)
{
    fprintf(f, "| section | key | type | unit | default | allowed | meaning |\n");
    fprintf(f, "|---|---|---|---|---|---|---|\n");
    for (size_t i = 0; i < fol_param_nrows; i++) {
        fol_param_doc doc, *d = &doc;
        fol_scene_param_doc(i, d);
        fprintf(f, "| %s | %s | %s | %s | %s | %s | %s |\n", d->section, d->key, d->type, d->unit[0] ? d->unit : "-",
                d->def[0] ? d->def : "(file name)", d->range, d->doc);
    }
    fprintf(f, "\nAccuracy presets (`[scene] accuracy`): each knob not set in the scene takes the preset's value.\n\n");
    fprintf(f, "| knob | draft | paper (default) | reference |\n|---|---|---|---|\n");
    for (size_t k = 0; k < fol_param_npresets; k++)
        fprintf(f, "| %s.%s | %s | %s | %s |\n", fol_param_presets[k].section, fol_param_presets[k].key, fol_param_presets[k].value[0], fol_param_presets[k].value[1],
                fol_param_presets[k].value[2]);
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
    for (size_t i = 0; i < fol_param_nrows; i++) {
        if (!fol_param_rows[i].cell)
            continue;
        if (!strcmp(fol_param_rows[i].key, key)) {
            fol_params q; /* the table's offsets are into fol_params */
            q.tissue.cell = *p;
            int rc = fol_param_set(&q, &fol_param_rows[i], value, "tissue", err);
            if (!rc)
                *p = q.tissue.cell;
            return rc;
        }
        snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", list[0] ? ", " : "", fol_param_rows[i].key);
    }
    return fol_error_set(err, FOL_EINPUT, "tissue: unknown key '%s'; keys are %s", key, list);
}

void fol_tissue_write_keys(FILE *f)
{
    for (size_t i = 0; i < fol_param_nrows; i++) {
        const param *q = &fol_param_rows[i];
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
