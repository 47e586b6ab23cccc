/* folia plot: the paper's figures from a result file.
 *
 * The figures are drawn by a Python script (python/folia_plot.py, installed as
 * share/folia/folia_plot.py) with matplotlib and h5py.  This command finds the script
 * and an interpreter that can import what the script needs, checks that the input is a
 * folia result, and runs the script with fork/execv (no shell). */
#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <hdf5.h>

#include "cli.h"
#include "folia/io.h"
#include "folia_config.h"

static const char *plot_usage =
    "usage: folia plot OUT.h5 [-o DIR] [--formats png,svg] [--dpi N]\n";

static const char *plot_help =
    "\n"
    "Writes the paper's figures for the stages OUT.h5 holds (one column wide, 3.5 in):\n"
    "  fig3_synchrony        Delta CN and its moving maximum per step (cells series)\n"
    "  fig4_division_planes  division-plane density per cut and horizontal/oblique/vertical\n"
    "                        fractions (planes stage)\n"
    "  fig5_clones           the final clone, cells as spheres coloured by clone label,\n"
    "                        one panel per kappa (cells frames)\n"
    "  fig6_growth_tensor    mean F_xx, F_yy, F_zz against mean det F, std band (fit)\n"
    "  fig7_anisotropy       final F_ii and eps_yy/eps_xx against 1/sqrt(kappa); kappa = 0\n"
    "                        is drawn at the right edge, marked inf (fit)\n"
    "  fig8_onset            wrinkling onset in (eps_xx, eps_yy), modes marked (stability),\n"
    "                        with the tissue stage's points, a marker per case (tissue)\n"
    "  fig9d_postbuckling    wrinkle amplitude against t/t_c per point and the deformed top\n"
    "                        of its last step (tissue stage with post_steps)\n"
    "  relaxation            relaxation iterations and residual per step (cells series)\n"
    "and prints the files written.\n"
    "\n"
    "options:\n"
    "  -o, --output DIR   directory for the figures (default: OUT-figures next to OUT.h5)\n"
    "  --formats LIST     comma-separated png, svg, pdf (default png,svg)\n"
    "  --dpi N            raster resolution (default 200: PNGs are 700 px wide)\n"
    "\n"
    "environment:\n"
    "  FOLIA_PYTHON       the interpreter (default /usr/bin/python3, else python3 on PATH);\n"
    "                     it needs h5py, numpy and matplotlib (Debian: python3-h5py,\n"
    "                     python3-numpy, python3-matplotlib)\n"
    "  FOLIA_PLOT_SCRIPT  the plotting script (default: the source tree's python/folia_plot.py,\n"
    "                     else the installed share/folia/folia_plot.py)\n";

static int is_file(const char *p)
{
    struct stat st;
    return p && stat(p, &st) == 0 && S_ISREG(st.st_mode);
}

static int is_exec(const char *p)
{
    return is_file(p) && access(p, X_OK) == 0;
}

/* The first executable NAME on PATH, into out. */
static int find_on_path(const char *name, char *out, size_t cap)
{
    const char *path = getenv("PATH");
    if (!path || !*path)
        return 0;
    const char *s = path;
    while (*s) {
        const char *e = strchr(s, ':');
        size_t n = e ? (size_t)(e - s) : strlen(s);
        if (n == 0)
            snprintf(out, cap, "./%s", name);
        else
            snprintf(out, cap, "%.*s/%s", (int)n, s, name);
        if (is_exec(out))
            return 1;
        if (!e)
            break;
        s = e + 1;
    }
    return 0;
}

static int find_python(char *out, size_t cap)
{
    const char *env = getenv("FOLIA_PYTHON");
    if (env && *env) {
        if (strchr(env, '/')) {
            if (!is_exec(env)) {
                fprintf(stderr, "folia plot: FOLIA_PYTHON=%s is not an executable file\n", env);
                return 0;
            }
            snprintf(out, cap, "%s", env);
            return 1;
        }
        if (!find_on_path(env, out, cap)) {
            fprintf(stderr, "folia plot: FOLIA_PYTHON=%s not found on PATH\n", env);
            return 0;
        }
        return 1;
    }
    if (is_exec("/usr/bin/python3")) {
        snprintf(out, cap, "/usr/bin/python3");
        return 1;
    }
    if (find_on_path("python3", out, cap))
        return 1;
    fputs("folia plot: no Python 3 interpreter: neither /usr/bin/python3 nor python3 on PATH\n"
          "  (Debian: apt-get install python3 python3-h5py python3-numpy python3-matplotlib,\n"
          "   or set FOLIA_PYTHON to an interpreter that has them)\n",
          stderr);
    return 0;
}

static int find_script(char *out, size_t cap)
{
    const char *env = getenv("FOLIA_PLOT_SCRIPT");
    if (env && *env) {
        if (!is_file(env)) {
            fprintf(stderr, "folia plot: FOLIA_PLOT_SCRIPT=%s: no such file\n", env);
            return 0;
        }
        snprintf(out, cap, "%s", env);
        return 1;
    }
    snprintf(out, cap, "%s/python/folia_plot.py", FOL_SOURCE_DIR);
    if (is_file(out))
        return 1;
    snprintf(out, cap, "%s/folia_plot.py", FOL_DATA_DIR);
    if (is_file(out))
        return 1;
    fprintf(stderr, "folia plot: the plotting script is missing: neither %s/python/folia_plot.py nor %s "
                    "exists (reinstall folia or set FOLIA_PLOT_SCRIPT)\n",
            FOL_SOURCE_DIR, out);
    return 0;
}

/* Run argv[0] with argv (no shell); stdout/stderr of the child are inherited unless
 * quiet (then both go to /dev/null).  Returns the exit status, 127 if it could not be
 * started, 128+signal if killed. */
static int spawn(char *const argv[], int quiet)
{
    fflush(stdout);
    fflush(stderr);
    pid_t pid = fork();
    if (pid < 0) {
        fprintf(stderr, "folia plot: fork failed: %s\n", strerror(errno));
        return -1;
    }
    if (pid == 0) {
        if (quiet) {
            FILE *nul = freopen("/dev/null", "w", stdout);
            (void)nul;
            nul = freopen("/dev/null", "w", stderr);
            (void)nul;
        }
        execv(argv[0], argv);
        if (!quiet)
            fprintf(stderr, "folia plot: cannot run %s: %s\n", argv[0], strerror(errno));
        _exit(127);
    }
    int st;
    while (waitpid(pid, &st, 0) < 0) {
        if (errno != EINTR) {
            fprintf(stderr, "folia plot: waitpid failed: %s\n", strerror(errno));
            return -1;
        }
    }
    if (WIFEXITED(st))
        return WEXITSTATUS(st);
    if (WIFSIGNALED(st))
        return 128 + WTERMSIG(st);
    return -1;
}

/* Check that python can find each module; name what is missing and its Debian package.
 * One interpreter run (finding, not importing, so it is quick): its exit status is a bit
 * mask of the modules that are missing. */
static int check_modules(const char *python)
{
    static const struct { const char *mod, *deb; } need[] = {
        {"h5py", "python3-h5py"}, {"numpy", "python3-numpy"}, {"matplotlib", "python3-matplotlib"}};
    char code[] = "import sys, importlib.util\n"
                  "r = 0\n"
                  "for i, n in enumerate(('h5py', 'numpy', 'matplotlib')):\n"
                  "    try:\n"
                  "        if importlib.util.find_spec(n) is None:\n"
                  "            r |= 1 << i\n"
                  "    except Exception:\n"
                  "        r |= 1 << i\n"
                  "sys.exit(r)\n";
    char *argv[] = {(char *)python, "-c", code, NULL};
    int rc = spawn(argv, 1);
    if (rc < 0 || rc > 7) {
        fprintf(stderr, "folia plot: cannot run the interpreter %s (status %d)\n", python, rc);
        return 0;
    }
    if (rc == 0)
        return 1;
    char missing[256] = "", pkgs[256] = "";
    for (int i = 0; i < 3; i++) {
        if (!(rc & (1 << i)))
            continue;
        size_t lm = strlen(missing), lp = strlen(pkgs);
        snprintf(missing + lm, sizeof missing - lm, "%s%s", lm ? ", " : "", need[i].mod);
        snprintf(pkgs + lp, sizeof pkgs - lp, " %s", need[i].deb);
    }
    fprintf(stderr,
            "folia plot: the interpreter %s cannot import %s\n"
            "  Debian: apt-get install%s (these belong to /usr/bin/python3),\n"
            "  or set FOLIA_PYTHON to an interpreter that has them\n",
            python, missing, pkgs);
    return 0;
}

/* Exit status 2 (with a message) unless path is a folia result file.  A kind attribute
 * this reader cannot decode (a variable-length string, not what folia writes) is left to
 * the script, which checks it again. */
static int check_result(const char *path)
{
    fol_error err = {0};
    fol_h5 h;
    if (fol_h5_open_read(&h, path, &err)) {
        fprintf(stderr, "folia plot: %s\n", err.msg);
        return 2;
    }
    int rc = 0;
    char *kind = NULL;
    if (H5Aexists_by_name((hid_t)h.file, "/", "folia_version", H5P_DEFAULT) <= 0) {
        fprintf(stderr, "folia plot: %s: an HDF5 file, but not a folia result (no folia_version attribute)\n",
                path);
        rc = 2;
    } else if (H5Aexists_by_name((hid_t)h.file, "/", "kind", H5P_DEFAULT) <= 0) {
        fprintf(stderr, "folia plot: %s: a folia file without a kind attribute, not a result file\n", path);
        rc = 2;
    } else if (!fol_h5_read_attr_text(&h, "/", "kind", &kind, &err) && strcmp(kind, "result")) {
        fprintf(stderr, "folia plot: %s: a folia %s, not a result file\n", path, kind);
        rc = 2;
    }
    free(kind);
    fol_h5_close(&h);
    return rc;
}

/* --formats: png, svg, pdf, comma-separated; 0 ok, else 2 with a message. */
static int check_formats(const char *list)
{
    const char *s = list;
    int n = 0;
    while (*s) {
        size_t l = strcspn(s, ",");
        if (!((l == 3 && (!strncmp(s, "png", 3) || !strncmp(s, "svg", 3) || !strncmp(s, "pdf", 3))))) {
            fprintf(stderr, "folia plot: --formats %s: unknown format '%.*s' (use png, svg, pdf)\n", list, (int)l, s);
            return 2;
        }
        n++;
        s += l;
        if (*s == ',')
            s++;
    }
    if (!n) {
        fputs("folia plot: --formats: empty list (use png, svg, pdf)\n", stderr);
        return 2;
    }
    return 0;
}

typedef struct plot_args {
    const char *outdir, *formats, *dpi, *file;
} plot_args;

/* The options into *a: -1 to go on, else the exit status (help printed, or bad input). */
static int parse_plot(int argc, char **argv, plot_args *a)
{
    static const struct option opts[] = {{"output", required_argument, 0, 'o'},
                                         {"formats", required_argument, 0, 'f'},
                                         {"dpi", required_argument, 0, 'd'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    *a = (plot_args){.formats = "png,svg", .dpi = "200"};
    int c;
    optind = 1;
    opterr = 0; /* messages start "folia plot: " */
    while ((c = getopt_long(argc, argv, "o:h", opts, NULL)) != -1) {
        switch (c) {
        case 'o': a->outdir = optarg; break;
        case 'f':
            if (check_formats(optarg))
                return 2;
            a->formats = optarg;
            break;
        case 'd': {
            char *end;
            double v = strtod(optarg, &end);
            if (end == optarg || *end || !(v >= 10 && v <= 2000)) {
                fprintf(stderr, "folia plot: --dpi %s: expected a number in [10, 2000]\n", optarg);
                return 2;
            }
            a->dpi = optarg;
            break;
        }
        case 'h':
            fputs(plot_usage, stdout);
            fputs(plot_help, stdout);
            return 0;
        default:
            return fol_cli_bad("plot", "option '%s' is unknown or needs a value", argv[optind - 1]);
        }
    }
    if (optind != argc - 1)
        return fol_cli_bad("plot", optind < argc ? "one result file expected, got '%s' too" : "no result file given",
                           optind < argc ? argv[argc - 1] : "");
    a->file = argv[optind];
    return -1;
}

int fol_cli_plot(int argc, char **argv)
{
    plot_args a;
    int rc = parse_plot(argc, argv, &a);
    if (rc >= 0)
        return rc;
    if ((rc = check_result(a.file)))
        return rc;
    char defdir[4200];
    if (!a.outdir) {
        size_t l = strlen(a.file);
        if (l > 3 && !strcmp(a.file + l - 3, ".h5"))
            l -= 3;
        snprintf(defdir, sizeof defdir, "%.*s-figures", (int)l, a.file);
        a.outdir = defdir;
    }
    if (!*a.outdir) {
        fputs("folia plot: -o: empty directory name\n", stderr);
        return 2;
    }
    char python[4096], script[4200];
    if (!find_python(python, sizeof python) || !check_modules(python) || !find_script(script, sizeof script))
        return 1;
    char fmt_arg[512], dpi_arg[64];
    snprintf(fmt_arg, sizeof fmt_arg, "--formats=%s", a.formats);
    snprintf(dpi_arg, sizeof dpi_arg, "--dpi=%s", a.dpi);
    /* "--" so that a file or directory name starting with '-' is not taken for an option */
    char *cargv[] = {python, script, fmt_arg, dpi_arg, "--", (char *)a.file, (char *)a.outdir, NULL};
    rc = spawn(cargv, 0);
    if (rc < 0 || rc == 127)
        return 1;
    if (rc >= 128) {
        fprintf(stderr, "folia plot: the plotting script was killed by signal %d\n", rc - 128);
        return 1;
    }
    return rc;
}
