/* folia export: the tables of a result file as CSV, for plotting elsewhere.
 *
 * Each table is declared as a list of columns (dataset, component, header with its unit)
 * and written by one loop, so a table is one entry here and its layout one row of
 * doc/results.md.  Numbers are printed with 17 significant digits: a CSV value parses back
 * to the double in the file, bit for bit.  A table whose datasets the file lacks (a stage
 * the scene did not run, the series without output.series) is left out and said so. */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"
#include "folia/io.h"
#include "folia/vmf.h"
#include "folia/stability.h"
#include "folia/tissue.h"

static const char *usage =
    "usage: folia export OUT.h5 [--csv DIR]\n"
    "\n"
    "Writes the tables of a result file as CSV files into DIR (default: OUT-csv beside\n"
    "OUT.h5; created if missing), one header line each, units in brackets ([1]:\n"
    "dimensionless): F_steps.csv (per-step F means), final_F.csv (F at the end of each\n"
    "clone), fit.csv (per kappa: mean final F, standard errors, det F, strain ratio),\n"
    "series.csv (every step of every clone), onset.csv (the stability stage: one point,\n"
    "the curve, or one per kappa), planes.csv (division-plane fractions),\n"
    "planes_histogram.csv (Fig 4's histograms: counts per angle bin and cut), tissue.csv\n"
    "(the tissue onsets), post.csv (the post-buckling series: load, t/t_c, amplitude per\n"
    "step of each point): those the file has.  Layout: doc/results.md.  Python:\n"
    "python/folia_results.py opens a result by kappa value.\n";

enum kind { NUM, ROW, MODE_NAME, CUT_NAME, LOADING_NAME };

typedef struct column {
    const char *dataset; /* relative to the table's group */
    int width, comp;     /* row width of the dataset, the component this column takes;
                          * width 0: an attribute of the group, the same on every row */
    const char *header;
    enum kind kind;      /* the number, the row's index, or a name for the number (mode,
                          * loading) or for the row (cut) */
} column;

typedef struct table {
    const char *file;
    const char *group;   /* printf pattern with the kappa index (per_kappa 1) or the tissue
                          * point's (per_kappa 2), or a group (0) */
    int per_kappa;
    const column *cols;
    size_t n_cols;
} table;

#define F9(ds, suffix, unit)                                                                              \
    {ds, 9, 0, "F_xx" suffix " " unit, NUM}, {ds, 9, 1, "F_xy" suffix " " unit, NUM},                       \
    {ds, 9, 2, "F_xz" suffix " " unit, NUM}, {ds, 9, 3, "F_yx" suffix " " unit, NUM},                       \
    {ds, 9, 4, "F_yy" suffix " " unit, NUM}, {ds, 9, 5, "F_yz" suffix " " unit, NUM},                       \
    {ds, 9, 6, "F_zx" suffix " " unit, NUM}, {ds, 9, 7, "F_zy" suffix " " unit, NUM},                       \
    {ds, 9, 8, "F_zz" suffix " " unit, NUM}
#define PAIR(ds, name, unit) {ds, 2, 0, name "_growth" unit, NUM}, {ds, 2, 1, name "_division" unit, NUM}

static const column STEPS[] = {
    {"n_running", 1, 0, "step", ROW}, /* row k: history record k of every clone */
    {"n_running", 1, 0, "n_running", NUM}, {"n_valid", 1, 0, "n_valid", NUM},
    F9("F_mean", "_mean", "[1]"), F9("F_std", "_std", "[1]"),
    {"detF_mean", 1, 0, "detF_mean [1]", NUM}, {"detF_std", 1, 0, "detF_std [1]", NUM},
};

static const column SERIES[] = {
    {"clone", 1, 0, "clone", NUM}, {"step", 1, 0, "step", NUM}, {"cells", 1, 0, "cells", NUM},
    {"divisions", 1, 0, "divisions", NUM}, {"dcn", 1, 0, "dcn [1]", NUM},
    {"dcn_moving_max", 1, 0, "dcn_moving_max [1]", NUM},
    PAIR("relax_iterations", "relax_iterations", ""), PAIR("relax_residual", "relax_residual", " [1]"),
    PAIR("relax_capped", "relax_capped", ""), PAIR("relax_max_move", "relax_max_move", " [r0]"),
    PAIR("relax_unbonded", "relax_unbonded", ""), PAIR("relax_mass_updates", "relax_mass_updates", ""),
    F9("F", "", "[1]"), {"detF", 1, 0, "detF [1]", NUM}, {"fit_condition", 1, 0, "fit_condition [1]", NUM},
};

static const column ONSET[] = {
    {"eps_xx", 1, 0, "point", ROW},
    {"kappa", 1, 0, "kappa [1]", NUM}, {"eps_ratio", 1, 0, "eps_ratio=eps_yy/eps_xx [1]", NUM},
    {"eps_xx", 1, 0, "eps_xx [1]", NUM}, {"eps_yy", 1, 0, "eps_yy [1]", NUM}, {"lambda", 1, 0, "lambda [1]", NUM},
    {"eta", 1, 0, "eta [1]", NUM}, {"kh", 1, 0, "kh [1]", NUM}, {"rho_h", 1, 0, "rho_h [1]", NUM},
    {"mode", 1, 0, "mode", NUM}, {"mode", 1, 0, "mode_name", MODE_NAME}, {"tie", 1, 0, "tie", NUM},
};

#define A(name, header) {name, 0, 0, header, NUM}
static const column FIT[] = {
    A("clones", "clones"), A("clones_with_final_F", "clones_with_final_F"), A("clones_excluded", "clones_excluded"),
    A("keep_flagged", "keep_flagged"), A("final_cells_mean", "final_cells_mean"),
    A("final_step_mean", "final_step_mean"),
    F9("final_F_mean", "_mean", "[1]"), F9("final_F_std", "_std", "[1]"), F9("final_F_sem", "_sem", "[1]"),
    A("final_detF_mean", "detF_mean [1]"), A("final_detF_std", "detF_std [1]"),
    A("eps_ratio", "eps_ratio=eps_yy/eps_xx [1]"), A("eps_ratio_z", "eps_ratio_z=eps_zz/eps_xx [1]"),
    A("aniso_ratio", "aniso_ratio [1]"), A("aniso_ratio_xz", "aniso_ratio_xz [1]"),
    {"eps", 3, 0, "eps_xx [1]", NUM}, {"eps", 3, 1, "eps_yy [1]", NUM}, {"eps", 3, 2, "eps_zz [1]", NUM},
};
#undef A

static const column PLANES[] = {
    {"fractions", 3, 0, "cut", CUT_NAME},
    {"fractions", 3, 0, "horizontal [1]", NUM}, {"fractions", 3, 1, "oblique [1]", NUM},
    {"fractions", 3, 2, "vertical [1]", NUM}, {"stderr", 3, 0, "horizontal_stderr [1]", NUM},
    {"stderr", 3, 1, "oblique_stderr [1]", NUM}, {"stderr", 3, 2, "vertical_stderr [1]", NUM},
    {"degenerate", 1, 0, "degenerate", NUM},
};

static const column TISSUE[] = {
    {"point", 1, 0, "point", NUM}, {"loading", 1, 0, "loading", LOADING_NAME}, {"e3_growth", 1, 0, "e3_growth", NUM},
    {"case", 1, 0, "case", NUM}, {"path", 1, 0, "path", NUM}, {"path_value", 1, 0, "path_value [1]", NUM},
    {"mu_ratio", 1, 0, "mu_ratio [1]", NUM}, {"kappa_index", 1, 0, "kappa_index", NUM},
    {"eps_xx", 1, 0, "eps_xx [1]", NUM}, {"eps_yy", 1, 0, "eps_yy [1]", NUM},
    {"g", 3, 0, "g1 [1]", NUM}, {"g", 3, 1, "g2 [1]", NUM}, {"g", 3, 2, "g3 [1]", NUM},
    {"mode", 1, 0, "mode", NUM}, {"mode", 1, 0, "mode_name", MODE_NAME}, {"tie", 1, 0, "tie", NUM},
    {"kh", 1, 0, "kh [1]", NUM}, {"rho_h", 1, 0, "rho_h [1]", NUM}, {"t_lo", 1, 0, "t_lo [1]", NUM},
    {"t_hi", 1, 0, "t_hi [1]", NUM}, {"eig_lo", 1, 0, "eig_lo", NUM}, {"eig_hi", 1, 0, "eig_hi", NUM},
    {"eps_analytic", 1, 0, "eps_analytic [1]", NUM}, {"kh_analytic", 1, 0, "kh_analytic [1]", NUM},
    {"mode_analytic", 1, 0, "mode_analytic", NUM}, {"dofs", 1, 0, "dofs", NUM}, {"steps", 1, 0, "steps", NUM},
    {"newton_its", 1, 0, "newton_its", NUM}, {"ranks", 1, 0, "ranks", NUM}, {"seconds", 1, 0, "seconds [s]", NUM},
};

/* the post-buckling continuation of a tissue point, one row per load step */
static const column POST[] = {
    {"t", 1, 0, "step", ROW},           {"t", 1, 0, "t [1]", NUM},         {"factor", 1, 0, "t_over_tc [1]", NUM},
    {"g", 3, 0, "g1 [1]", NUM},         {"g", 3, 1, "g2 [1]", NUM},        {"g", 3, 2, "g3 [1]", NUM},
    {"amplitude", 1, 0, "amplitude [h]", NUM}, {"newton_its", 1, 0, "newton_its", NUM},
    {"n_neg", 1, 0, "n_neg", NUM},       {"alignment", 1, 0, "alignment [1]", NUM},
};

#define T(file, group, per_kappa, cols) {file, group, per_kappa, cols, sizeof cols / sizeof cols[0]}
static const table TABLES[] = {
    T("F_steps.csv", "/fit/kappa_%d", 1, STEPS),
    T("fit.csv", "/fit/kappa_%d", 1, FIT),
    T("series.csv", "/cells/kappa_%d/series", 1, SERIES),
    T("onset.csv", "/stability/onset", 0, ONSET),
    T("onset.csv", "/stability/curve", 0, ONSET),
    T("onset.csv", "/stability/fit", 0, ONSET),
    T("planes.csv", "/planes/kappa_%d", 1, PLANES),
    T("tissue.csv", "/tissue", 0, TISSUE),
    T("post.csv", "/tissue/point_%d/post", 2, POST),
};
#undef T

/* One group's columns, read (the columns whose dataset it lacks are marked absent). */
typedef struct loaded {
    double **data; /* per column, NULL when absent */
    size_t rows;
} loaded;

static void loaded_free(loaded *l, size_t n_cols)
{
    for (size_t c = 0; l->data && c < n_cols; c++)
        free(l->data[c]);
    free(l->data);
    l->data = NULL;
}

/* The table's columns from group g: 0, or FOL_EINPUT when a dataset's length disagrees
 * with the others (a damaged file).  The row count is the first present column's. */
static int load_group(fol_h5 *h, const table *t, const char *g, loaded *l, fol_error *err)
{
    char p[256];
    l->rows = 0;
    l->data = calloc(t->n_cols, sizeof *l->data);
    if (!l->data)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    int have_rows = 0;
    for (size_t c = 0; c < t->n_cols; c++) {
        const column *col = &t->cols[c];
        size_t n = 0;
        if (col->width == 0) { /* an attribute: absent unless it is a number */
            double v;
            if (!fol_h5_read_attr_f64(h, g, col->dataset, &v, NULL) && (l->data[c] = malloc(sizeof v)))
                l->data[c][0] = v;
            continue;
        }
        snprintf(p, sizeof p, "%s/%s", g, col->dataset);
        if (!fol_h5_exists(h, p))
            continue;
        if (fol_h5_read_array(h, p, 'd', (void **)&l->data[c], &n, err))
            return err ? err->code : FOL_EINPUT;
        if (!have_rows)
            l->rows = n / (size_t)col->width, have_rows = 1;
        if (n != l->rows * (size_t)col->width)
            return fol_error_set(err, FOL_EINPUT, "%s: %s has %zu values, expected %zu (a damaged file?)", h->path, p, n,
                                 l->rows * (size_t)col->width);
    }
    return FOL_OK;
}

static void put_number(FILE *f, double v)
{
    if (isnan(v))
        fputs("nan", f);
    else if (v == floor(v) && fabs(v) < 1e15)
        fprintf(f, "%.0f", v); /* counts and indices as integers */
    else
        fprintf(f, "%.17g", v);
}

static void put_cell(FILE *f, const column *col, const double *d, size_t r)
{
    double v = col->width ? d[r * (size_t)col->width + (size_t)col->comp] : d[0];
    switch (col->kind) {
    case ROW: fprintf(f, "%zu", r); break;
    case MODE_NAME: fputs(fol_mode_name((int)v), f); break;
    case CUT_NAME: fputs(fol_cut_name((int)r), f); break;
    case LOADING_NAME: fputs(fol_tissue_loading_name((int)v), f); break;
    default: put_number(f, v);
    }
}

/* Rows of one group; the header first when *header is set (the present columns of the
 * first group: every group of one file has the same). */
static void put_rows(FILE *f, const table *t, const loaded *l, int ki, double kappa, int *header)
{
    if (*header) {
        fputs(t->per_kappa == 1 ? "kappa_index,kappa [1]" : t->per_kappa == 2 ? "point" : "", f);
        for (size_t c = 0, k = t->per_kappa; c < t->n_cols; c++)
            if (l->data[c])
                fprintf(f, "%s%s", k++ ? "," : "", t->cols[c].header);
        fputc('\n', f);
        *header = 0;
    }
    for (size_t r = 0; r < l->rows; r++) {
        if (t->per_kappa == 1) {
            fprintf(f, "%d,", ki);
            put_number(f, kappa);
        } else if (t->per_kappa == 2) {
            fprintf(f, "%d", ki);
        }
        for (size_t c = 0, k = t->per_kappa; c < t->n_cols; c++)
            if (l->data[c]) {
                fputs(k++ ? "," : "", f);
                put_cell(f, &t->cols[c], l->data[c], r);
            }
        fputc('\n', f);
    }
}

/* The kappa value of kappa index ki: the attribute of its group, else of the cells
 * group (the fit and series groups carry none of their own in older files). */
static double kappa_of(fol_h5 *h, const char *g, int ki)
{
    double k = NAN;
    char c[64];
    if (fol_h5_read_attr_f64(h, g, "kappa", &k, NULL)) {
        snprintf(c, sizeof c, "/cells/kappa_%d", ki);
        fol_h5_read_attr_f64(h, c, "kappa", &k, NULL);
    }
    return k;
}

/* Table t of the file into f; *rows the rows written (0: the file has none of it). */
static int write_table(fol_h5 *h, const table *t, FILE *f, size_t *rows, fol_error *err)
{
    int header = 1, rc = FOL_OK;
    *rows = 0;
    for (int ki = 0; !rc; ki++) {
        char g[128];
        snprintf(g, sizeof g, t->group, ki);
        if (!fol_h5_exists(h, g) || (!t->per_kappa && ki > 0))
            break;
        loaded l = {0};
        rc = load_group(h, t, g, &l, err);
        if (!rc)
            put_rows(f, t, &l, ki, kappa_of(h, g, ki), &header);
        *rows += l.rows;
        loaded_free(&l, t->n_cols);
    }
    return rc;
}

/* ---- final F per clone: the last row of each clone's series ------------------------------- */

typedef struct clone_cols {
    double *offs, *F, *det, *cells, *step, *flags;
    size_t n_offs, n_F, n_det, n_cells, n_step, n_flags;
} clone_cols;

static void clone_cols_free(clone_cols *c)
{
    free(c->offs), free(c->F), free(c->det), free(c->cells), free(c->step), free(c->flags);
    memset(c, 0, sizeof *c);
}

/* 1 when kappa index ki has the series F and everything else that table needs. */
static int read_clone_cols(fol_h5 *h, int ki, clone_cols *c)
{
    char p[160];
    memset(c, 0, sizeof *c);
#define R(sub, field, n)                                                                                     \
    (snprintf(p, sizeof p, "/cells/kappa_%d/%s", ki, sub),                                                   \
     fol_h5_exists(h, p) && !fol_h5_read_array(h, p, 'd', (void **)&c->field, &c->n, NULL))
    int ok = R("series/offsets", offs, n_offs) && R("series/F", F, n_F) && R("series/detF", det, n_det) &&
             R("final_cells", cells, n_cells) && R("final_step", step, n_step) && R("quality/flags", flags, n_flags);
#undef R
    size_t clones = c->n_offs ? c->n_offs - 1 : 0, rows = c->n_det;
    ok = ok && c->n_F == 9 * rows && c->n_cells == clones && c->n_step == clones && c->n_flags == clones;
    for (size_t i = 0; ok && i < clones; i++) /* each clone's rows inside the series, at least one */
        ok = c->offs[i] < c->offs[i + 1] && c->offs[i + 1] <= (double)rows;
    return ok;
}

static int write_final_F(fol_h5 *h, FILE *f, size_t *rows, fol_error *err)
{
    static const char *const comp[9] = {"xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"};
    *rows = 0;
    for (int ki = 0;; ki++) {
        char g[64];
        snprintf(g, sizeof g, "/fit/kappa_%d", ki);
        clone_cols c;
        if (!fol_h5_exists(h, g))
            break;
        if (!read_clone_cols(h, ki, &c)) {
            clone_cols_free(&c);
            if (fol_h5_exists(h, "/cells/kappa_0/series/F"))
                return fol_error_set(err, FOL_EINPUT, "%s: the series of kappa_%d is inconsistent (a damaged file?)", h->path, ki);
            return FOL_OK; /* no series: the per-clone F is not in the file */
        }
        double keep_flagged = 0, kappa = kappa_of(h, g, ki);
        fol_h5_read_attr_f64(h, g, "keep_flagged", &keep_flagged, NULL);
        if (ki == 0) {
            fputs("kappa_index,kappa [1],clone,final_cells,final_step,quality_flags,in_fit", f);
            for (int i = 0; i < 9; i++)
                fprintf(f, ",F_%s [1]", comp[i]);
            fputs(",detF [1]\n", f);
        }
        for (size_t cl = 0; cl + 1 < c.n_offs; cl++, ++*rows) {
            size_t last = (size_t)c.offs[cl + 1] - 1;
            fprintf(f, "%d,", ki);
            put_number(f, kappa);
            fprintf(f, ",%zu,%.0f,%.0f,%.0f,%d", cl, c.cells[cl], c.step[cl], c.flags[cl],
                    keep_flagged != 0 || c.flags[cl] == 0);
            for (int i = 0; i < 9; i++) {
                fputc(',', f);
                put_number(f, c.F[9 * last + (size_t)i]);
            }
            fputc(',', f);
            put_number(f, c.det[last]);
            fputc('\n', f);
        }
        clone_cols_free(&c);
    }
    return FOL_OK;
}

/* ---- Fig 4's histograms: one row per kappa, cut and angle bin ---------------------------------- */

static int write_histograms(fol_h5 *h, FILE *f, size_t *rows, fol_error *err)
{
    *rows = 0;
    for (int ki = 0;; ki++) {
        char g[64], p[96];
        snprintf(g, sizeof g, "/planes/kappa_%d", ki);
        snprintf(p, sizeof p, "%s/histogram", g);
        if (!fol_h5_exists(h, p))
            return FOL_OK;
        double *c = NULL;
        size_t n = 0;
        if (fol_h5_read_array(h, p, 'd', (void **)&c, &n, err))
            return err->code;
        if (n == 0 || n % 3) {
            free(c);
            return fol_error_set(err, FOL_EINPUT, "%s: %s has %zu counts, not 3 cuts' bins (a damaged file?)", h->path, p, n);
        }
        size_t bins = n / 3;
        if (ki == 0)
            fputs("kappa_index,kappa [1],cut,bin,angle_lo [deg],angle_hi [deg],count,fraction [1]\n", f);
        for (size_t cut = 0; cut < 3; cut++) {
            double total = 0;
            for (size_t b = 0; b < bins; b++)
                total += c[cut * bins + b];
            for (size_t b = 0; b < bins; b++, ++*rows) { /* bins of equal width over [0, 90] degrees */
                fprintf(f, "%d,", ki);
                put_number(f, kappa_of(h, g, ki));
                fprintf(f, ",%s,%zu,", fol_cut_name((int)cut), b);
                put_number(f, 90.0 * (double)b / (double)bins);
                fputc(',', f);
                put_number(f, 90.0 * (double)(b + 1) / (double)bins);
                fputc(',', f);
                put_number(f, c[cut * bins + b]);
                fputc(',', f);
                put_number(f, total > 0 ? c[cut * bins + b] / total : NAN);
                fputc('\n', f);
            }
        }
        free(c);
    }
}

/* ---- the command ---------------------------------------------------------------------------- */

/* The tables not declared as columns: written by their own function. */
typedef int (*table_writer)(fol_h5 *h, FILE *f, size_t *rows, fol_error *err);

/* DIR ready for the tables: created if missing (its parent must exist), writable. */
static int prepare_dir(const char *dir, fol_error *err)
{
    struct stat st;
    if (stat(dir, &st) != 0) {
        if (errno != ENOENT || mkdir(dir, 0777) != 0)
            return fol_error_set(err, FOL_EINPUT, "%s: cannot create the directory: %s", dir, strerror(errno));
    } else if (!S_ISDIR(st.st_mode)) {
        return fol_error_set(err, FOL_EINPUT, "%s: exists and is not a directory", dir);
    }
    if (access(dir, W_OK | X_OK) != 0)
        return fol_error_set(err, FOL_EINPUT, "%s: cannot write into the directory: %s", dir, strerror(errno));
    return FOL_OK;
}

/* A result of folia, not a checkpoint (its tables are partial: resume the run instead). */
static int check_result(fol_h5 *h, fol_error *err)
{
    char *kind = NULL;
    if (fol_h5_read_attr_text(h, "/", "folia_version", &kind, NULL)) {
        return fol_error_set(err, FOL_EINPUT, "%s: an HDF5 file, but not a folia result (no folia_version attribute)",
                             h->path);
    }
    free(kind);
    kind = NULL;
    int ckpt = !fol_h5_read_attr_text(h, "/", "kind", &kind, NULL) && !strcmp(kind, "checkpoint");
    free(kind);
    if (ckpt)
        return fol_error_set(err, FOL_EINPUT, "%s: a checkpoint, not a result: finish the run with folia run --resume, "
                             "then export its result", h->path);
    return FOL_OK;
}

/* One table (t, else the writer) into DIR/name, written atomically; nothing when the file
 * has none of it. */
static int export_one(fol_h5 *h, const char *dir, const char *name, const table *t, table_writer writer, fol_error *err)
{
    char *buf = NULL, path[4400];
    size_t len = 0, rows = 0;
    FILE *f = open_memstream(&buf, &len);
    if (!f)
        return fol_error_set(err, FOL_ENOMEM, "out of memory");
    int rc = t ? write_table(h, t, f, &rows, err) : writer(h, f, &rows, err);
    fclose(f);
    snprintf(path, sizeof path, "%s/%s", dir, name);
    if (!rc && len > 0) {
        rc = fol_write_file_atomic(path, buf, len, err);
        if (!rc)
            printf("%s: %zu rows\n", path, rows);
    }
    free(buf);
    return rc;
}

int fol_cli_export(int argc, char **argv)
{
    static const struct option opts[] = {{"csv", required_argument, 0, 'c'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    const char *dir = NULL;
    int c;
    optind = 1;
    opterr = 0; /* the message below starts with the command's name */
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'c')
            dir = optarg;
        else if (c == 'h')
            return fputs(usage, stdout), 0;
        else
            return fol_cli_bad("export", "option '%s' is unknown or needs a value", argv[optind - 1]);
    }
    if (optind != argc - 1)
        return fol_cli_bad("export", optind < argc ? "one result file expected, got '%s' too" : "no result file given",
                           optind < argc ? argv[optind + 1] : "");
    const char *in = argv[optind];
    char def[4200];
    if (!dir) { /* OUT.h5 -> OUT-csv */
        size_t l = strlen(in);
        snprintf(def, sizeof def, "%.*s-csv", (int)(l > 3 && !strcmp(in + l - 3, ".h5") ? l - 3 : l), in);
        dir = def;
    }
    fol_error err = {0};
    fol_h5 h;
    int rc = fol_h5_open_read(&h, in, &err);
    if (!rc && (rc = check_result(&h, &err)))
        fol_h5_close(&h);
    if (!rc && (rc = prepare_dir(dir, &err)))
        fol_h5_close(&h);
    if (!rc)
        rc = export_one(&h, dir, "final_F.csv", NULL, write_final_F, &err);
    for (size_t t = 0; !rc && t < sizeof TABLES / sizeof TABLES[0]; t++) {
        const table *tab = &TABLES[t];
        if (!tab->per_kappa && !fol_h5_exists(&h, tab->group))
            continue;
        rc = export_one(&h, dir, tab->file, tab, NULL, &err);
    }
    if (!rc)
        rc = export_one(&h, dir, "planes_histogram.csv", NULL, write_histograms, &err);
    if (rc) {
        fprintf(stderr, "folia export: %s\n", err.msg);
        fol_h5_close(&h);
        return fol_cli_exit_status(rc);
    }
    fol_h5_close(&h);
    return 0;
}
