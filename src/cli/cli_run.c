/* folia run: a scene into a result file. */
#include <getopt.h>
#include <omp.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "folia/mpi.h"
#include "folia/kernel.h"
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
    "       folia run SCENE -o OUT.h5 --overwrite-checkpoint [options]\n"
    "\n"
    "Runs the stages SCENE names and writes one HDF5 result (default: NAME.h5, NAME the\n"
    "scene's name).  --set overrides any scene parameter (repeatable, same checks as the\n"
    "file).  SIGINT/SIGTERM stop a run after writing OUT.h5.ckpt (finished clones and a\n"
    "clone in progress; the finished tissue points, also written after each point, and the\n"
    "tissue point in progress: a signal takes effect at its next load step);\n"
    "--resume continues it (OUT.h5.ckpt is taken for OUT.h5 too; the scene is read from\n"
    "the checkpoint when SCENE is not given; only the stopping rules and\n"
    "checkpoint_minutes may differ).  Exit status 0, 2 bad input, 1 failure, 130\n"
    "interrupted (the checkpoint written).  Under\n"
    "`mpirun -np N` (or srun) the clones of every kappa are spread over the ranks and rank 0\n"
    "writes the one result, the same as one process's (doc/cluster.md).\n"
    "A run without --resume refuses to start (exit 2) while OUT.h5.ckpt exists, saying what\n"
    "it holds; --overwrite-checkpoint starts over, the new run replacing that checkpoint.\n"
    "The output's directory is proved writable before anything is computed.\n";

typedef struct run_args {
    const char *output, *resume, *scene_path;
    int threads, quiet, n_sets, overwrite_checkpoint;
    char **sets;        /* --set values */
    const char *seed;   /* --seed: set after the scene, so it wins over --set scene.seed */
} run_args;

/* The options into *a: -1 to go on, else the exit status (help printed, or bad input). */
static int parse_run_args(int argc, char **argv, run_args *a)
{
    static const struct option opts[] = {
        {"output", required_argument, 0, 'o'}, {"threads", required_argument, 0, 't'},
        {"seed", required_argument, 0, 's'},   {"set", required_argument, 0, 'S'},
        {"quiet", no_argument, 0, 'q'},        {"resume", required_argument, 0, 'r'},
        {"help", no_argument, 0, 'h'},         {"overwrite-checkpoint", no_argument, 0, 'W'},
        {0, 0, 0, 0}};
    optind = 1;
    opterr = 0; /* the message says "folia run: ", not getopt's "run: " */
    int c;
    while ((c = getopt_long(argc, argv, "o:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': a->output = optarg; break;
        case 't': {
            char *end;
            long v = strtol(optarg, &end, 10);
            if (*end || v < 1 || v > 1024) {
                fprintf(stderr, "folia run: --threads '%s': expected an integer in [1, 1024]\n", optarg);
                return 2;
            }
            a->threads = (int)v;
            break;
        }
        case 's': a->seed = optarg; break;
        case 'S': a->sets[a->n_sets++] = optarg; break;
        case 'q': a->quiet = 1; break;
        case 'r': a->resume = optarg; break;
        case 'W': a->overwrite_checkpoint = 1; break;
        case 'h': fputs(usage, stdout); return 0;
        default: return fol_cli_bad("run", "option '%s' is unknown or needs a value", argv[optind - 1]);
        }
    }
    a->scene_path = optind < argc ? argv[optind] : NULL;
    if (optind + 1 < argc) {
        fprintf(stderr, "folia run: unexpected argument '%s'\n%s", argv[optind + 1], usage);
        return 2;
    }
    if (a->resume && a->overwrite_checkpoint) {
        fprintf(stderr, "folia run: --resume continues the checkpoint, --overwrite-checkpoint starts over: give one\n");
        return 2;
    }
    if (!a->scene_path && !a->resume) {
        fprintf(stderr, "folia run: no scene file given\n%s", usage);
        return 2;
    }
    return -1;
}

/* The scene (from its file, or from the checkpoint beside the result being resumed). */
static int load_run_scene(const run_args *a, const char *ckpt, fol_scene *sc, fol_error *err)
{
    int rc = a->scene_path ? fol_scene_load(sc, a->scene_path, (const char *const *)a->sets, a->n_sets, err)
                           : fol_run_checkpoint_scene(sc, ckpt, (const char *const *)a->sets, a->n_sets, err);
    if (!rc && a->seed && (rc = fol_scene_option(&sc->p, "--seed", "scene", "seed", a->seed, err)))
        fol_scene_free(sc);
    return rc;
}

static void report(const fol_run_summary *sum, const char *output, int quiet)
{
    if (!quiet)
        fprintf(stderr, "folia run: finished in %.1f s%s\n", sum->seconds, sum->warnings ? " (with warnings, see above)" : "");
    printf("result: %s\n", output);
    if (sum->xdmf[0])
        printf("xdmf: %s\n", sum->xdmf);
    if (sum->tissue_xdmf[0])
        printf("xdmf: %s\n", sum->tissue_xdmf);
    if (sum->post_xdmf[0])
        printf("xdmf: %s\n", sum->post_xdmf);
}

/* The rank count an MPI launcher gave this process (mpirun, mpiexec, srun), 0 when none
 * did: OpenMPI's mpirun sets OMPI_COMM_WORLD_SIZE, MPICH's and Intel's PMI_SIZE, srun with
 * --mpi=pmix PMIX_RANK (SLURM_NTASKS the size).  The library reads no environment: the
 * command passes what it found as fol_run_options.mpi. */
static int launcher_ranks(int *rank)
{
    static const char *const size_vars[] = {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", NULL};
    static const char *const rank_vars[] = {"OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK", NULL};
    *rank = 0;
    for (int i = 0; rank_vars[i]; i++)
        if (getenv(rank_vars[i])) {
            *rank = atoi(getenv(rank_vars[i]));
            break;
        }
    for (int i = 0; size_vars[i]; i++)
        if (getenv(size_vars[i]))
            return atoi(getenv(size_vars[i]));
    if (getenv("PMIX_RANK")) /* a PMIx launch: the size from SLURM, else "several" */
        return getenv("SLURM_NTASKS") ? atoi(getenv("SLURM_NTASKS")) : 2;
    return 0;
}

int fol_cli_run(int argc, char **argv)
{
    /* first thing: a signal during set-up must also end in a clean exit, not the default kill */
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    run_args a = {.sets = calloc((size_t)argc + 2, sizeof(char *))};
    if (!a.sets)
        return 1;
    int status = parse_run_args(argc, argv, &a);
    if (status >= 0) {
        free(a.sets);
        return status;
    }
    char ckpt[4200] = "", default_out[256], cmdline[4096] = "folia";
    char result[4200];
    if (a.resume) { /* the result name is given; its checkpoint sits beside it */
        /* the checkpoint's own name is taken too: OUT.h5.ckpt resumes OUT.h5 (unless a
         * result really is called OUT.h5.ckpt, with its checkpoint beside it) */
        size_t l = strlen(a.resume);
        snprintf(ckpt, sizeof ckpt, "%s.ckpt", a.resume);
        if (l > 5 && !strcmp(a.resume + l - 5, ".ckpt") && access(ckpt, F_OK) != 0) {
            snprintf(result, sizeof result, "%.*s", (int)(l - 5), a.resume);
            snprintf(ckpt, sizeof ckpt, "%s", a.resume);
            a.resume = result;
        }
    }
    const char *output = a.output ? a.output : a.resume;
    fol_error err = {0};
    fol_scene sc;
    int launch_rank, ranks = launcher_ranks(&launch_rank);
    int rc = load_run_scene(&a, ckpt, &sc, &err);
    free(a.sets);
    if (rc) {
        if (launch_rank == 0) /* every rank reads the scene: one says what is wrong */
            fprintf(stderr, "folia run: %s\n", err.msg);
        return fol_cli_exit_status(rc);
    }
    if (!output) {
        snprintf(default_out, sizeof default_out, "%s.h5", sc.p.name);
        output = default_out;
    }
    size_t used = 5;
    for (int i = 0; i < argc && used < sizeof cmdline; i++)
        used += (size_t)snprintf(cmdline + used, sizeof cmdline - used, " %s", argv[i]);
    if (a.threads > 0)
        omp_set_num_threads(a.threads); /* the process's choice: the library takes it as given */
    const char *kernel = getenv("FOLIA_KERNEL"); /* checked by main() */
    fol_run_options o = {.output = output,
                         .kernel = kernel ? fol_peri_kernel_from_name(kernel) : FOL_KERNEL_AUTO,
                         .progress = a.quiet ? NULL : stderr,
                         .resume = a.resume ? ckpt : NULL,
                         .overwrite_checkpoint = a.overwrite_checkpoint,
                         .stop = &stop_requested,
                         .command_line = cmdline,
                         .name = "folia run",
                         .mpi = ranks > 1};
    fol_run_summary sum;
    rc = fol_run(&sc, &o, &sum, &err);
    /* under mpirun, rank 0 reports (before MPI is up, e.g. refused input, the launcher's rank) */
    const int root = fol_mpi_size() > 1 ? fol_mpi_rank() == 0 : launch_rank == 0;
    fol_scene_free(&sc);
    if (rc && root)
        fprintf(stderr, "folia run: %s\n", err.msg);
    if (!rc && root)
        report(&sum, output, a.quiet);
    /* Said before MPI ends: MPI_Finalize waits for every rank, so no rank exits (and has
     * mpirun end the job) before rank 0 has reported. */
    fflush(stdout);
    fflush(stderr);
    fol_tissue_finalize(); /* PETSc, if the tissue stage brought it up */
    fol_mpi_finalize();    /* MPI, if fol_run started it for the clones */
    if (rc)
        return rc == FOL_EINTERRUPT ? 130 : fol_cli_exit_status(rc);
    return 0;
}
