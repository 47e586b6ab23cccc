/* folia info: what a result file holds. */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "folia/io.h"
#include "folia/run.h"

/* What the file means, for the summary (the library knows the layouts): the scene as run,
 * the results per kappa, the warnings, the clones' quality, the tissue onsets and what a
 * checkpoint holds. */
static void describe(const char *path, void *file, int json)
{
    fol_run_describe_scene(path, file, json);
    fol_run_describe_results(path, file, json);
    fol_run_describe_warnings(path, file, json);
    fol_run_describe_quality(path, file, json);
    fol_run_describe_tissue(path, file, json);
    fol_run_describe_checkpoint(path, file, json);
}

int fol_cli_info(int argc, char **argv)
{
    static const struct option opts[] = {{"json", no_argument, 0, 'j'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    int json = 0, c;
    optind = 1;
    opterr = 0; /* messages start "folia info: " */
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'j')
            json = 1;
        else if (c == 'h') {
            puts("usage: folia info OUT.h5 [--json]\n\nPrints what a result (or checkpoint) file holds: the provenance, the scene as run (the\n"
                 "parameters not at their default, after --set), per kappa value the clones, the mean\n"
                 "final F +- its standard error, det F, the strain ratio, the onset and its mode and the\n"
                 "plane fractions, the warnings with the clone and step they came from, the quality\n"
                 "flags, the tissue onsets, and the layout.  --json: the same as one JSON object.");
            return 0;
        } else {
            return fol_cli_bad("info", "option '%s' is unknown", argv[optind - 1]);
        }
    }
    if (optind != argc - 1)
        return fol_cli_bad("info", optind < argc ? "one file expected, got '%s' too" : "no file given",
                           optind < argc ? argv[argc - 1] : "");
    fol_error err = {0};
    int rc = fol_h5_summary(argv[optind], json, stdout, describe, &err);
    if (rc) {
        fprintf(stderr, "folia info: %s\n", err.msg);
        return fol_cli_exit_status(rc);
    }
    return 0;
}
