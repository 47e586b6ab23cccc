/* folia vmf: division-plane statistics of a von Mises-Fisher distribution (Fig. 4).
 * Conventions (axes, cuts, angles, classes) are documented in include/folia/rng.h. */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "folia/params.h"
#include "folia/rng.h"

static const char *vmf_usage =
    "usage: folia vmf --kappa K --samples N [--seed S] [--sampler wood|inverse]\n"
    "                 [--bins B] [--json]\n"
    "\n"
    "Sample N division directions x ~ vMF(mu = e1, K) (eqn 5) and report, for the\n"
    "sagittal (X1-X3), transverse (X1-X2) and coronal (X2-X3) cuts, the histogram of the\n"
    "angle between the division plane's trace and the cut's first axis (X1, X1, X2),\n"
    "folded into [0, 90] degrees, and the fractions of horizontal (0-30), oblique (30-60)\n"
    "and vertical (60-90) planes with binomial standard errors.  X1 is anterior-posterior,\n"
    "X2 medial-lateral, X3 dorsal-ventral.\n"
    "\n"
    "  --kappa K      concentration, finite and >= 0 (0: uniform)\n"
    "  --samples N    number of directions, >= 1\n"
    "  --seed S       random seed (default 1); the stream is (S, 0, 0, planes): the planes\n"
    "                 stage's first kappa under [scene] seed = S\n"
    "  --sampler      wood (Ulrich-Wood, default, as the paper) or inverse (exact inverse CDF)\n"
    "  --bins B       histogram bins over [0, 90] degrees (default 18, max 360)\n"
    "  --json         one JSON object: cuts.<cut>.fractions = [h, o, v], .stderr, .histogram\n";

typedef struct vmf_opts {
    double kappa;
    unsigned long long samples, seed, bins;
    int sampler, json;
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
    *o = (vmf_opts){.kappa = NAN, .seed = 1, .bins = 18, .sampler = FOL_VMF_WOOD};
    optind = 1; /* getopt state is global: reset for this subcommand */
    opterr = 0;
    int ch;
    while ((ch = getopt_long(argc, argv, ":h", opts, NULL)) != -1) {
        switch (ch) {
        case 'k':
            if (fol_cli_parse_double(optarg, &o->kappa) || !isfinite(o->kappa) || o->kappa < 0.0)
                return fol_cli_bad("vmf", "--kappa must be a finite number >= 0, got '%s'", optarg);
            break;
        case 'n':
            if (fol_cli_parse_u64(optarg, &o->samples) || o->samples < 1 || o->samples > (1ull << 40))
                return fol_cli_bad("vmf", "--samples must be an integer in [1, 2^40], got '%s'", optarg);
            break;
        case 's':
            if (fol_cli_parse_u64(optarg, &o->seed))
                return fol_cli_bad("vmf", "--seed must be a non-negative integer, got '%s'", optarg);
            break;
        case 'm':
            if (!strcmp(optarg, "wood") || !strcmp(optarg, "inverse"))
                o->sampler = !strcmp(optarg, "wood") ? FOL_VMF_WOOD : FOL_VMF_INVERSE;
            else
                return fol_cli_bad("vmf", "--sampler must be 'wood' or 'inverse', got '%s'", optarg);
            break;
        case 'b':
            if (fol_cli_parse_u64(optarg, &o->bins) || o->bins < 1 || o->bins > FOL_PLANE_MAX_BINS)
                return fol_cli_bad("vmf", "--bins must be an integer in [1, 360], got '%s'", optarg);
            break;
        case 'j':
            o->json = 1;
            break;
        case 'h':
            fputs(vmf_usage, stdout);
            return 0;
        case ':':
            return fol_cli_bad("vmf", "option '%s' needs a value", argv[optind - 1]);
        default:
            return fol_cli_bad("vmf", "unknown option '%s'", argv[optind - 1]);
        }
    }
    if (optind < argc)
        return fol_cli_bad("vmf", "unexpected argument '%s'", argv[optind]);
    if (isnan(o->kappa))
        return fol_cli_bad("vmf", "--kappa K is required");
    if (o->samples == 0)
        return fol_cli_bad("vmf", "--samples N is required");
    return -1;
}

static void print_vmf(const vmf_opts *o, const fol_plane_stats *st)
{
    const char *sname = o->sampler == FOL_VMF_WOOD ? "wood" : "inverse";
    if (!o->json) {
        printf("vMF division planes: kappa %g, %llu samples, seed %llu, sampler %s, mu = e1\n",
               o->kappa, o->samples, o->seed, sname);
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
           o->kappa, o->samples, o->seed, sname, st->bins, 90.0 / st->bins);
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
    int rc = fol_rng_init(&r, (uint64_t)o.seed, 0, 0, FOL_STREAM_PLANES, &err);
    if (!rc)
        rc = fol_plane_stats_sample(&r, mu, o.kappa, o.sampler, (size_t)o.samples, (int)o.bins, NULL, st, &err);
    if (rc) {
        fprintf(stderr, "folia vmf: %s\n", err.msg);
        free(st);
        return fol_cli_exit_status(rc);
    }
    print_vmf(&o, st);
    free(st);
    return 0;
}
