/* folia info: what a result file holds. */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "folia/io.h"
#include "folia/run.h"
#include "folia/scene.h"

/* The scene stored in a checkpoint (used by `folia run --resume` without SCENE). */
int fol_cli_scene_from_checkpoint(fol_scene *sc, const char *ckpt, const char *const *sets, int n_sets,
                                  fol_error *err)
{
    fol_h5 h;
    int rc = fol_h5_open_read(&h, ckpt, err);
    if (rc)
        return fol_error_prefix(err, "cannot resume: ");
    char *text = NULL;
    rc = fol_h5_read_text(&h, "/scene/resolved", &text, err);
    fol_h5_close(&h);
    if (rc)
        return fol_error_prefix(err, "cannot resume: ");
    rc = fol_scene_parse(sc, text, ckpt, sets, n_sets, err);
    free(text);
    return rc;
}

/* What a checkpoint holds, for the summary (run.c knows the layout). */
static void describe(const char *path, void *file, int json)
{
    fol_run_describe_quality(path, file, json);
    fol_run_describe_checkpoint(path, file, json);
}

int fol_cli_info(int argc, char **argv)
{
    static const struct option opts[] = {{"json", no_argument, 0, 'j'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    int json = 0, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'j')
            json = 1;
        else if (c == 'h') {
            puts("usage: folia info OUT.h5 [--json]\n\nPrints the provenance, the scene and the contents of a result file.");
            return 0;
        } else {
            fputs("usage: folia info OUT.h5 [--json]\n", stderr);
            return 2;
        }
    }
    if (optind != argc - 1) {
        fputs("usage: folia info OUT.h5 [--json]\n", stderr);
        return 2;
    }
    fol_error err = {0};
    int rc = fol_h5_summary(argv[optind], json, stdout, describe, &err);
    if (rc) {
        fprintf(stderr, "folia info: %s\n", err.msg);
        return fol_cli_exit_status(rc);
    }
    return 0;
}
