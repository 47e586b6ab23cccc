/* folia vmf: division-plane statistics of a von Mises-Fisher distribution (Fig. 4).
 * Conventions (axes, cuts, angles, classes) are documented in include/folia/vmf.h. */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "folia/params.h"
#include "folia/vmf.h"
#include "folia/scene.h"

static const char *vmf_usage =
    "usage: folia vmf [--kappa K] [--samples N] [--seed S] [--sampler wood|inverse]\n"
    "                 [--bins B] [--json]\n"
    "\n"
    "Sample N division directions x ~ vMF(mu = e1, K) (eqn 5) and report, for the\n"
    "sagittal (X1-X3), transverse (X1-X2) and coronal (X2-X3) cuts, the histogram of the\n"
    "angle between the division plane's trace and the cut's first axis (X1, X1, X2),\n"
    "folded into [0, 90] degrees, and the fractions of horizontal (0-30), oblique (30-60)\n"
    "and vertical (60-90) planes with binomial standard errors.  X1 is anterior-posterior,\n"
    "X2 medial-lateral, X3 dorsal-ventral.  Each option is the scene parameter named,\n"
    "with its default and range (folia help scene): what the planes stage does for its\n"
    "first kappa.\n"
    "\n"
    "  --kappa K      [cells] kappa, one value (0: uniform)\n"
    "  --samples N    [planes] samples: number of directions\n"
    "  --seed S       [scene] seed; the stream is (S, 0, 0, planes)\n"
    "  --sampler      [cells] sampler: wood (Ulrich-Wood, as the paper) or inverse\n"
    "  --bins B       [planes] bins: histogram bins over [0, 90] degrees\n"
    "  --json         one JSON object: cuts.<cut>.fractions = [h, o, v], .stderr, .histogram\n";

typedef struct vmf_opts {
    fol_params p; /* the scene table's defaults, the options on top */
    int json;
} vmf_opts;

/* The options into *o: -1 to go on, else the exit status (help printed, or bad input). */
static int parse_vmf(int argc, char **argv, vmf_opts *o)
{
    static const struct option opts[] = {
        {"kappa", required_argument, NULL, 'k'},
        {"samples", required_argument, NULL, 'n'},
        {"seed", required_argument, NULL, 's'},
        {"sampler", required_argument, NULL, 'm'},
        {"bins", required_argument, NULL, 'b'},
        {"json", no_argument, NULL, 'j'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    static const struct { int ch; const char *option, *section, *key; } keys[] = {
        {'k', "--kappa", "cells", "kappa"},     {'n', "--samples", "planes", "samples"},
        {'s', "--seed", "scene", "seed"},       {'m', "--sampler", "cells", "sampler"},
        {'b', "--bins", "planes", "bins"}};
    memset(o, 0, sizeof *o);
    fol_params_defaults(&o->p);
    optind = 1; /* getopt state is global: reset for this subcommand */
    opterr = 0;
    int ch;
    fol_error err;
    while ((ch = getopt_long(argc, argv, ":h", opts, NULL)) != -1) {
        if (ch == 'j') {
            o->json = 1;
            continue;
        }
        if (ch == 'h') {
            fputs(vmf_usage, stdout);
            return 0;
        }
        if (ch == ':')
            return fol_cli_bad("vmf", "option '%s' needs a value", argv[optind - 1]);
        size_t k = 0;
        while (k < sizeof keys / sizeof *keys && keys[k].ch != ch)
            k++;
        if (k == sizeof keys / sizeof *keys)
            return fol_cli_bad("vmf", "unknown option '%s'", argv[optind - 1]);
        if (fol_scene_option(&o->p, keys[k].option, keys[k].section, keys[k].key, optarg, &err))
            return fol_cli_bad("vmf", "%s", err.msg);
    }
    if (optind < argc)
        return fol_cli_bad("vmf", "unexpected argument '%s'", argv[optind]);
    if (o->p.cells.n_kappa != 1)
        return fol_cli_bad("vmf", "--kappa takes one value (got %d)", o->p.cells.n_kappa);
    return -1;
}

static void print_vmf(const vmf_opts *o, const fol_plane_stats *st)
{
    const fol_params *p = &o->p;
    const char *sname = p->cells.sampler == FOL_VMF_WOOD ? "wood" : "inverse";
    double kappa = p->cells.kappa[0];
    unsigned long long samples = (unsigned long long)p->planes.samples, seed = (unsigned long long)p->seed;
    if (!o->json) {
        printf("vMF division planes: kappa %g, %llu samples, seed %llu, sampler %s, mu = e1\n",
               kappa, samples, seed, sname);
        printf("%-11s %22s %22s %22s\n", "cut", "horizontal 0-30", "oblique 30-60", "vertical 60-90");
        for (int c = 0; c < FOL_NCUTS; c++) {
            printf("%-11s", fol_cut_name(c));
            for (int k = 0; k < 3; k++)
                printf("   %8.5f +- %8.5f", st->fractions[c][k], st->stderr_[c][k]);
            printf("\n");
        }
        return;
    }
    printf("{\"kappa\": %.17g, \"samples\": %llu, \"seed\": %llu, \"sampler\": \"%s\", "
           "\"mu\": [1, 0, 0], \"bins\": %d, \"bin_width_deg\": %.17g, "
           "\"classes_deg\": [[0, 30], [30, 60], [60, 90]], \"cuts\": {",
           kappa, samples, seed, sname, st->bins, 90.0 / st->bins);
    for (int c = 0; c < FOL_NCUTS; c++) {
        printf("%s\"%s\": {\"fractions\": [%.17g, %.17g, %.17g], "
               "\"stderr\": [%.17g, %.17g, %.17g], \"degenerate\": %zu, \"histogram\": [",
               c ? ", " : "", fol_cut_name(c), st->fractions[c][0], st->fractions[c][1],
               st->fractions[c][2], st->stderr_[c][0], st->stderr_[c][1], st->stderr_[c][2],
               st->degenerate[c]);
        for (int b = 0; b < st->bins; b++)
            printf("%s%zu", b ? ", " : "", st->hist[c][b]);
        printf("]}");
    }
    printf("}}\n");
}

int fol_cli_vmf(int argc, char **argv)
{
    vmf_opts o;
    int status = parse_vmf(argc, argv, &o);
    if (status >= 0)
        return status;
    fol_error err = {0};
    fol_rng r;
    fol_plane_stats *st = malloc(sizeof *st);
    if (!st) {
        fprintf(stderr, "folia vmf: out of memory\n");
        return 1;
    }
    const double mu[3] = {1.0, 0.0, 0.0};
    const fol_params *p = &o.p;
    int rc = fol_rng_init(&r, p->seed, 0, 0, FOL_STREAM_PLANES, &err);
    if (!rc)
        rc = fol_plane_stats_sample(&r, mu, p->cells.kappa[0], p->cells.sampler, (size_t)p->planes.samples, p->planes.bins,
                                    NULL, st, &err);
    if (rc) {
        fprintf(stderr, "folia vmf: %s\n", err.msg);
        free(st);
        return fol_cli_exit_status(rc);
    }
    print_vmf(&o, st);
    free(st);
    return 0;
}
