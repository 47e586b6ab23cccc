/* Writes the binary seeds of the fuzz corpora (scripts/fuzz.sh runs it before fuzzing,
 * so the seeds match the checkpoint format and parameter hash of the code under test):
 *   DIR/h5raw/result.h5        a small result file (cells + fit, frames)
 *   DIR/h5raw/checkpoint.ckpt  a checkpoint of a single-clone run stopped by a "signal"
 *   DIR/sim/raw_N, fix_N    fol_sim_serialize blobs after N steps (mode bytes 0 and 1,
 *                           see fuzz_sim.c) */
#include <errno.h>
#include <signal.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "folia/run.h"
#include "folia/scene.h"
#include "folia/sim.h"

/* The scene of fuzz_sim.c (its parameter hash must match). */
static const char *sim_scene =
    "[scene]\nname = fuzz\nstages = cells\nseed = 3\n"
    "[cells]\ninitial = single\nkappa = 2\nstop_cells = 8\nstop_factor = 0\n";

static const char *run_scene =
    "[scene]\nname = seed\nstages = cells\nseed = 5\n"
    "[cells]\ninitial = single\nkappa = 2\nstop_cells = 8\nstop_factor = 0\nmax_steps = 2\n"
    "[output]\nframe_every = 0\nfinal_frame = true\n";

static int die(const char *what, const fol_error *err)
{
    fprintf(stderr, "mkseeds: %s: %s\n", what, err ? err->msg : strerror(errno));
    return 1;
}

static int write_blob(const char *path, int mode, const void *b, size_t n)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return 1;
    unsigned char m = (unsigned char)mode;
    int bad = fwrite(&m, 1, 1, f) != 1 || fwrite(b, 1, n, f) != n;
    return fclose(f) != 0 || bad;
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: mkseeds DIR\n");
        return 2;
    }
    char p[4096], q[4096];
    snprintf(p, sizeof p, "%s/h5raw", argv[1]);
    mkdir(argv[1], 0755);
    mkdir(p, 0755);
    snprintf(p, sizeof p, "%s/sim", argv[1]);
    mkdir(p, 0755);
    fol_error err = {0};
    fol_scene sc;
    if (fol_scene_parse(&sc, run_scene, "seed.ini", NULL, 0, &err))
        return die("scene", &err);
    /* result */
    snprintf(p, sizeof p, "%s/h5raw/result.h5", argv[1]);
    omp_set_num_threads(1); /* one thread: the library takes the caller's setting */
    fol_run_options o = {.output = p, .command_line = "mkseeds"};
    fol_run_summary sum;
    if (fol_run(&sc, &o, &sum, &err))
        return die("result run", &err);
    snprintf(q, sizeof q, "%s/h5raw/result.xmf", argv[1]);
    remove(q);
    /* checkpoint: a run told to stop before its first step checkpoints and returns */
    static volatile sig_atomic_t stop = 1;
    snprintf(p, sizeof p, "%s/h5raw/ck.h5", argv[1]);
    o.output = p;
    o.stop = &stop;
    if (fol_run(&sc, &o, &sum, &err) != FOL_EINTERRUPT)
        return die("checkpoint run", &err);
    snprintf(q, sizeof q, "%s/h5raw/checkpoint.ckpt", argv[1]);
    if (rename(sum.checkpoint, q))
        return die("rename checkpoint", NULL);
    fol_scene_free(&sc);
    /* sim blobs */
    if (fol_scene_parse(&sc, sim_scene, "sim.ini", NULL, 0, &err))
        return die("sim scene", &err);
    fol_sim *s;
    if (fol_sim_create(&s, &sc.p, 0, 0, &err))
        return die("sim", &err);
    for (int k = 0; k <= 6; k += 3) {
        while ((int)fol_sim_history_len(s) - 1 < k)
            if (fol_sim_step(s, NULL, &err))
                return die("step", &err);
        void *b;
        size_t n;
        if (fol_sim_serialize(s, &b, &n, &err))
            return die("serialize", &err);
        snprintf(p, sizeof p, "%s/sim/raw_%d", argv[1], k);
        snprintf(q, sizeof q, "%s/sim/fix_%d", argv[1], k);
        if (write_blob(p, 0, b, n) || write_blob(q, 1, b, n))
            return die("write blob", NULL);
        free(b);
    }
    fol_sim_destroy(s);
    fol_scene_free(&sc);
    return 0;
}
