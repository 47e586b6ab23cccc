/* folia run: a scene into a result file. */
#include <getopt.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "folia/run.h"
#include "folia/scene.h"
#include "folia/tissue.h"

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

static const char *usage =
    "usage: folia run SCENE [-o OUT.h5] [--threads N] [--seed S] [--set SECTION.KEY=VALUE]... [--quiet]\n"
    "       folia run --resume OUT.h5 [SCENE] [options]\n"
    "\n"
    "Runs the stages SCENE names and writes one HDF5 result (default: NAME.h5, NAME the\n"
    "scene's name).  --set overrides any scene parameter (repeatable, same checks as the\n"
    "file).  SIGINT/SIGTERM stop a run after writing OUT.h5.ckpt (finished clones and a\n"
    "clone in progress; the finished tissue points, also written after each point);\n"
    "--resume continues it (the scene is read from the checkpoint when SCENE is not\n"
    "given; only the stopping rules and checkpoint_minutes may differ).\n";

int fol_cli_run(int argc, char **argv)
{
    static const struct option opts[] = {
        {"output", required_argument, 0, 'o'}, {"threads", required_argument, 0, 't'},
        {"seed", required_argument, 0, 's'},   {"set", required_argument, 0, 'S'},
        {"quiet", no_argument, 0, 'q'},        {"resume", required_argument, 0, 'r'},
        {"help", no_argument, 0, 'h'},         {0, 0, 0, 0}};
    /* first thing: a signal during set-up must also end in a clean exit, not the default kill */
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    const char *output = NULL, *resume = NULL;
    int threads = 0, quiet = 0;
    char **sets = calloc((size_t)argc + 2, sizeof *sets);
    char seed_set[64] = "";
    int n_sets = 0;
    if (!sets)
        return 1;
    optind = 1;
    int c;
    while ((c = getopt_long(argc, argv, "o:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': output = optarg; break;
        case 't': {
            char *end;
            long v = strtol(optarg, &end, 10);
            if (*end || v < 1 || v > 1024) {
                fprintf(stderr, "folia run: --threads '%s': expected an integer in [1, 1024]\n", optarg);
                free(sets);
                return 2;
            }
            threads = (int)v;
            break;
        }
        case 's': snprintf(seed_set, sizeof seed_set, "scene.seed=%s", optarg); break;
        case 'S': sets[n_sets++] = optarg; break;
        case 'q': quiet = 1; break;
        case 'r': resume = optarg; break;
        case 'h': fputs(usage, stdout); free(sets); return 0;
        default: fputs(usage, stderr); free(sets); return 2;
        }
    }
    if (seed_set[0])
        sets[n_sets++] = seed_set; /* --seed wins over --set scene.seed */
    const char *scene_path = optind < argc ? argv[optind] : NULL;
    if (optind + 1 < argc) {
        fprintf(stderr, "folia run: unexpected argument '%s'\n%s", argv[optind + 1], usage);
        free(sets);
        return 2;
    }
    fol_error err = {0};
    fol_scene sc;
    int rc;
    char ckpt[4200];
    if (resume) {
        /* the result name is given; its checkpoint sits beside it */
        snprintf(ckpt, sizeof ckpt, "%s.ckpt", resume);
        if (!output)
            output = resume;
    }
    if (scene_path) {
        rc = fol_scene_load(&sc, scene_path, (const char *const *)sets, n_sets, &err);
    } else if (resume) {
        rc = fol_run_checkpoint_scene(&sc, ckpt, (const char *const *)sets, n_sets, &err);
    } else {
        fprintf(stderr, "folia run: no scene file given\n%s", usage);
        free(sets);
        return 2;
    }
    if (rc) {
        fprintf(stderr, "folia run: %s\n", err.msg);
        free(sets);
        return fol_cli_exit_status(rc);
    }
    char default_out[256];
    if (!output) {
        snprintf(default_out, sizeof default_out, "%s.h5", sc.p.name);
        output = default_out;
    }
    char cmdline[4096] = "folia";
    size_t used = 5;
    for (int i = 0; i < argc && used < sizeof cmdline; i++)
        used += (size_t)snprintf(cmdline + used, sizeof cmdline - used, " %s", argv[i]);

    fol_run_options o = {.output = output, .threads = threads, .progress = quiet ? NULL : stderr,
                         .resume = resume ? ckpt : NULL, .stop = &stop_requested, .command_line = cmdline};
    fol_run_summary sum;
    rc = fol_run(&sc, &o, &sum, &err);
    fol_tissue_finalize(); /* PETSc, if the tissue stage brought it up */
    fol_scene_free(&sc);
    free(sets);
    if (rc) {
        fprintf(stderr, "folia run: %s\n", err.msg);
        return rc == FOL_EINTERRUPT ? 130 : fol_cli_exit_status(rc);
    }
    if (!quiet)
        fprintf(stderr, "finished in %.1f s%s\n", sum.seconds, sum.warnings ? " (with warnings, see above)" : "");
    printf("result: %s\n", output);
    if (sum.xdmf[0])
        printf("xdmf: %s\n", sum.xdmf);
    if (sum.tissue_xdmf[0])
        printf("xdmf: %s\n", sum.tissue_xdmf);
    return 0;
}
