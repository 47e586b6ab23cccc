/* folia stability: wrinkling onset of a film on a substrate (appendix A.2, Fig 8). */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


#include "cli.h"
#include "folia/scene.h"
#include "folia/stability.h"

static const char *stab_usage =
    "usage: folia stability --mu-ratio R (--eta E | --eps-ratio C) [--json]\n"
    "                       [--root-tol T] [--min-tol T] [--grid N]\n"
    "\n"
    "Onset of wrinkling of an incompressible neo-Hookean film (shear modulus mu_f,\n"
    "thickness h) on a neo-Hookean half-space (mu_s), both compressed by the stretches\n"
    "lambda (X1) and eta (X2): the least compression at which some wave vector\n"
    "(k, rho) becomes unstable, minimised over all wave vectors.\n"
    "\n"
    "  --mu-ratio R    mu_f / mu_s, in [1, 1e6] (the scene's range)\n"
    "  --eta E         hold eta = E in (0, 1] and lower lambda from 1 (Fig 8 procedure)\n"
    "  --eps-ratio C   proportional path eps_yy = C eps_xx, C >= 0 (eps = 1 - stretch)\n"
    "  --root-tol T    relative tolerance of the onset strain (default 1e-10)\n"
    "  --min-tol T     tolerance of the wave-vector minimisation, in log|k|h (default 1e-5)\n"
    "  --grid N        coarse grid per wave-vector axis (default 8)\n"
    "  --json          one JSON object: eps_xx, eps_yy, lambda, eta, kh, rho_h, mode, tie\n"
    "\n"
    "kh and rho_h are reference wave numbers times h; mode is uniaxial-x1 (rho = 0),\n"
    "uniaxial-x2 (k = 0), checkerboard (k = rho) or oblique; tie = true when the\n"
    "modes tie within the tolerance (equi-biaxial onset).\n";

/* The options into *p, *json: -1 to go on, else the exit status (help, bad input). */
static int parse_stability(int argc, char **argv, fol_stab_params *pp, int *json_out)
{
    static const struct option opts[] = {
        {"mu-ratio", required_argument, NULL, 'm'},
        {"eta", required_argument, NULL, 'e'},
        {"eps-ratio", required_argument, NULL, 'c'},
        {"root-tol", required_argument, NULL, 'r'},
        {"min-tol", required_argument, NULL, 't'},
        {"grid", required_argument, NULL, 'g'},
        {"json", no_argument, NULL, 'j'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    /* each option is a [stability] parameter: its type, range and default are the table's */
    static const struct { int ch; const char *option, *key; } keys[] = {
        {'m', "--mu-ratio", "mu_ratio"}, {'e', "--eta", "eta"},         {'c', "--eps-ratio", "eps_ratio"},
        {'r', "--root-tol", "root_tol"}, {'t', "--min-tol", "min_tol"}, {'g', "--grid", "grid"}};
    fol_params all;
    fol_params_defaults(&all);
    int have_mu = 0, have_eta = 0, have_c = 0, json = 0;
    fol_error err;
    optind = 1;
    opterr = 0;
    for (int o; (o = getopt_long(argc, argv, "", opts, NULL)) != -1;) {
        if (o == 'h') {
            fputs(stab_usage, stdout);
            return 0;
        }
        if (o == 'j') {
            json = 1;
            continue;
        }
        size_t k = 0;
        while (k < sizeof keys / sizeof *keys && keys[k].ch != o)
            k++;
        if (k == sizeof keys / sizeof *keys)
            return fol_cli_bad("stability", "option '%s' is unknown or needs a value", argv[optind - 1]);
        if (fol_scene_option(&all, keys[k].option, "stability", keys[k].key, optarg, &err))
            return fol_cli_bad("stability", "%s", err.msg);
        have_mu |= o == 'm', have_eta |= o == 'e', have_c |= o == 'c';
    }
    if (optind < argc)
        return fol_cli_bad("stability", "unexpected argument '%s'", argv[optind]);
    if (!have_mu)
        return fol_cli_bad("stability", "--mu-ratio is required");
    if (have_eta == have_c)
        return fol_cli_bad("stability", "give exactly one of --eta and --eps-ratio");
    all.stab.path = have_eta ? FOL_PATH_ETA : FOL_PATH_RATIO;
    *pp = all.stab;
    *json_out = json;
    return -1;
}

int fol_cli_stability(int argc, char **argv)
{
    fol_stab_params p;
    int json = 0;
    int status = parse_stability(argc, argv, &p, &json);
    if (status >= 0)
        return status;
    double value = p.path == FOL_PATH_ETA ? p.eta : p.eps_ratio;
    fol_error err;
    fol_error_clear(&err);
    fol_onset o;
    int rc = fol_stability_onset(&p, p.path, value, 0, &o, &err);
    if (rc) {
        fprintf(stderr, "folia %s\n", err.msg);   /* the message starts "stability: " */
        return fol_cli_exit_status(rc);
    }
    if (json) {
        printf("{\"eps_xx\": %.17g, \"eps_yy\": %.17g, \"lambda\": %.17g, \"eta\": %.17g, "
               "\"kh\": %.17g, \"rho_h\": %.17g, \"mode\": \"%s\", \"mode_meaning\": \"%s\", \"tie\": %s, "
               "\"mu_ratio\": %.17g, \"path\": \"%s\", \"path_value\": %.17g, \"evals\": %ld}\n",
               o.eps_xx, o.eps_yy, o.lambda, o.eta, o.kh, o.rho_h, fol_mode_name(o.mode), fol_mode_meaning(o.mode),
               o.tie ? "true" : "false", p.mu_ratio, p.path == FOL_PATH_ETA ? "eta" : "ratio", value, o.evals);
    } else {
        printf("onset for mu_f/mu_s = %g (%s = %g):\n", p.mu_ratio, p.path == FOL_PATH_ETA ? "eta" : "eps_ratio", value);
        printf("  eps_xx = %.10g  eps_yy = %.10g\n", o.eps_xx, o.eps_yy);
        printf("  lambda = %.10g  eta = %.10g\n", o.lambda, o.eta);
        printf("  kh = %.8g  rho_h = %.8g\n", o.kh, o.rho_h);
        printf("  mode = %s%s\n", fol_mode_name(o.mode),
               o.tie ? " (tie: uniaxial and checkerboard modes are equally critical)" : "");
        printf("         %s\n", fol_mode_meaning(o.mode));
    }
    return 0;
}
