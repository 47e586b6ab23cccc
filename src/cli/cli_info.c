/* folia info: what a result file holds. */
#include <getopt.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "folia/io.h"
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

/* For a checkpoint, what it holds in a run's terms: finished clones per kappa and
 * whether a clone is in progress. */
static void checkpoint_summary(const char *path)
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
    int64_t *index = NULL;
    size_t n = 0;
    printf("checkpoint:\n  finished clones  ");
    if (fol_h5_read_array(&h, "/checkpoint/done/index", 'l', (void **)&index, &n, NULL) || n % 3) {
        printf("(unreadable)\n");
    } else {
        printf("%zu", n / 3);
        /* counts per kappa index, in the order the index lists them (kappa ascending) */
        for (size_t k = 0; k < n / 3;) {
            size_t m = k;
            while (m < n / 3 && index[3 * m] == index[3 * k])
                m++;
            printf("%skappa_%lld: %zu", k ? ", " : " (", (long long)index[3 * k], m - k);
            k = m;
        }
        printf("%s\n", n ? ")" : "");
    }
    printf("  in progress      %s\n", fol_h5_exists(&h, "/checkpoint/sim") ? "one clone (/checkpoint/sim)" : "none");
    size_t l = strlen(path);
    if (l > 5 && !strcmp(path + l - 5, ".ckpt"))
        printf("  continue with    folia run --resume %.*s\n", (int)(l - 5), path);
    free(index);
    free(kind);
    fol_h5_close(&h);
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
    int rc = fol_h5_summary(argv[optind], json, stdout, &err);
    if (rc) {
        fprintf(stderr, "folia info: %s\n", err.msg);
        return fol_cli_exit_status(rc);
    }
    if (!json)
        checkpoint_summary(argv[optind]);
    return 0;
}
