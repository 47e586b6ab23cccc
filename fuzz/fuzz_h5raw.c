/* libFuzzer target: reading a result or checkpoint file, from raw bytes (opt-in: this
 * mostly fuzzes libhdf5's own decoder, see README.md; fuzz_h5 is the default target).
 *
 * The input bytes are written to a file, which is then read the ways folia reads one:
 *   - `folia info` (fol_h5_summary, as text and as JSON);
 *   - `folia run --resume` without SCENE: the scene is parsed from /scene/resolved (as
 *     src/cli/cli_info.c does), and when that scene is a cheap single-clone run, fol_run
 *     resumes from the file (the checkpoint checks, /checkpoint/sim, the frames) and
 *     finishes the run into a scratch directory. */
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "folia/io.h"
#include "folia/run.h"
#include "folia/scene.h"

static char dir[256];
static char in_path[320], out_path[320];
static FILE *devnull;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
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
    return 0;
}

/* Remove everything a run may have left in the scratch directory except the input. */
static void clean_dir(void)
{
    DIR *d = opendir(dir);
    if (!d)
        return;
    struct dirent *e;
    char p[600];
    while ((e = readdir(d)))
        if (e->d_name[0] != '.' && strcmp(e->d_name, "in.h5.ckpt")) {
            snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
            unlink(p);
        }
    closedir(d);
}

static int cheap(const fol_params *p)
{
    double n0 = p->cells.initial == FOL_INIT_BLOCK ? (double)p->cells.block_n * p->cells.block_n * p->cells.block_n : 1;
    double stop = p->cells.stop_cells > 0 ? (double)p->cells.stop_cells : 1e300;
    if (p->cells.stop_factor > 0 && p->cells.stop_factor * n0 < stop)
        stop = p->cells.stop_factor * n0;
    return (p->stages & ~(FOL_STAGE_CELLS | FOL_STAGE_FIT)) == 0 && (p->stages & FOL_STAGE_CELLS) &&
           p->cells.n_kappa == 1 && p->cells.clones == 1 && n0 <= 8 && (stop <= 16 || p->cells.max_steps <= 20) &&
           p->relax.max_iter <= 20000;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    FILE *f = fopen(in_path, "wb");
    if (!f)
        abort();
    if (size && fwrite(data, 1, size, f) != size)
        abort();
    fclose(f);
    fol_error err = {0};
    if (fol_h5_summary(in_path, 0, devnull, &err) && !err.msg[0])
        abort();
    fol_error_clear(&err);
    (void)fol_h5_summary(in_path, 1, devnull, &err);

    fol_h5 h;
    if (fol_h5_open_read(&h, in_path, NULL))
        return 0;
    char *text = NULL;
    int rc = fol_h5_read_text(&h, "/scene/resolved", &text, NULL);
    fol_h5_close(&h);
    if (rc)
        return 0;
    fol_scene sc;
    rc = fol_scene_parse(&sc, text, in_path, NULL, 0, &err);
    free(text);
    if (rc)
        return 0;
    if (cheap(&sc.p)) {
        fol_run_options o = {.output = out_path, .threads = 1, .progress = NULL, .resume = in_path,
                             .stop = NULL, .command_line = "fuzz_h5"};
        fol_run_summary sum;
        fol_error_clear(&err);
        rc = fol_run(&sc, &o, &sum, &err);
        if (rc && !err.msg[0])
            abort();
        clean_dir();
    }
    fol_scene_free(&sc);
    return 0;
}
