/* results_info: what `folia info` reads back from a result file besides its layout: the
 * scene as run and, per kappa value, the numbers a reader quotes (clones, final F with
 * its standard error, det F, strain ratio, onset, plane fractions), the tissue stage's
 * points, and the warnings with the clone and step each came from.  It reads the schema of
 * src/run/results.c (doc/results.md) through the public HDF5 helpers only, so it also
 * works on files of older runs that lack a group (that part is left out). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "folia/io.h"
#include "folia/run.h"
#include "folia/scene.h"
#include "folia/stability.h"
#include "folia/tissue.h"
#include "folia/tissue_params.h"
#include "folia/vmf.h"

/* JSON has no NaN or infinity: such a number is null. */
static void json_num(FILE *f, double v)
{
    if (isfinite(v))
        fprintf(f, "%.10g", v);
    else
        fputs("null", f);
}

static void json_nums(FILE *f, const double *v, size_t n)
{
    fputc('[', f);
    for (size_t i = 0; i < n; i++) {
        fputs(i ? ", " : "", f);
        json_num(f, v[i]);
    }
    fputc(']', f);
}

/* ---- the scene as run ---------------------------------------------------------------------- */

/* The parameters whose value (the /scene attribute section.key, written from the
 * parameters the run used, after --set) differs from the table's default: the same for
 * a fresh and a resumed run of one scene, unlike /scene/text (the file as read). */
void fol_run_describe_scene(const char *path, FILE *f, int json)
{
    fol_h5 h;
    if (fol_h5_open_read(&h, path, NULL))
        return;
    fol_params *def = malloc(sizeof *def);
    char *resolved = NULL;
    if (!def || fol_h5_read_text(&h, "/scene/resolved", &resolved, NULL)) {
        free(def);
        fol_h5_close(&h);
        return;
    }
    fol_params_defaults(def);
    if (json) {
        fputs(", \"scene\": ", f);
        fol_json_string(f, resolved);
        fputs(", \"scene_changed\": {", f);
    } else {
        fputs("scene (as run, after --set: the parameters not at their default; /scene/resolved has all):\n", f);
    }
    static char dv[4096];
    const char *section = "";
    for (size_t i = 0, k = 0; i < fol_scene_param_count(); i++) {
        fol_param_doc d;
        char name[160], *v = NULL;
        fol_scene_param_doc(i, &d);
        snprintf(name, sizeof name, "%s.%s", d.section, d.key);
        fol_scene_format_value(def, i, dv, sizeof dv);
        if (fol_h5_read_attr_text(&h, "/scene", name, &v, NULL) || !strcmp(v, dv)) {
            free(v);
            continue;
        }
        if (json) {
            fputs(k++ ? ", " : "", f);
            fol_json_string(f, name);
            fputs(": ", f);
            fol_json_string(f, v);
        } else {
            if (strcmp(section, d.section))
                fprintf(f, "  [%s]\n", d.section);
            section = d.section;
            fprintf(f, "    %s = %s\n", d.key, v);
        }
        free(v);
    }
    if (json)
        fputs("}", f);
    free(resolved);
    free(def);
    fol_h5_close(&h);
}

/* ---- results per kappa ----------------------------------------------------------------------- */

/* What one kappa index holds across the stages' groups (NaN / 0 where absent). */
typedef struct kappa_info {
    int index;
    double kappa;
    long clones;            /* /cells: clones run (-1: no cells group) */
    double final_cells;     /* their mean final cell count */
    int flagged;            /* clones with a quality flag (-1: unknown) */
    int have_fit;
    double fit_clones, excluded, F[9], F_sem[9], det, det_sem, eps_ratio, aniso_ratio;
    int have_onset;
    double eps_xx, eps_yy, kh, rho_h;
    int mode, tie;
    int have_planes;
    double fractions[9], frac_err[9], samples;
} kappa_info;

/* Element i of a whole dataset (NaN if it is missing or too short). */
static double dataset_at(fol_h5 *h, const char *path, size_t i)
{
    double *v = NULL, x = NAN;
    size_t n = 0;
    if (!fol_h5_read_array(h, path, 'd', (void **)&v, &n, NULL) && i < n)
        x = v[i];
    free(v);
    return x;
}

/* A whole dataset of exactly n numbers into out (NaN-filled if it is not that). */
static int dataset_into(fol_h5 *h, const char *path, double *out, size_t n)
{
    double *v = NULL;
    size_t m = 0;
    int ok = !fol_h5_read_array(h, path, 'd', (void **)&v, &m, NULL) && m == n;
    for (size_t i = 0; i < n; i++)
        out[i] = ok ? v[i] : NAN;
    free(v);
    return ok;
}

static double attr_or_nan(fol_h5 *h, const char *obj, const char *name)
{
    double v = NAN;
    fol_h5_read_attr_f64(h, obj, name, &v, NULL);
    return v;
}

static void read_cells(fol_h5 *h, kappa_info *k)
{
    char g[96], p[160];
    snprintf(g, sizeof g, "/cells/kappa_%d", k->index);
    k->clones = -1;
    k->flagged = -1;
    if (!fol_h5_exists(h, g))
        return;
    k->kappa = attr_or_nan(h, g, "kappa");
    double *fc = NULL;
    size_t n = 0;
    snprintf(p, sizeof p, "%s/final_cells", g);
    if (!fol_h5_read_array(h, p, 'd', (void **)&fc, &n, NULL)) {
        double s = 0;
        for (size_t c = 0; c < n; c++)
            s += fc[c];
        k->clones = (long)n;
        k->final_cells = n ? s / (double)n : NAN;
    }
    free(fc);
    snprintf(p, sizeof p, "%s/quality", g);
    double fl = attr_or_nan(h, p, "clones_flagged");
    k->flagged = isnan(fl) ? -1 : (int)fl;
}

static void read_fit(fol_h5 *h, kappa_info *k)
{
    char g[96], p[160];
    snprintf(g, sizeof g, "/fit/kappa_%d", k->index);
    if (!fol_h5_exists(h, g))
        return;
    k->have_fit = 1;
    if (isnan(k->kappa))
        k->kappa = attr_or_nan(h, g, "kappa");
    k->fit_clones = attr_or_nan(h, g, "clones_with_final_F");
    k->excluded = attr_or_nan(h, g, "clones_excluded");
    snprintf(p, sizeof p, "%s/final_F_mean", g);
    dataset_into(h, p, k->F, 9);
    snprintf(p, sizeof p, "%s/final_F_sem", g);
    dataset_into(h, p, k->F_sem, 9);
    k->det = attr_or_nan(h, g, "final_detF_mean");
    /* the standard error of the mean det F over the clones that reached the end */
    k->det_sem = attr_or_nan(h, g, "final_detF_std") / sqrt(k->fit_clones);
    k->eps_ratio = attr_or_nan(h, g, "eps_ratio");
    k->aniso_ratio = attr_or_nan(h, g, "aniso_ratio");
}

/* /stability/fit: one onset per kappa index (path = fit). */
static void read_onset(fol_h5 *h, kappa_info *k)
{
    if (!fol_h5_exists(h, "/stability/fit/mode"))
        return;
    size_t i = (size_t)k->index;
    k->eps_xx = dataset_at(h, "/stability/fit/eps_xx", i);
    k->eps_yy = dataset_at(h, "/stability/fit/eps_yy", i);
    k->kh = dataset_at(h, "/stability/fit/kh", i);
    k->rho_h = dataset_at(h, "/stability/fit/rho_h", i);
    double mode = dataset_at(h, "/stability/fit/mode", i), tie = dataset_at(h, "/stability/fit/tie", i);
    k->have_onset = !isnan(mode);
    k->mode = isnan(mode) ? -1 : (int)mode;
    k->tie = tie == 1;
}

static void read_planes(fol_h5 *h, kappa_info *k)
{
    char g[96], p[160];
    snprintf(g, sizeof g, "/planes/kappa_%d", k->index);
    if (!fol_h5_exists(h, g))
        return;
    if (isnan(k->kappa))
        k->kappa = attr_or_nan(h, g, "kappa");
    k->samples = attr_or_nan(h, g, "samples");
    snprintf(p, sizeof p, "%s/fractions", g);
    k->have_planes = dataset_into(h, p, k->fractions, 9);
    snprintf(p, sizeof p, "%s/stderr", g);
    dataset_into(h, p, k->frac_err, 9);
}

/* 0 when the file has no group of kappa index ki in any stage. */
static int read_kappa(fol_h5 *h, int ki, kappa_info *k)
{
    memset(k, 0, sizeof *k);
    k->index = ki;
    k->kappa = NAN;
    read_cells(h, k);
    read_fit(h, k);
    read_onset(h, k);
    read_planes(h, k);
    return k->clones >= 0 || k->have_fit || k->have_planes;
}

static void print_kappa_text(FILE *f, const kappa_info *k)
{
    static const char *const diag[3] = {"xx", "yy", "zz"};
    fprintf(f, "  kappa %g (kappa_%d)", k->kappa, k->index);
    if (k->clones >= 0)
        fprintf(f, ": %ld clones, %.4g cells at the end (mean)", k->clones, k->final_cells);
    if (k->flagged >= 0)
        fprintf(f, ", %d flagged", k->flagged);
    fputc('\n', f);
    if (k->have_fit) {
        fprintf(f, "    final F     ");
        for (int i = 0; i < 3; i++)
            fprintf(f, " %s %.5g +- %.2g", diag[i], k->F[4 * i], k->F_sem[4 * i]);
        fprintf(f, "  (mean +- standard error over %.0f clones, %.0f left out)\n", k->fit_clones, k->excluded);
        fprintf(f, "    det F        %.5g +- %.2g\n", k->det, k->det_sem);
        fprintf(f, "    strain ratio eps_yy/eps_xx = %.5g  ((F_xx - 1)/(F_yy - 1) = %.5g)\n", k->eps_ratio,
                k->aniso_ratio);
    }
    if (k->have_onset)
        fprintf(f, "    onset        eps_xx = %.5g, eps_yy = %.5g: %s%s (kh = %.4g, rho h = %.4g)\n"
                   "                 %s\n", k->eps_xx, k->eps_yy, fol_mode_name(k->mode), k->tie ? " (tie)" : "",
                k->kh, k->rho_h, fol_mode_meaning(k->mode));
    for (int c = 0; k->have_planes && c < 3; c++)
        fprintf(f, "    planes %-10s horizontal %.4f, oblique %.4f, vertical %.4f (+- %.2g; %.0f samples)\n",
                fol_cut_name(c), k->fractions[3 * c], k->fractions[3 * c + 1], k->fractions[3 * c + 2],
                k->frac_err[3 * c + 1], k->samples);
}

static void print_kappa_json(FILE *f, const kappa_info *k)
{
    fprintf(f, "{\"kappa_index\": %d, \"kappa\": ", k->index);
    json_num(f, k->kappa);
    if (k->clones >= 0) {
        fprintf(f, ", \"clones\": %ld, \"final_cells_mean\": ", k->clones);
        json_num(f, k->final_cells);
    }
    if (k->flagged >= 0)
        fprintf(f, ", \"flagged\": %d", k->flagged);
    if (k->have_fit) {
        fputs(", \"fit\": {\"clones\": ", f);
        json_num(f, k->fit_clones);
        fputs(", \"excluded\": ", f);
        json_num(f, k->excluded);
        fputs(", \"final_F_mean\": ", f);
        json_nums(f, k->F, 9);
        fputs(", \"final_F_sem\": ", f);
        json_nums(f, k->F_sem, 9);
        fputs(", \"detF_mean\": ", f);
        json_num(f, k->det);
        fputs(", \"detF_sem\": ", f);
        json_num(f, k->det_sem);
        fputs(", \"eps_ratio\": ", f);
        json_num(f, k->eps_ratio);
        fputs(", \"aniso_ratio\": ", f);
        json_num(f, k->aniso_ratio);
        fputc('}', f);
    }
    if (k->have_onset) {
        fputs(", \"onset\": {\"eps_xx\": ", f);
        json_num(f, k->eps_xx);
        fputs(", \"eps_yy\": ", f);
        json_num(f, k->eps_yy);
        fprintf(f, ", \"mode\": \"%s\", \"tie\": %s, \"kh\": ", fol_mode_name(k->mode), k->tie ? "true" : "false");
        json_num(f, k->kh);
        fputs(", \"rho_h\": ", f);
        json_num(f, k->rho_h);
        fputc('}', f);
    }
    if (k->have_planes) {
        fputs(", \"planes\": {\"samples\": ", f);
        json_num(f, k->samples);
        fputs(", \"fractions\": ", f);
        json_nums(f, k->fractions, 9);
        fputs(", \"stderr\": ", f);
        json_nums(f, k->frac_err, 9);
        fputc('}', f);
    }
    fputc('}', f);
}

/* /stability/onset (one point) or /stability/curve (a list): not per kappa. */
static void describe_stability(fol_h5 *h, FILE *f, int json)
{
    static const char *const g[2] = {"/stability/onset", "/stability/curve"};
    for (int w = 0; w < 2; w++) {
        char p[96];
        snprintf(p, sizeof p, "%s/eps_xx", g[w]);
        double *ex = NULL;
        size_t n = 0;
        if (fol_h5_read_array(h, p, 'd', (void **)&ex, &n, NULL) || n == 0) {
            free(ex);
            continue;
        }
        snprintf(p, sizeof p, "%s/eps_yy", g[w]);
        double ey = dataset_at(h, p, 0);
        snprintf(p, sizeof p, "%s/mode", g[w]);
        double mode = dataset_at(h, p, 0);
        snprintf(p, sizeof p, "%s/tie", g[w]);
        int tie = dataset_at(h, p, 0) == 1;
        double mu = attr_or_nan(h, "/stability", "mu_ratio");
        if (w == 0 && json) {
            fputs(", \"onset\": {\"mu_ratio\": ", f);
            json_num(f, mu);
            fputs(", \"eps_xx\": ", f);
            json_num(f, ex[0]);
            fputs(", \"eps_yy\": ", f);
            json_num(f, ey);
            fprintf(f, ", \"mode\": \"%s\", \"tie\": %s}", fol_mode_name(isnan(mode) ? -1 : (int)mode), tie ? "true" : "false");
        } else if (w == 0) {
            fprintf(f, "  onset (mu_f/mu_s = %g): eps_xx = %.5g, eps_yy = %.5g: %s%s\n    %s\n", mu, ex[0], ey,
                    fol_mode_name(isnan(mode) ? -1 : (int)mode), tie ? " (tie)" : "",
                    fol_mode_meaning(isnan(mode) ? -1 : (int)mode));
        } else if (json) {
            fprintf(f, ", \"onset_curve\": {\"mu_ratio\": ");
            json_num(f, mu);
            fprintf(f, ", \"points\": %zu}", n);
        } else {
            fprintf(f, "  onset curve (mu_f/mu_s = %g): %zu points (folia export writes them)\n", mu, n);
        }
        free(ex);
    }
}

void fol_run_describe_results(const char *path, FILE *f, int json)
{
    fol_h5 h;
    if (fol_h5_open_read(&h, path, NULL))
        return;
    kappa_info k;
    int any = read_kappa(&h, 0, &k);
    int stab = fol_h5_exists(&h, "/stability/onset") || fol_h5_exists(&h, "/stability/curve");
    if (any || stab) {
        fputs(json ? ", \"results\": {\"kappa\": [" : "results:\n", f);
        for (int ki = 0; any; any = read_kappa(&h, ++ki, &k)) {
            if (json) {
                fputs(ki ? ", " : "", f);
                print_kappa_json(f, &k);
            } else {
                print_kappa_text(f, &k);
            }
        }
        if (json)
            fputs("]", f);
        describe_stability(&h, f, json);
        if (json)
            fputs("}", f);
    }
    fol_h5_close(&h);
}

/* ---- warnings ------------------------------------------------------------------------------ */

/* The relaxations of kappa index ki that reached relax.max_iter, one per line (clone, step,
 * substep, residual) from the series; without the series, each capped clone's first step
 * from its quality record.  Returns how many it listed; at most `room` are printed. */
static int capped_relaxations(fol_h5 *h, int ki, double kappa, FILE *f, int json, int *printed, int room)
{
    char g[96], p[160];
    static const char *const what[2] = {"growth", "division"};
    int32_t *cap = NULL, *clone = NULL, *step = NULL;
    double *res = NULL;
    size_t n = 0, m = 0, m2 = 0, m3 = 0;
    int count = 0, series;
    snprintf(g, sizeof g, "/cells/kappa_%d/series", ki);
    snprintf(p, sizeof p, "%s/relax_capped", g);
    series = !fol_h5_read_array(h, p, 'i', (void **)&cap, &n, NULL) && n % 2 == 0;
    snprintf(p, sizeof p, "%s/clone", g);
    series = series && !fol_h5_read_array(h, p, 'i', (void **)&clone, &m, NULL) && 2 * m == n;
    snprintf(p, sizeof p, "%s/step", g);
    series = series && !fol_h5_read_array(h, p, 'i', (void **)&step, &m2, NULL) && m2 == m;
    snprintf(p, sizeof p, "%s/relax_residual", g);
    series = series && !fol_h5_read_array(h, p, 'd', (void **)&res, &m3, NULL) && m3 == n;
    if (!series) { /* the quality record keeps the first capped step of each clone */
        free(cap), free(clone), free(step), free(res);
        cap = clone = step = NULL, res = NULL;
        snprintf(p, sizeof p, "/cells/kappa_%d/quality/capped", ki);
        if (fol_h5_read_array(h, p, 'i', (void **)&cap, &m, NULL))
            m = 0;
        snprintf(p, sizeof p, "/cells/kappa_%d/quality/capped_step", ki);
        if (fol_h5_read_array(h, p, 'i', (void **)&step, &m2, NULL) || m2 != m)
            m = 0;
    }
    for (size_t r = 0; r < (series ? n : m); r++) {
        if (!cap[r])
            continue;
        count++;
        if ((*printed)++ >= room)
            continue;
        int c = series ? clone[r / 2] : (int)r, s = step[series ? r / 2 : r];
        if (json) {
            fprintf(f, "%s{\"kind\": \"capped\", \"kappa\": %.10g, \"clone\": %d, \"step\": %d", *printed > 1 ? ", " : "",
                    kappa, c, s);
            if (series) {
                fprintf(f, ", \"substep\": \"%s\", \"residual\": ", what[r % 2]);
                json_num(f, res[r]);
            } else {
                fprintf(f, ", \"capped_relaxations\": %d", cap[r]);
            }
            fputc('}', f);
        } else if (series) {
            fprintf(f, "  kappa %g clone %d step %d: the %s relaxation reached relax.max_iter (residual %.3g)\n", kappa,
                    c, s, what[r % 2], res[r]);
        } else {
            fprintf(f, "  kappa %g clone %d: %d relaxations reached relax.max_iter, the first at step %d\n", kappa, c,
                    cap[r], s);
        }
    }
    free(cap), free(clone), free(step), free(res);
    return count;
}

/* The run's warnings (root attribute `warnings`) with where each came from: the capped
 * relaxations (kappa, clone, step) and the kappa values whose fit left more than 5 % of
 * the clones out (the rule of src/run/stages.c). */
void fol_run_describe_warnings(const char *path, FILE *f, int json)
{
    fol_h5 h;
    if (fol_h5_open_read(&h, path, NULL))
        return;
    double total = attr_or_nan(&h, "/", "warnings");
    if (!(total > 0)) {
        fol_h5_close(&h);
        return;
    }
    enum { ROOM = 40 };
    int printed = 0, listed = 0;
    if (json)
        fprintf(f, ", \"warnings\": {\"count\": %.0f, \"list\": [", total);
    else
        fprintf(f, "warnings (%.0f):\n", total);
    kappa_info k;
    for (int ki = 0; read_kappa(&h, ki, &k); ki++) {
        listed += capped_relaxations(&h, ki, k.kappa, f, json, &printed, ROOM);
        if (!(k.have_fit && k.excluded > 0 && 20 * k.excluded > k.clones))
            continue;
        listed++;
        if (printed++ >= ROOM)
            continue;
        if (json)
            fprintf(f, "%s{\"kind\": \"excluded\", \"kappa\": %.10g, \"excluded\": %.0f, \"clones\": %ld}",
                    printed > 1 ? ", " : "", k.kappa, k.excluded, k.clones);
        else
            fprintf(f, "  kappa %g: %.0f of %ld clones left out of the F statistics (quality flags, below)\n", k.kappa,
                    k.excluded, k.clones);
    }
    if (json)
        fprintf(f, "], \"not_listed\": %d}", listed > ROOM ? listed - ROOM : 0);
    else if (listed > ROOM)
        fprintf(f, "  ... and %d more (the series' relax_capped column has them all)\n", listed - ROOM);
    fol_h5_close(&h);
}

/* ---- folia info ------------------------------------------------------------------------------- */

/* the last post-buckling amplitude of each listed point (NaN: none); 1 when any has one */
static int post_amplitudes(fol_h5 *h, size_t n, double *a)
{
    int32_t *pi = NULL;
    size_t m = 0, any = 0;
    for (size_t k = 0; k < n; k++)
        a[k] = NAN;
    if (fol_h5_read_array(h, "/tissue/point", 'i', (void **)&pi, &m, NULL) || m != n) {
        free(pi);
        return 0;
    }
    for (size_t k = 0; k < n; k++) {
        char p[96];
        double *v = NULL;
        snprintf(p, sizeof p, "/tissue/point_%d/post/amplitude", (int)pi[k]);
        if (fol_h5_exists(h, p) && !fol_h5_read_array(h, p, 'd', (void **)&v, &m, NULL) && m > 0)
            a[k] = v[m - 1], any = 1;
        free(v);
    }
    free(pi);
    return (int)any;
}

void fol_run_describe_tissue(const char *path, FILE *f, int json)
{
    fol_h5 h;
    if (fol_h5_open_read(&h, path, NULL))
        return;
    static const char *names[] = {"loading", "e3_growth", "case", "path", "mode", "steps",
                                  "path_value", "eps_xx", "eps_yy", "kh", "seconds"};
    void *v[11] = {0};
    size_t n = 0, m;
    int ok = fol_h5_exists(&h, "/tissue/eps_xx");
    for (int i = 0; ok && i < 11; i++) {
        char p[64];
        snprintf(p, sizeof p, "/tissue/%s", names[i]);
        ok = !fol_h5_read_array(&h, p, i < 6 ? 'i' : 'd', &v[i], &m, NULL) && (i == 0 || m == n);
        n = i == 0 ? m : n;
    }
    const int32_t *ld = v[0], *e3 = v[1], *cs = v[2], *pa = v[3], *mo = v[4], *st = v[5];
    const double *pv = v[6], *ex = v[7], *ey = v[8], *kh = v[9], *sec = v[10];
    double *amp = ok ? malloc((n + 1) * sizeof *amp) : NULL;
    const int post = amp && post_amplitudes(&h, n, amp);
    /* which model answered, and the X2 wave number (files before issue 30 have neither) */
    int32_t *model = NULL;
    double *rho = NULL;
    if (ok && (fol_h5_read_array(&h, "/tissue/model", 'i', (void **)&model, &m, NULL) || m != n)) {
        free(model);
        model = NULL;
    }
    if (ok && (fol_h5_read_array(&h, "/tissue/rho_h", 'd', (void **)&rho, &m, NULL) || m != n)) {
        free(rho);
        rho = NULL;
    }
    if (ok && !json)
        fprintf(f, "tissue (%zu onset points):\n  %-3s %-15s %-3s %-4s %-10s %-10s %-10s %-13s %-7s %-7s %-7s %-5s %s\n", n,
                "#", "loading", "e3", "case", "path", "eps_xx", "eps_yy", "mode", "kh", "rho_h", "model", "steps",
                post ? "s      A_post (h, the last post-buckling step)" : "s");
    if (ok && json)
        fputs(", \"tissue\": [", f);
    for (size_t k = 0; ok && k < n; k++) {
        char pth[32];
        snprintf(pth, sizeof pth, "%s %g", pa[k] ? "ratio" : "eta", pv[k]);
        char ap[48] = "", cas[16] = "-", jcas[16] = "null"; /* no case (a path or growth = fit): no number */
        if (cs[k] >= 0) {
            snprintf(cas, sizeof cas, "%d", cs[k]);
            snprintf(jcas, sizeof jcas, "%d", cs[k]);
        }
        if (post && !isnan(amp[k]))
            snprintf(ap, sizeof ap, json ? ", \"post_amplitude\": %.8g" : " %.4g", amp[k]);
        const char *mname = model ? fol_tissue_model_name(model[k]) : "-";
        const double rk = rho ? rho[k] : NAN;
        if (json) {
            char jrho[32] = "null"; /* a file without rho_h (before 0.8) */
            if (!isnan(rk))
                snprintf(jrho, sizeof jrho, "%.8g", rk);
            fprintf(f, "%s{\"loading\": \"%s\", \"e3_growth\": %s, \"case\": %s, \"path\": \"%s\", \"path_value\": %.10g, "
                    "\"eps_xx\": %.10g, \"eps_yy\": %.10g, \"mode\": \"%s\", \"kh\": %.8g, \"rho_h\": %s, \"model\": \"%s\", "
                    "\"steps\": %d, \"seconds\": %.3f%s}",
                    k ? ", " : "", fol_tissue_loading_name(ld[k]), e3[k] ? "true" : "false", jcas, pa[k] ? "ratio" : "eta",
                    pv[k], ex[k], ey[k], fol_mode_name(mo[k]), kh[k], jrho, mname, st[k], sec[k], ap);
        } else {
            fprintf(f, "  %-3zu %-15s %-3s %-4s %-10s %-10.6g %-10.6g %-13s %-7.4g %-7.4g %-7s %-5d %*.2f%s\n", k,
                    fol_tissue_loading_name(ld[k]), e3[k] ? "yes" : "no", cas, pth, ex[k], ey[k], fol_mode_name(mo[k]),
                    kh[k], rk, mname, st[k], post ? -6 : 0, sec[k], ap);
        }
    }
    if (ok && !json) /* the path's convention, the options' one */
        fputs("  path: ratio C is eps_yy/eps_xx = C, eta E holds eps_yy = 1 - E (as --eps-ratio, --eta)\n", f);
    for (int m = 0; ok && !json && m < 4; m++) /* the modes of the table in words, once each */
        for (size_t k = 0; k < n; k++)
            if (mo[k] == m) {
                fprintf(f, "  %s: %s\n", fol_mode_name(m), fol_mode_meaning(m));
                break;
            }
    if (ok && json)
        fputs("]", f);
    for (int i = 0; i < 11; i++)
        free(v[i]);
    free(amp);
    free(model);
    free(rho);
    fol_h5_close(&h);
}
