/* folia tissue: one onset point of the numerical bilayer (Section 2.3, Fig 8). */
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <gsl/gsl_errno.h>

#include "cli.h"
#include "folia/params.h"
#include "folia/stability.h"
#include "folia/tissue.h"

static void usage(FILE *f)
{
    fputs("usage: folia tissue --mu-ratio R (--eta E | --eps-ratio C)\n"
          "                    [--loading compression|film-growth|bilayer-growth] [--e3-growth]\n"
          "                    [--set tissue.KEY=VALUE]... [--json]\n"
          "\n"
          "Onset of wrinkling of the numerical film/substrate bilayer: neo-Hookean layers\n"
          "(mu_f / mu_s = R, nearly incompressible) on quadratic B-splines.  Two models\n"
          "(tissue.model = auto|reduced|cell; auto: the reduced one, which answers every\n"
          "onset of this command):\n"
          "  reduced  the prestate is homogeneous in the plane, so the incremental problem\n"
          "           separates into waves exp(i (k1 X1 + k2 X2)): per wave vector a small\n"
          "           through-thickness problem on the cell's X3 B-splines whose stiffness turns\n"
          "           singular at the onset, minimised over the wave vector as `folia stability`\n"
          "           does (every mode and eps_ratio, ties, given growth; the cylinder's\n"
          "           axisymmetric prestate by Newton, then arc and axial waves; milliseconds).\n"
          "  cell     the periodic cell loaded step by step with Newton's method until the tangent\n"
          "           has a negative eigenvalue (MUMPS inertia, bisected on the load), the mode its\n"
          "           eigenvector (SLEPc), named from the top surface's Fourier content; one\n"
          "           wavelength of the analytical critical wave vector wide: plane strain in\n"
          "           (X1, X3) (tissue.dim = 2: waves along X1; eps_yy > eps_xx runs the mirror\n"
          "           image and reports uniaxial-x2; near equi-biaxial it names no mode, as it\n"
          "           cannot compare the competing ones) or 3-D (tissue.dim = 3, every mode).\n"
          "\n"
          "  --mu-ratio R    mu_f / mu_s, in [1, 1e4]\n"
          "  --eta E         eps_yy = 1 - E held, E in (0, 1]: plane strain is --eta 1\n"
          "  --eps-ratio C   eps_yy = C eps_xx, C in [0, 1e3]\n"
          "  --loading L     compression (default): the cell compressed through its boundary;\n"
          "                  film-growth: the film grows F^g = diag(1/(1 - eps_xx), 1/(1 - eps_yy), g3);\n"
          "                  bilayer-growth: film and substrate grow so\n"
          "  --e3-growth     growth also along X3, g3 = sqrt(g1 g2) (else g3 = 1)\n"
          "  --set tissue.KEY=VALUE   mesh and solver settings:\n",
          f);
    fol_tissue_write_keys(f);
    fputs("  --json          one JSON object: eps_xx, eps_yy, mode, kh, rho_h, mesh, eig_lo, eig_hi, ...\n"
          "\n"
          "eps_xx, eps_yy are the compressive strains at onset (growth: the equivalent strains\n"
          "1 - 1/g); kh, rho_h the mode's wave numbers times h in the film's stress-free\n"
          "configuration; eig_lo > 0 > eig_hi the smallest eigenvalue of the tangent at the ends\n"
          "of the final load bracket [t_lo, t_hi] (reduced: t (1 -+ tissue.tol), the stiffness of the\n"
          "critical wave); JSON model says which model answered, qh = |(kh, rho_h)|.  PETSc options (PETSC_OPTIONS) with prefix\n"
          "tissue_ reach the solvers, e.g. -tissue_snes_monitor.  Runs under mpirun -np N.\n",
          f);
    /* what the printed numbers mean (a block of its own, apart from the synopsis above) */
    fputs("\n"
          "n_neg: the cell's tangent's negative eigenvalues at t_hi (MUMPS inertia): 2 for one wave\n"
          "on the periodic cell (its cos/sin pair), more for a tie (several waves crossing together).\n"
          "\n"
          "Two kh: the cell's (kh_cell) is set by its width, one wavelength at the analytical\n"
          "critical wave number of the same path (kh_analytic, appendix A.2; tissue.kh overrides),\n"
          "measured like kh in the film's stress-free configuration (under growth kh_analytic / g1);\n"
          "the mode's (kh) is read from the top surface's Fourier content, and is kh_cell times\n"
          "the waves the mode has across the cell.  The analytical onset is that of compression:\n"
          "under a growth loading the gap to it is the loadings' difference, not the cell's error.\n"
          "\n"
          "The cell's mesh: tissue.nx elements per wavelength, nf through the film, ns through the\n"
          "substrate.  The default 24/3/24 puts a 2-D onset within about 0.05 % of the analytical\n"
          "one in about a second; in 3-D (tissue.dim = 3) 16/2/16 is about 1 % accurate and takes\n"
          "about a minute and 1 GB a point (doc/tissue.md: the convergence and cost tables).\n"
          "SIGINT/SIGTERM stop a point at once (exit status 130): one point keeps no checkpoint.\n",
          f);
}

/* A cell's point takes seconds (plane strain) to minutes (3-D): a line per load step on
 * stderr, with the bisection's steps left and their cost at the pace so far. */
static void progress(void *ctx, int steps, double t_lo, double t_hi, int steps_left, double seconds)
{
    (void)ctx;
    if (steps_left < 0)
        fprintf(stderr, "folia tissue: load step %d: stable up to t = %.6g, still walking up (%.1f s)\n", steps, t_lo,
                seconds);
    else
        fprintf(stderr,
                "folia tissue: load step %d: onset in t = [%.6g, %.6g], about %d steps left (%.1f s, about %.0f s "
                "more)\n",
                steps, t_lo, t_hi, steps_left, seconds, steps > 0 ? steps_left * seconds / steps : 0.0);
}

static int parse(int argc, char **argv, fol_tissue_params *p, int *json)
{
    static const struct option opts[] = {
        {"mu-ratio", required_argument, NULL, 'm'}, {"eta", required_argument, NULL, 'e'},
        {"eps-ratio", required_argument, NULL, 'c'}, {"loading", required_argument, NULL, 'l'},
        {"e3-growth", no_argument, NULL, '3'},       {"set", required_argument, NULL, 's'},
        {"json", no_argument, NULL, 'j'},            {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    int have_mu = 0, have_eta = 0, have_c = 0;
    fol_error err;
    optind = 1;
    opterr = 0;
    for (;;) {
        int o = getopt_long(argc, argv, "", opts, NULL);
        if (o == -1)
            break;
        switch (o) {
        case 'm':
            if (fol_cli_parse_double(optarg, &p->mu_ratio))
                return fol_cli_bad("tissue", "--mu-ratio: '%s' is not a number", optarg);
            have_mu = 1;
            break;
        case 'e':
        case 'c':
            if (fol_cli_parse_double(optarg, &p->path_value))
                return fol_cli_bad("tissue", "--%s: '%s' is not a number", o == 'e' ? "eta" : "eps-ratio", optarg);
            p->path = o == 'e' ? FOL_PATH_ETA : FOL_PATH_RATIO;
            *(o == 'e' ? &have_eta : &have_c) = 1;
            break;
        case 'l':
            if (!strcmp(optarg, "compression"))
                p->loading = FOL_TISSUE_COMPRESSION;
            else if (!strcmp(optarg, "film-growth"))
                p->loading = FOL_TISSUE_FILM_GROWTH;
            else if (!strcmp(optarg, "bilayer-growth"))
                p->loading = FOL_TISSUE_BILAYER_GROWTH;
            else
                return fol_cli_bad("tissue", "--loading: '%s' is not compression, film-growth or bilayer-growth", optarg);
            break;
        case '3':
            p->e3_growth = 1;
            break;
        case 's': {
            const char *eq = strchr(optarg, '=');
            if (strncmp(optarg, "tissue.", 7) || !eq)
                return fol_cli_bad("tissue", "--set '%s': expected tissue.KEY=VALUE", optarg);
            char key[64];
            snprintf(key, sizeof key, "%.*s", (int)(eq - optarg - 7), optarg + 7);
            if (fol_tissue_set(p, key, eq + 1, &err))
                return fol_cli_bad("tissue", "--set: %s", err.msg + strlen("tissue: ") * !strncmp(err.msg, "tissue: ", 8));
            break;
        }
        case 'j':
            *json = 1;
            break;
        case 'h':
            usage(stdout);
            return -1;
        default:
            return fol_cli_bad("tissue", "option '%s' is unknown or needs a value", argv[optind - 1]);
        }
    }
    if (optind < argc)
        return fol_cli_bad("tissue", "unexpected argument '%s'", argv[optind]);
    if (!have_mu)
        return fol_cli_bad("tissue", "--mu-ratio is required");
    if (have_eta + have_c != 1)
        return fol_cli_bad("tissue", "give exactly one of --eta and --eps-ratio");
    if (fol_tissue_check(p, &err)) {
        fprintf(stderr, "folia %s\n", err.msg);
        return 2;
    }
    return 0;
}

/* What the numbers above mean: the mode in words, the gap to the analytical onset (an error
 * only under compression, the analytical model's loading), n_neg. */
static void print_meaning(const fol_tissue_params *p, const fol_tissue_result *r, double err)
{
    printf("  mode %s: %s\n", fol_mode_name(r->mode), fol_mode_meaning(r->mode));
    if (p->loading != FOL_TISSUE_COMPRESSION)
        printf("  note: the analytical onset is compression's; under %s the %+.3f %% above is the\n"
               "        difference between the loadings, not an error\n",
               fol_tissue_loading_name(p->loading), 100.0 * err);
    if (r->n_neg > 0)
        printf("  n_neg = %d: the tangent's negative eigenvalues at t_hi\n", r->n_neg);
}

static void print(const fol_tissue_params *p, const fol_tissue_result *r, int json)
{
    const double err = (r->eps_xx - r->eps_analytic) / r->eps_analytic;
    if (json) {
        printf("{\"model\": \"%s\", \"mirrored\": %s, \"unresolved\": %s, \"evals\": %ld, \"qh\": %.8g, ",
               fol_tissue_model_name(r->model), r->mirrored ? "true" : "false", r->unresolved ? "true" : "false", r->evals,
               hypot(r->kh, r->rho_h));
        printf("\"eps_xx\": %.10g, \"eps_yy\": %.10g, \"mode\": \"%s\", \"kh\": %.8g, \"rho_h\": %.8g, "
               "\"wave_m\": [%d, %d], \"mode_fraction\": %.4f, \"mode_analytic\": \"%s\", \"tie\": %s, \"n_neg\": %d, \"mu_ratio\": %.10g, \"loading\": \"%s\", \"e3_growth\": %s, "
               "\"g\": [%.10g, %.10g, %.10g], \"t_lo\": %.10g, \"t_hi\": %.10g, \"eig_lo\": %.6g, \"eig_hi\": %.6g, "
               "\"mesh\": {\"dim\": %d, \"degree\": %d, \"el_x\": %d, \"el_y\": %d, \"el_z\": %d, \"dofs\": %ld, "
               "\"integration\": \"%s\", \"kh_cell\": %.8g}, "
               "\"eps_analytic\": %.10g, \"kh_analytic\": %.8g, \"rel_error\": %.4g, \"steps\": %d, "
               "\"newton_its\": %d, \"ranks\": %d, \"seconds\": %.3f}\n",
               r->eps_xx, r->eps_yy, fol_mode_name(r->mode), r->kh, r->rho_h, r->wave_m, r->wave_m2, r->mode_fraction,
               fol_mode_name(r->mode_analytic), r->tie ? "true" : "false", r->n_neg, p->mu_ratio,
               fol_tissue_loading_name(p->loading), p->e3_growth ? "true" : "false", r->g[0], r->g[1], r->g[2],
               r->t_lo, r->t_hi, r->eig_lo, r->eig_hi, p->dim, p->degree, r->el_x, r->el_y, r->el_z, r->dofs,
               p->integration == FOL_TISSUE_SRI ? "sri" : "full", r->kh_cell, r->eps_analytic, r->kh_analytic, err,
               r->steps, r->newton_its, r->ranks, r->seconds);
        return;
    }
    printf("tissue onset for mu_f/mu_s = %g, %s%s, by the %s:\n", p->mu_ratio, fol_tissue_loading_name(p->loading),
           p->e3_growth ? " with e3 growth" : "",
           r->model == FOL_TISSUE_MODEL_REDUCED ? "reduced model (one Fourier mode at a time; tissue.model = cell for the cell)"
           : r->mirrored ? "cell (its mirror image: X1 <-> X2)" : "cell");
    printf("  eps_xx = %.8g  eps_yy = %.8g  (analytical, compression: eps_xx = %.8g; %+.3f %%)\n", r->eps_xx,
           r->eps_yy, r->eps_analytic, 100.0 * err);
    char cell_kh[48] = "";
    if (r->model == FOL_TISSUE_MODEL_CELL)
        snprintf(cell_kh, sizeof cell_kh, "cell kh = %.6g; ", r->kh_cell);
    printf("  mode = %s%s  kh = %.6g  rho_h = %.6g  (%sanalytical: %s, kh = %.6g, rho_h = %.6g)\n",
           r->unresolved ? "not named" : fol_mode_name(r->mode), r->tie ? " (tie: modes cross together)" : "", r->kh,
           r->rho_h, cell_kh, fol_mode_name(r->mode_analytic), r->kh_analytic, r->rho_analytic);
    if (r->unresolved)
        printf("  note: the analytical onset is %s%s, a wave the plane-strain cell cannot\n"
               "        take: it cannot compare the competing modes, so it names none; this is the\n"
               "        onset of the waves along its X1 (every mode: tissue.model = reduced, or\n"
               "        --set tissue.dim=3)\n",
               fol_mode_name(r->mode_analytic), r->tie_analytic ? " (a tie of directions)" : "");
    if (p->geometry == FOL_TISSUE_CYLINDER)
        printf("  %d wave%s across the %s of radius %g h\n", r->wave_m, r->wave_m == 1 ? "" : "s",
               p->angle >= 6.2831 ? "ring" : "sector", p->radius);
    printf("  growth g = (%.8g, %.8g, %.8g)\n", r->g[0], r->g[1], r->g[2]);
    print_meaning(p, r, err);
    printf("  bracket t = [%.8g, %.8g], smallest eigenvalue %.4g .. %.4g\n", r->t_lo, r->t_hi, r->eig_lo, r->eig_hi);
    if (r->model == FOL_TISSUE_MODEL_REDUCED)
        printf("  mesh: X3 only, degree %d, %d elements, %ld unknowns per wave vector, %s integration; %ld determinants\n",
               p->degree, r->el_z, r->dofs, p->integration == FOL_TISSUE_SRI ? "selective reduced" : "full", r->evals);
    else if (p->dim == 3)
        printf("  mesh: 3-D, degree %d, %d x %d x %d elements, %ld dofs, %s integration\n", p->degree, r->el_x,
               r->el_y, r->el_z, r->dofs, p->integration == FOL_TISSUE_SRI ? "selective reduced" : "full");
    else
        printf("  mesh: 2-D, degree %d, %d x %d elements, %ld dofs, %s integration\n", p->degree, r->el_x, r->el_z,
               r->dofs, p->integration == FOL_TISSUE_SRI ? "selective reduced" : "full");
    if (r->model == FOL_TISSUE_MODEL_REDUCED)
        printf("  %.3f s on one thread\n", r->seconds);
    else
        printf("  %d load steps, %d Newton iterations, %.2f s on %d process%s\n", r->steps, r->newton_its, r->seconds,
               r->ranks, r->ranks == 1 ? "" : "es");
}

/* SIGINT/SIGTERM: one point keeps no checkpoint, so stop at once and say so (rank 0). */
static volatile sig_atomic_t say_on_signal = 1;

static void on_signal(int sig)
{
    (void)sig;
    static const char msg[] = "\nfolia tissue: interrupted; nothing was saved (one point keeps no checkpoint: "
                              "a scene's tissue stage does, folia run)\n";
    if (say_on_signal && write(STDERR_FILENO, msg, sizeof msg - 1) < 0)
        _exit(130); /* the message could not be written: the status still says it */
    _exit(130);
}

int fol_cli_tissue(int argc, char **argv)
{
    fol_tissue_params p;
    fol_tissue_defaults(&p);
    int json = 0, rc = parse(argc, argv, &p, &json);
    if (rc)
        return rc < 0 ? 0 : rc;
    gsl_set_error_handler_off();
    fol_error err;
    fol_error_clear(&err);
    fol_tissue_result r;
    const int model = fol_tissue_model_for(&p, 0, &err);
    if (model < 0) {
        fprintf(stderr, "folia %s\n", err.msg);
        return fol_cli_exit_status(-model);
    }
    if (model == FOL_TISSUE_MODEL_REDUCED) { /* no PETSc, no MPI: under mpirun each rank
                                              * computes the point, the first prints it */
        const char *rank = getenv("OMPI_COMM_WORLD_RANK");
        if (!rank)
            rank = getenv("PMI_RANK");
        const int quiet = rank && strcmp(rank, "0");
        if ((rc = fol_tissue_reduced_onset(&p, &r, &err)) && !quiet)
            fprintf(stderr, "folia %s\n", err.msg);
        else if (!rc && !quiet)
            print(&p, &r, json);
        return fol_cli_exit_status(rc);
    }
    if ((rc = fol_tissue_init(&err))) {
        fprintf(stderr, "folia %s\n", err.msg);
        return fol_cli_exit_status(rc);
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    say_on_signal = fol_tissue_is_root();
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    rc = fol_tissue_onset_progress(&p, fol_tissue_is_root() ? progress : NULL, NULL, &r, &err);
    int root = fol_tissue_is_root();
    if (rc && root)
        fprintf(stderr, "folia %s\n", err.msg); /* the message starts "tissue: " */
    else if (!rc && root)
        print(&p, &r, json);
    fflush(stdout);
    fol_tissue_finalize();
    return fol_cli_exit_status(rc);
}
