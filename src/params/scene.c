/* folia: scene files.  The text of a scene (a file, then --set overrides) parsed and
 * validated into fol_params with the parameter table (src/params/param_table.c), the
 * parameters no stage reads, the resolved text and the resume check. */
#include "folia/scene.h"
#include "folia/tissue_params.h"

#include "params/param_table.h"
#include "params/tissue_points.h"

#include <ctype.h>
#include <errno.h>
#include <ini.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

/* Resolved lines are wrapped before this many characters (inih reads lines of < 200). */
#define WRAP_AT 150

/* ---- sections and keys by name ---------------------------------------------------- */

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
    for (size_t i = 0; i < fol_param_nrows; i++)
        if (!strcmp(fol_param_rows[i].section, s))
            return 1;
    return 0;
}

static long find_param(const char *section, const char *key)
{
    for (size_t i = 0; i < fol_param_nrows; i++)
        if (!strcmp(fol_param_rows[i].section, section) && !strcmp(fol_param_rows[i].key, key))
            return (long)i;
    return -1;
}

/* " (did you mean 'x'?)" for the closest candidate within edit distance 2, else "". */
static void suggest_section(const char *s, char *buf, size_t len)
{
    buf[0] = '\0';
    int best = 3;
    for (size_t i = 0; i < fol_param_nrows; i++) {
        int d = edit_distance(s, fol_param_rows[i].section);
        if (d < best) {
            best = d;
            snprintf(buf, len, " (did you mean [%s]?)", fol_param_rows[i].section);
        }
    }
}

static void suggest_key(const char *section, const char *key, char *buf, size_t len)
{
    buf[0] = '\0';
    int best = 3;
    for (size_t i = 0; i < fol_param_nrows; i++) {
        int d = edit_distance(key, fol_param_rows[i].key);
        int same = !strcmp(section, fol_param_rows[i].section);
        if (!same && d > 0)
            continue; /* other sections: only exact names ("tol lives in [relax]") */
        if (d < best || (d == best && same)) {
            best = d;
            snprintf(buf, len, " (did you mean [%s] %s?)", fol_param_rows[i].section, fol_param_rows[i].key);
        }
    }
}

/* ---- parsing ---------------------------------------------------------------------- */

/* A scene file's errors are all reported, the first few of them (each file:line: what was
 * expected), so that one run shows what to fix, not one error at a time. */
#define SCENE_ERRORS_SHOWN 4

typedef struct parse_ctx {
    fol_scene *sc;
    const char *label;
    const char *cursor;  /* reader position in the text */
    int line;            /* line last handed to inih */
    int set_line[FOL_PARAM_MAX]; /* 0: default, >0: file line, -1: --set */
    fol_error *err;
    int failed;          /* errors found in the text so far (each kept below, up to a few) */
    struct { int line; char msg[FOL_ERROR_MSG_MAX]; } errors[SCENE_ERRORS_SHOWN];
    int indented;        /* the line last read starts with blank space: a continuation */
    long last;           /* parameter of the previous key line (-1: none) */
    char list[LIST_TEXT_MAX]; /* a list value gathered over continuation lines */
} parse_ctx;

/* The error just set in c->err, at line `line`, kept; parsing goes on. */
static void keep_error(parse_ctx *c, int line)
{
    if (c->failed < SCENE_ERRORS_SHOWN) {
        c->errors[c->failed].line = line;
        snprintf(c->errors[c->failed].msg, sizeof c->errors[c->failed].msg, "%s", c->err ? c->err->msg : "");
    }
    c->failed++;
}

/* The errors kept, in line order, as one message in c->err: the first alone when there is
 * one, else one a line and how many there were. */
static int report_errors(parse_ctx *c)
{
    int n = c->failed < SCENE_ERRORS_SHOWN ? c->failed : SCENE_ERRORS_SHOWN;
    for (int i = 1; i < n; i++) /* insertion sort: the few kept */
        for (int j = i; j > 0 && c->errors[j].line < c->errors[j - 1].line; j--) {
            int l = c->errors[j].line;
            char t[FOL_ERROR_MSG_MAX];
            memcpy(t, c->errors[j].msg, sizeof t);
            c->errors[j].line = c->errors[j - 1].line;
            memcpy(c->errors[j].msg, c->errors[j - 1].msg, sizeof t);
            c->errors[j - 1].line = l;
            memcpy(c->errors[j - 1].msg, t, sizeof t);
        }
    if (c->failed == 1)
        return fol_error_set(c->err, FOL_EINPUT, "%s", c->errors[0].msg);
    char all[FOL_ERROR_MSG_MAX] = "";
    size_t used = 0;
    int shown = 0;
    for (int i = 0; i < n; i++) { /* as many whole lines as the message holds */
        size_t l = strlen(c->errors[i].msg);
        if (used + l + 80 >= sizeof all)
            break;
        used += (size_t)snprintf(all + used, sizeof all - used, "%s\n", c->errors[i].msg);
        shown++;
    }
    if (shown < c->failed)
        return fol_error_set(c->err, FOL_EINPUT, "%s(%d errors in %s, the first %d shown)", all, c->failed, c->label, shown);
    return fol_error_set(c->err, FOL_EINPUT, "%s(%d errors in %s)", all, c->failed, c->label);
}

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
    char where[1100];
    snprintf(where, sizeof where, "%s:%d", c->label, c->line);
    char hint[160];
    if (!known_section(section))
        return 1; /* its header's line is reported (check_lines), not each key in it */
    long i = find_param(section, name);
    if (i < 0) {
        suggest_key(section, name, hint, sizeof hint);
        fol_error_set(c->err, FOL_EINPUT, "%s: unknown key '%s' in [%s]%s", where, name, section, hint);
        keep_error(c, c->line);
        c->last = -1;
        return 1;
    }
    /* A list may go on over indented lines (inih hands them over under the same key). */
    int cont = c->indented && c->last == i && fol_param_rows[i].type == T_LIST;
    if (c->set_line[i] > 0 && !cont) {
        fol_error_set(c->err, FOL_EINPUT, "%s: [%s] %s is set twice (first on line %d)", where, section, name,
                      c->set_line[i]);
        keep_error(c, c->line);
        return 1;
    }
    if (fol_param_rows[i].type == T_LIST) {
        size_t l = cont ? strlen(c->list) : 0;
        while (l > 0 && (c->list[l - 1] == ',' || isspace((unsigned char)c->list[l - 1])))
            l--; /* "0, 1," + "2" reads as "0, 1, 2" */
        if (l + strlen(value) + 3 >= sizeof c->list) {
            fol_error_set(c->err, FOL_EINPUT, "%s: [%s] %s: list too long", where, section, name);
            keep_error(c, c->line);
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
        if (fol_param_set(&c->sc->p, &fol_param_rows[i], now, where, c->err)) {
            keep_error(c, c->line);
            c->set_line[i] = cont ? c->set_line[i] : c->line;
            c->last = i;
            return 1;
        }
        if (!cont)
            c->set_line[i] = c->line;
        c->last = i;
        return 1;
    }
    if (fol_param_set(&c->sc->p, &fol_param_rows[i], value, where, c->err)) {
        keep_error(c, c->line);
        c->set_line[i] = c->line; /* set, if wrongly: a second line setting it is an error too */
        c->last = i;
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
        for (size_t k = 0; k < fol_param_npresets; k++) {
            long i = find_param(fol_param_presets[k].section, fol_param_presets[k].key);
            if (!c->set_line[i] && fol_param_set(p, &fol_param_rows[i], fol_param_presets[k].value[p->accuracy], "accuracy preset", err))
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
/* Returns FOL_EINPUT when a line is too long for inih to read (every error kept in c). */
static int check_lines(parse_ctx *c, const char *text)
{
    int line = 0, long_line = 0;
    const char *s = text;
    while (*s) {
        line++;
        const char *nl = strchr(s, '\n');
        size_t l = nl ? (size_t)(nl - s) : strlen(s);
        if (l > 190) {
            fol_error_set(c->err, FOL_EINPUT, "%s:%d: line is %zu characters long; at most 190 are allowed", c->label, line, l);
            keep_error(c, line);
            long_line = 1;
        }
        char buf[256];
        snprintf(buf, sizeof buf, "%.*s", (int)l, s);
        char *t = fol_param_trim(buf);
        if (*t == '[') {
            char *e = strchr(t, ']');
            if (e) {
                *e = '\0';
                char *name = fol_param_trim(t + 1);
                if (!known_section(name)) {
                    char hint[160];
                    suggest_section(name, hint, sizeof hint);
                    fol_error_set(c->err, FOL_EINPUT, "%s:%d: unknown section [%s]%s; sections are scene, mechanics, relax, cells, fit, stability, planes, tissue, output",
                                  c->label, line, name, hint);
                    keep_error(c, line);
                }
            }
        }
        s += l + (nl ? 1 : 0);
    }
    return long_line ? FOL_EINPUT : FOL_OK;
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
    char *section = fol_param_trim(buf), *key = fol_param_trim(dot + 1), *value = eq + 1;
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
    int rc = fol_param_set(&c->sc->p, &fol_param_rows[i], value, "--set", c->err);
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
    for (size_t i = 0; i < fol_param_nrows; i++) {
        const int line = sc->set_line[i];
        if (!line || (options_only && line > 0) || (read_by(&fol_param_rows[i]) & sc->p.stages))
            continue;
        char line_text[256], where[1100];
        if (line > 0)
            snprintf(where, sizeof where, "%s:%d", sc->path, line);
        else
            snprintf(where, sizeof where, "--set");
        int n = snprintf(line_text, sizeof line_text, "[%s] %s (%s)\n", fol_param_rows[i].section, fol_param_rows[i].key, where);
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
    return fol_param_set(p, &fol_param_rows[i], value, option, err);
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
        if (r > 0) { /* inih names its first syntax error only */
            fol_error_set(err, FOL_EINPUT, "%s:%d: not 'key = value', a [section] header or a comment", label, r);
            keep_error(&c, r);
        } else if (r < 0) {
            rc = fol_error_set(err, FOL_ENOMEM, "%s: could not parse (out of memory)", label);
        }
    }
    if (rc != FOL_ENOMEM && c.failed)
        rc = report_errors(&c);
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

/* ---- the resolved text and the resume check ----------------------------------------- */

char *fol_scene_resolved_text(const fol_scene *sc)
{
    size_t cap = 16384, used = 0;
    char *out = malloc(cap);
    if (!out)
        return NULL;
    const char *cur = "";
    char val[LIST_TEXT_MAX];
    for (size_t i = 0; i < fol_param_nrows; i++) {
        const param *q = &fol_param_rows[i];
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

int fol_scene_check_resume(const fol_scene *saved, const fol_scene *now, fol_error *err)
{
    static char a[LIST_TEXT_MAX], b[LIST_TEXT_MAX];
    for (size_t i = 0; i < fol_param_nrows; i++) {
        if (fol_param_rows[i].role == RESUMABLE)
            continue;
        fol_scene_format_value(&saved->p, i, a, sizeof a);
        fol_scene_format_value(&now->p, i, b, sizeof b);
        if (strcmp(a, b)) {
            /* the new value's origin: the option, the file's line, or the file (a default) */
            const int line = now->set_line ? now->set_line[i] : 0;
            char where[1100];
            if (line < 0)
                snprintf(where, sizeof where, "given by --set %s.%s", fol_param_rows[i].section, fol_param_rows[i].key);
            else if (line > 0)
                snprintf(where, sizeof where, "in %s:%d", now->path, line);
            else
                snprintf(where, sizeof where, "in %s (its default)", now->path);
            char may[256] = "";
            for (size_t k = 0; k < fol_param_nrows; k++)
                if (fol_param_rows[k].role == RESUMABLE)
                    snprintf(may + strlen(may), sizeof may - strlen(may), "%s%s.%s", may[0] ? ", " : "",
                             fol_param_rows[k].section, fol_param_rows[k].key);
            return fol_error_set(err, FOL_EINPUT,
                                 "checkpoint is from a different scene: %s.%s is %s in the "
                                 "checkpoint but %s %s (a resumed run may change only %s)",
                                 fol_param_rows[i].section, fol_param_rows[i].key, a, b, where, may);
        }
    }
    return FOL_OK;
}
