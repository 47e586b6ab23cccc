/* checkpoint: the checkpoint format, written during a run and read back by --resume
 * and `folia info`. */
#include "run/checkpoint.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "folia_config.h"
#include "core/hash.h"
#include "folia/io.h"
#include "core/progress.h"

#include "run/results.h"
#include "cells/step_record.h"

/* Checkpoint layout (see below and doc/results.md). */
#define CKPT_DONE_INDEX "/checkpoint/done/index"
#define CKPT_DONE_RECORDS "/checkpoint/done/records"
#define CKPT_SIM "/checkpoint/sim"
#define CKPT_FRAMES "/checkpoint/frames"

/* ---- checkpoints ------------------------------------------------------------------------
 * A checkpoint holds everything a run has finished and the one clone in progress:
 *   /checkpoint/done/index    (kappa, clone, history length) of every finished clone
 *   /checkpoint/done/records  their histories, in index order, with a length and checksum
 *   /checkpoint/sim           the clone in progress of a single-clone run (fol_sim blob),
 *                             attribute kappa_index
 *   /checkpoint/frames        (kappa, clone, step) of every frame so far, the frames
 *                             themselves where a result keeps them (/cells/...)
 * Clones of an ensemble are independent and deterministic, so a resumed ensemble runs
 * only the clones not in the index and ends bit for bit where an uninterrupted one does. */

#define HIST_MAGIC "FOLHIST2" /* 2: records field by field (1: raw structs) */

/* The finished clones (every kappa_result slot with a history) as an index of (kappa,
 * clone, records) and a blob: magic, record size, record count, the records in index
 * order (src/cells/step_record.h), FNV-1a checksum. */
static int write_done(run_ctx *x, fol_h5 *h, fol_error *err)
{
    const fol_params *p = x->p;
    size_t count = 0, records = 0;
    for (int ki = 0; ki < p->cells.n_kappa; ki++)
        for (int ci = 0; ci < x->kr[ki].n_clones; ci++)
            if (x->kr[ki].hist[ci]) {
                count++;
                records += x->kr[ki].len[ci];
            }
    int64_t *index = malloc((3 * count + 1) * sizeof *index);
    fol_wbuf b = {0};
    fol_wbuf_put(&b, HIST_MAGIC, 8);
    FOL_PUT(&b, (uint64_t)FOL_STEP_RECORD_BYTES);
    FOL_PUT(&b, (uint64_t)records);
    size_t k = 0;
    for (int ki = 0; ki < p->cells.n_kappa; ki++)
        for (int ci = 0; ci < x->kr[ki].n_clones; ci++)
            if (x->kr[ki].hist[ci]) {
                size_t n = x->kr[ki].len[ci];
                if (index) {
                    index[3 * k] = ki;
                    index[3 * k + 1] = ci;
                    index[3 * k + 2] = (int64_t)n;
                }
                k++;
                for (size_t i = 0; i < n; i++)
                    fol_step_record_put(&b, &x->kr[ki].hist[ci][i]);
            }
    if (!b.oom)
        FOL_PUT(&b, fol_fnv1a(FOL_FNV_INIT, b.p, b.len));
    int rc = FOL_OK;
    if (!index || b.oom)
        rc = fol_error_set(err, FOL_ENOMEM, "out of memory writing a checkpoint");
    size_t dims[2] = {count, 3};
    if (!rc) rc = fol_h5_group(h, "/checkpoint/done", err);
    if (!rc) rc = fol_h5_write_i64(h, CKPT_DONE_INDEX, index, 2, dims, err);
    if (!rc) rc = fol_h5_write_u8(h, CKPT_DONE_RECORDS, b.p, b.len, err);
    free(index);
    free(b.p);
    return rc;
}

/* The header of write_done's blob checked; *records its record count. */
static int check_done_blob(const fol_h5 *h, const uint8_t *blob, size_t bytes, size_t ni, uint64_t *records,
                           fol_error *err)
{
    size_t head = 8 + 2 * sizeof(uint64_t);
    uint64_t u[2], sum;
    if (ni % 3 || bytes < head + sizeof sum || memcmp(blob, HIST_MAGIC, 8))
        return fol_error_set(err, FOL_EINPUT, "%s: the finished clones' histories are truncated or corrupted", h->path);
    memcpy(u, blob + 8, sizeof u);
    memcpy(&sum, blob + bytes - sizeof sum, sizeof sum);
    if (u[0] != FOL_STEP_RECORD_BYTES || u[1] > (bytes - head) / FOL_STEP_RECORD_BYTES ||
        head + u[1] * FOL_STEP_RECORD_BYTES + sizeof sum != bytes)
        return fol_error_set(err, FOL_EINPUT, "%s: the finished clones' histories have the wrong size (written by another build?)",
                             h->path);
    if (fol_fnv1a(FOL_FNV_INIT, blob, bytes - sizeof sum) != sum)
        return fol_error_set(err, FOL_EINPUT, "%s: the finished clones' histories fail their checksum (corrupted)", h->path);
    *records = u[1];
    return FOL_OK;
}

/* Inverse of write_done, into x->kr (every slot checked before it is filled). */
static int read_done(run_ctx *x, fol_h5 *h, fol_error *err)
{
    int64_t *index = NULL;
    uint8_t *blob = NULL;
    size_t ni = 0, bytes = 0;
    uint64_t records = 0;
    int rc = fol_h5_read_array(h, CKPT_DONE_INDEX, 'l', (void **)&index, &ni, err);
    if (!rc) rc = fol_h5_read_u8(h, CKPT_DONE_RECORDS, &blob, &bytes, err);
    if (!rc) rc = check_done_blob(h, blob, bytes, ni, &records, err);
    fol_rbuf b = {blob, bytes, 8 + 2 * sizeof(uint64_t), 0};
    size_t total = 0;
    for (size_t k = 0; !rc && k < ni / 3; k++) {
        int64_t ki = index[3 * k], ci = index[3 * k + 1], n = index[3 * k + 2];
        if (ki < 0 || ki >= x->p->cells.n_kappa || ci < 0 || ci >= x->kr[ki].n_clones || n < 1 ||
            (uint64_t)n > records - total || x->kr[ki].hist[ci]) {
            rc = fol_error_set(err, FOL_EINPUT, "%s: finished clone %zu (kappa %lld, clone %lld, %lld records) does not fit the scene",
                               h->path, k, (long long)ki, (long long)ci, (long long)n);
            break;
        }
        fol_step_record *hist = malloc((size_t)n * sizeof *hist);
        if (!hist) {
            rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
            break;
        }
        for (int64_t i = 0; i < n; i++)
            fol_step_record_get(&b, &hist[i]);
        total += (size_t)n;
        x->kr[ki].hist[ci] = hist;
        x->kr[ki].len[ci] = (size_t)n;
    }
    if (!rc && total != records)
        rc = fol_error_set(err, FOL_EINPUT, "%s: the finished clones' index and histories disagree", h->path);
    free(index);
    free(blob);
    return rc;
}

/* Write the checkpoint: finished clones, frames and (s non-NULL) the clone in progress. */
int fol_ckpt_write(run_ctx *x, const fol_sim *s, int ki, fol_error *err)
{
    if (!x->writer) /* another MPI rank writes it */
        return FOL_OK;
    void *blob = NULL;
    size_t len = 0;
    int rc = s ? fol_sim_serialize(s, &blob, &len, err) : FOL_OK;
    if (rc)
        return rc;
    fol_h5 h;
    rc = fol_h5_create(&h, x->ckpt_path, err);
    if (!rc) rc = fol_results_write_provenance(x, &h, "checkpoint", err);
    if (!rc) rc = fol_h5_group(&h, "/checkpoint", err);
    if (!rc && s) rc = fol_h5_write_u8(&h, CKPT_SIM, blob, len, err);
    if (!rc && s) rc = fol_h5_attr_i64(&h, CKPT_SIM, "kappa_index", ki, err);
    if (!rc) rc = write_done(x, &h, err);
    if (!rc) {
        int64_t *list = malloc((3 * x->frames.n + 1) * sizeof *list);
        if (!list)
            rc = fol_error_set(err, FOL_ENOMEM, "out of memory");
        for (size_t i = 0; list && i < x->frames.n; i++) {
            list[3 * i] = x->frames.v[i].kappa_index;
            list[3 * i + 1] = x->frames.v[i].clone_index;
            list[3 * i + 2] = x->frames.v[i].step;
        }
        size_t dims[2] = {x->frames.n, 3};
        if (list)
            rc = fol_h5_write_i64(&h, CKPT_FRAMES, list, 2, dims, err);
        free(list);
    }
    if (!rc) rc = fol_frames_write(&h, &x->frames, err);
    if (!rc && x->tissue.n) rc = fol_results_write_tissue(&h, x, "/checkpoint/tissue", err);
    free(blob);
    if (!rc)
        rc = fol_h5_commit(&h, err);
    else
        fol_h5_abort(&h);
    x->last_ckpt = fol_wall_seconds();
    if (rc)
        return fol_error_prefix(err, "checkpoint not written (the previous one is kept): ");
    snprintf(x->sum->checkpoint, sizeof x->sum->checkpoint, "%s", x->ckpt_path);
    return FOL_OK;
}

int fol_ckpt_due(const run_ctx *x)
{
    return x->p->out.checkpoint_min > 0 && fol_wall_seconds() - x->last_ckpt > 60 * x->p->out.checkpoint_min;
}

int fol_ckpt_load(run_ctx *x, fol_sim **s, int *ki, fol_error *err)
{
    fol_h5 h;
    int rc = fol_h5_open_read(&h, x->o->resume, err);
    if (rc)
        return fol_error_prefix(err, "cannot resume: ");
    char *kind = NULL, *version = NULL, *resolved = NULL;
    rc = fol_h5_read_attr_text(&h, "/", "kind", &kind, err);
    if (!rc && strcmp(kind, "checkpoint"))
        rc = fol_error_set(err, FOL_EINPUT, "%s: is a %s file, not a checkpoint", x->o->resume, kind);
    if (!rc) rc = fol_h5_read_attr_text(&h, "/", "folia_version", &version, err);
    if (!rc && strcmp(version, FOL_VERSION))
        rc = fol_error_set(err, FOL_EINPUT, "%s: checkpoint written by folia %s; this is folia %s", x->o->resume, version,
                           FOL_VERSION);
    if (!rc) rc = fol_h5_read_text(&h, "/scene/resolved", &resolved, err);
    if (!rc) {
        /* the same scene, except perhaps its stopping rules (raise a target, go on) */
        fol_scene saved;
        rc = fol_scene_parse(&saved, resolved, "the checkpoint's scene", NULL, 0, err);
        if (!rc) {
            rc = fol_scene_check_resume(&saved, x->sc, err);
            fol_scene_free(&saved);
        }
        if (rc)
            fol_error_prefix(err, "%s: ", x->o->resume);
    }
    uint8_t *blob = NULL;
    size_t len = 0;
    *ki = -1;
    if (!rc) rc = read_done(x, &h, err);
    if (!rc && fol_h5_exists(&h, CKPT_SIM)) { /* a single clone in progress */
        rc = fol_h5_read_u8(&h, CKPT_SIM, &blob, &len, err);
        if (!rc) rc = fol_sim_deserialize(s, x->p, blob, len, err);
        if (!rc) {
            *ki = fol_sim_kappa_index(*s);
            if (x->p->cells.clones != 1 || x->kr[*ki].hist[0])
                rc = fol_error_set(err, FOL_EINPUT, "%s: the clone in progress does not fit the scene (or finished already)",
                                   x->o->resume);
        }
    }
    if (!rc) rc = fol_frames_read(&x->frames, &h, CKPT_FRAMES, x->p->cells.n_kappa, x->p->cells.clones, err);
    if (rc && *s) {
        fol_sim_destroy(*s);
        *s = NULL;
    }
    free(blob);
    free(kind);
    free(version);
    free(resolved);
    fol_h5_close(&h);
    if (rc)
        fol_error_prefix(err, "cannot resume: ");
    return rc ? (rc == FOL_EIO ? FOL_EINPUT : rc) : FOL_OK;
}

/* What checkpoint h holds, in one line: the finished clones (of every kappa) and the one
 * in progress when its run has the cells stage, the finished tissue points and the point
 * in progress when it has the tissue stage. */
static void holdings(fol_h5 *h, char *buf, size_t len)
{
    char *stages = NULL;
    int cells = 1, tissue = 1; /* both when the stages cannot be read */
    if (!fol_h5_read_attr_text(h, "/", "stages", &stages, NULL)) {
        cells = strstr(stages, "cells") != NULL;
        tissue = strstr(stages, "tissue") != NULL;
    }
    free(stages);
    size_t used = 0;
    buf[0] = '\0';
    int64_t *index = NULL;
    size_t n = 0;
    if (cells) {
        if (fol_h5_read_array(h, CKPT_DONE_INDEX, 'l', (void **)&index, &n, NULL) || n % 3)
            used += (size_t)snprintf(buf + used, len - used, "finished clones unreadable");
        else
            used += (size_t)snprintf(buf + used, len - used, "%zu finished clone%s", n / 3, n == 3 ? "" : "s");
        for (size_t k = 0; index && !(n % 3) && k < n / 3 && used < len;) { /* per kappa, ascending */
            size_t m = k;
            while (m < n / 3 && index[3 * m] == index[3 * k])
                m++;
            used += (size_t)snprintf(buf + used, len - used, "%skappa_%lld: %zu", k ? ", " : " (", (long long)index[3 * k],
                                     m - k);
            k = m;
        }
        if (index && n && used < len)
            used += (size_t)snprintf(buf + used, len - used, ")");
        if (fol_h5_exists(h, CKPT_SIM) && used < len)
            used += (size_t)snprintf(buf + used, len - used, " and a clone in progress");
    }
    free(index);
    int32_t *pts = NULL;
    size_t np = 0;
    if (tissue && used < len) {
        if (fol_h5_read_array(h, "/checkpoint/tissue/point", 'i', (void **)&pts, &np, NULL))
            np = 0;
        used += (size_t)snprintf(buf + used, len - used, "%s%zu finished tissue point%s", used ? "; " : "", np,
                                 np == 1 ? "" : "s");
        double point = 0;
        if (fol_h5_exists(h, "/checkpoint/tissue/in_progress") &&
            !fol_h5_read_attr_f64(h, "/checkpoint/tissue/in_progress", "point", &point, NULL) && used < len)
            snprintf(buf + used, len - used, " and tissue point %d in progress", (int)point + 1);
    }
    free(pts);
}

int fol_ckpt_refuse_overwrite(const run_ctx *x, fol_error *err)
{
    char held[512] = "unreadable: not a checkpoint folia can open";
    fol_h5 h;
    if (!fol_h5_open_read(&h, x->ckpt_path, NULL)) {
        holdings(&h, held, sizeof held);
        fol_h5_close(&h);
    }
    return fol_error_set(err, FOL_EINPUT,
                         "%s is there, the checkpoint of an earlier run of %s that did not finish (it holds %s); "
                         "nothing was computed or deleted. Continue that run with `folia run --resume %s`, or start "
                         "over with --overwrite-checkpoint (the new run replaces the checkpoint)",
                         x->ckpt_path, x->o->output, held, x->o->output);
}

/* The tissue point in progress (src/run/tissue_results.c's IN_PROGRESS attributes), if any. */
static void describe_tissue_in_progress(fol_h5 *h, FILE *f, int json)
{
    const char *g = "/checkpoint/tissue/in_progress";
    char *phase = NULL;
    double point = 0, step = 0;
    if (!fol_h5_exists(h, g) || fol_h5_read_attr_text(h, g, "phase", &phase, NULL) ||
        fol_h5_read_attr_f64(h, g, "point", &point, NULL) || fol_h5_read_attr_f64(h, g, "step", &step, NULL)) {
        free(phase);
        return;
    }
    const int post = !strncmp(phase, "post", 4);
    if (json)
        fprintf(f, ", \"tissue_in_progress\": {\"point\": %d, \"phase\": \"%s\", \"step\": %d}", (int)point,
                post ? "post-buckling" : "onset", (int)step);
    else
        fprintf(f, "  tissue point %d in progress (%s, after %s %d)\n", (int)point + 1, phase,
                post ? "post-buckling step" : "load step", (int)step);
    free(phase);
}

/* For a checkpoint, what it holds in a run's terms: finished clones per kappa and
 * whether a clone is in progress; as text lines, or (json) as `, "checkpoint": {...}`
 * to close the object of fol_h5_summary. */
void fol_run_describe_checkpoint(const char *path, FILE *f, int json)
{
    fol_h5 h;
    if (fol_h5_open_read(&h, path, NULL))
        return;
    char *kind = NULL;
    if (fol_h5_read_attr_text(&h, "/", "kind", &kind, NULL) || strcmp(kind, "checkpoint")) {
        free(kind);
        fol_h5_close(&h);
        return;
    }
    char *stages = NULL;
    int cells = 1; /* a tissue-only run has no clones to speak of */
    if (!fol_h5_read_attr_text(&h, "/", "stages", &stages, NULL))
        cells = strstr(stages, "cells") != NULL;
    free(stages);
    int64_t *index = NULL;
    size_t n = 0;
    fputs(json ? ", \"checkpoint\": {" : "checkpoint:\n", f);
    if (cells) {
        int readable = !fol_h5_read_array(&h, CKPT_DONE_INDEX, 'l', (void **)&index, &n, NULL) && n % 3 == 0;
        int in_progress = fol_h5_exists(&h, CKPT_SIM);
        fputs(json ? "\"finished_clones\": " : "  finished clones  ", f);
        if (!readable) {
            fputs(json ? "null" : "(unreadable)\n", f);
        } else {
            fprintf(f, "%zu%s", n / 3, json ? ", \"finished_by_kappa_index\": {" : "");
            /* counts per kappa index, in the order the index lists them (kappa ascending) */
            for (size_t k = 0; k < n / 3;) {
                size_t m = k;
                while (m < n / 3 && index[3 * m] == index[3 * k])
                    m++;
                fprintf(f, json ? "%s\"%lld\": %zu" : "%skappa_%lld: %zu", k ? ", " : json ? "" : " (",
                        (long long)index[3 * k], m - k);
                k = m;
            }
            fputs(json ? "}" : n ? ")\n" : "\n", f);
        }
        if (json)
            fprintf(f, ", \"in_progress\": %s", in_progress ? "true" : "false");
        else
            fprintf(f, "  in progress      %s\n", in_progress ? "one clone (/checkpoint/sim)" : "none");
    }
    int32_t *pts = NULL;
    size_t np = 0;
    if (!fol_h5_read_array(&h, "/checkpoint/tissue/point", 'i', (void **)&pts, &np, NULL))
        fprintf(f, json ? "%s\"finished_tissue_points\": %zu" : "%s  tissue points    %zu finished\n",
                json && cells ? ", " : "", np);
    else if (!cells)
        fprintf(f, json ? "\"finished_tissue_points\": 0" : "  tissue points    none finished\n");
    free(pts);
    describe_tissue_in_progress(&h, f, json);
    size_t l = strlen(path);
    if (l > 5 && !strcmp(path + l - 5, ".ckpt")) {
        if (json) {
            char cmd[4200];
            snprintf(cmd, sizeof cmd, "folia run --resume %.*s", (int)(l - 5), path);
            fputs(", \"resume\": ", f);
            fol_json_string(f, cmd);
        } else
            fprintf(f, "  continue with    folia run --resume %.*s\n", (int)(l - 5), path);
    }
    if (json)
        fputs("}", f);
    free(index);
    free(kind);
    fol_h5_close(&h);
}

int fol_run_checkpoint_scene(fol_scene *sc, const char *ckpt, const char *const *sets, int n_sets,
                             fol_error *err)
{
    fol_h5 h;
    int rc = fol_h5_open_read(&h, ckpt, err);
    if (rc)
        return fol_error_prefix(err, "cannot resume: ");
    char *text = NULL, *as_read = NULL, *path = NULL;
    rc = fol_h5_read_text(&h, "/scene/resolved", &text, err);
    if (!rc) rc = fol_h5_read_text(&h, "/scene/text", &as_read, err);
    if (!rc) rc = fol_h5_read_attr_text(&h, "/", "scene_path", &path, err);
    fol_h5_close(&h);
    if (!rc)
        rc = fol_scene_parse(sc, text, ckpt, sets, n_sets, err);
    else
        fol_error_prefix(err, "cannot resume: ");
    if (!rc) {
        fol_scene_unused_options_only(sc); /* the resolved text sets every parameter */
        /* the parameters from the resolved text, the provenance as the first run wrote it:
         * /scene/text and scene_path of the result are the scene file's, as when it is named */
        free(sc->text);
        sc->text = as_read;
        as_read = NULL;
        snprintf(sc->path, sizeof sc->path, "%s", path);
    }
    free(text);
    free(as_read);
    free(path);
    return rc;
}
