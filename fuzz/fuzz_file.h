/* Shared by fuzz_h5 and fuzz_h5raw: what folia does with a result or checkpoint file it
 * is handed (`folia info`, then `folia run --resume` for scenes cheap enough to run). */
#ifndef FOLIA_FUZZ_FILE_H
#define FOLIA_FUZZ_FILE_H

#include <dirent.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "folia/io.h"
#include "folia/run.h"
#include "folia/scene.h"

/* The scratch directory of a fuzzer, its input file (in.h5.ckpt), the output a resume
 * writes, and /dev/null for summaries. */
static char dir[256], in_path[320], out_path[320];
static FILE *devnull;

static void fuzz_scratch_init(void)
{
    const char *t = getenv("TMPDIR");
    snprintf(dir, sizeof dir, "%s/folia_fuzz_h5_XXXXXX", t && *t ? t : "/tmp");
    if (!mkdtemp(dir)) {
        perror("fuzz_h5: mkdtemp");
        abort();
    }
    snprintf(in_path, sizeof in_path, "%s/in.h5.ckpt", dir);
    snprintf(out_path, sizeof out_path, "%s/out.h5", dir);
    devnull = fopen("/dev/null", "w");
    if (!devnull)
        abort();
}

/* Remove everything a run may have left in dir except the input and the base files. */
static void fuzz_clean_dir(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d)
        return;
    struct dirent *e;
    char p[600];
    while ((e = readdir(d)))
        if (e->d_name[0] != '.' && strcmp(e->d_name, "in.h5.ckpt") && strncmp(e->d_name, "base", 4)) {
            snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
            unlink(p);
        }
    closedir(d);
}

/* A scene small enough to resume on every fuzz input. */
static int fuzz_cheap(const fol_params *p)
{
    double n0 = p->cells.initial == FOL_INIT_BLOCK ? (double)p->cells.block_n * p->cells.block_n * p->cells.block_n : 1;
    double stop = p->cells.stop_cells > 0 ? (double)p->cells.stop_cells : 1e300;
    if (p->cells.stop_factor > 0 && p->cells.stop_factor * n0 < stop)
        stop = p->cells.stop_factor * n0;
    return (p->stages & ~(FOL_STAGE_CELLS | FOL_STAGE_FIT)) == 0 && (p->stages & FOL_STAGE_CELLS) &&
           p->cells.n_kappa == 1 && p->cells.clones == 1 && n0 <= 8 && (stop <= 16 || p->cells.max_steps <= 20) &&
           p->relax.max_iter <= 20000;
}

/* The checkpoint part of `folia info`. */
static void fuzz_describe(const char *path, void *file, int json)
{
    fol_run_describe_checkpoint(path, file, json);
}

/* Summarise in_path (text and JSON, with the checkpoint part, as `folia info` does), then
 * resume from it; any failure must come with a message (abort otherwise, so the fuzzer
 * reports it). */
static void fuzz_read_and_resume(const char *in_path, const char *out_path, const char *dir, FILE *devnull)
{
    fol_error err = {0};
    if (fol_h5_summary(in_path, 0, devnull, fuzz_describe, &err) && !err.msg[0])
        abort();
    fol_error_clear(&err);
    (void)fol_h5_summary(in_path, 1, devnull, fuzz_describe, &err);

    fol_scene sc;
    int rc = fol_run_checkpoint_scene(&sc, in_path, NULL, 0, &err);
    if (rc)
        return;
    if (fuzz_cheap(&sc.p)) {
        omp_set_num_threads(1); /* one thread: the library takes the caller's setting */
        fol_run_options o = {.output = out_path, .progress = NULL, .resume = in_path,
                             .stop = NULL, .command_line = "fuzz_h5"};
        fol_run_summary sum;
        fol_error_clear(&err);
        rc = fol_run(&sc, &o, &sum, &err);
        if (rc && !err.msg[0])
            abort();
        fuzz_clean_dir(dir);
    }
    fol_scene_free(&sc);
}

#endif
