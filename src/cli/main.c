/* folia: the command. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "folia/kernel.h"
#include "cli.h"
#include "folia/error.h"
#include "folia/scene.h"
#include "folia_config.h"

/* The synopses are each command's own usage lines, word for word (a test compares them with
 * `folia help COMMAND` and the README). */
static const char *usage =
    "usage: folia COMMAND [ARGS]\n"
    "\n"
    "commands:\n"
    "  folia run SCENE [-o OUT.h5] [--threads N] [--seed S] [--set SECTION.KEY=VALUE]... [--quiet]\n"
    "  folia run --resume OUT.h5 [SCENE] [options]\n"
    "  folia run SCENE -o OUT.h5 --overwrite-checkpoint [options]\n"
    "      run the stages a scene names (cells, fit, stability, planes, tissue) into one HDF5\n"
    "      result; --resume continues a run from its checkpoint OUT.h5.ckpt\n"
    "  folia info OUT.h5 [--json]\n"
    "      a result or checkpoint file: provenance, scene as run, results per kappa, warnings,\n"
    "      quality, contents\n"
    "  folia export OUT.h5 [--csv DIR]\n"
    "      its tables as CSV files (header line, units) for plotting elsewhere\n"
    "  folia vmf [--kappa K] [--samples N] [--seed S] [--sampler wood|inverse]\n"
    "            [--bins B] [--json]\n"
    "      division-plane statistics of a von Mises-Fisher distribution (Fig 4)\n"
    "  folia stability --mu-ratio R (--eta E | --eps-ratio C) [--json]\n"
    "                  [--root-tol T] [--min-tol T] [--grid N]\n"
    "      wrinkling onset of a film on a substrate, analytical (Fig 8)\n"
    "  folia tissue --mu-ratio R (--eta E | --eps-ratio C)\n"
    "               [--loading compression|film-growth|bilayer-growth] [--e3-growth]\n"
    "               [--set tissue.KEY=VALUE]... [--json]\n"
    "      onset of the numerical bilayer (B-splines, Newton, inertia; PETSc, SLEPc)\n"
    "  folia plot OUT.h5 [-o DIR] [--formats png,svg] [--dpi N]\n"
    "      the paper's figures from a result file\n"
    "  folia help [COMMAND | scene [SECTION]]\n"
    "      this text, a command's help, the scene reference (Markdown, as in the README) or\n"
    "      one section of it for the terminal\n"
    "\n"
    "options: --help, --version.  Exit status: 0 ok, 2 bad input, 1 failure, 130 interrupted\n"
    "(SIGINT/SIGTERM: a run writes its checkpoint first).\n";

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "folia: no command given\n%s", usage);
        return 2;
    }
    const char *cmd = argv[1];
    const char *kernel = getenv("FOLIA_KERNEL");
    if (kernel && fol_peri_kernel_from_name(kernel) == FOL_KERNEL_AUTO) {
        fprintf(stderr, "folia: FOLIA_KERNEL is '%s'; expected portable, avx2 or avx512 "
                        "(or unset for the best this CPU runs)\n", kernel);
        return 2;
    }
    if (!strcmp(cmd, "--version") || !strcmp(cmd, "version")) {
        int want = kernel ? fol_peri_kernel_from_name(kernel) : FOL_KERNEL_AUTO;
        printf("folia %s (git %s)\nforce kernel: %s (FOLIA_KERNEL=portable|avx2|avx512 chooses; "
               "all give the same results)\n",
               FOL_VERSION, FOL_GIT_REV, fol_peri_kernel_name(fol_peri_kernel_resolve(want)));
        return 0;
    }
    if (!strcmp(cmd, "--help") || !strcmp(cmd, "-h")) {
        fputs(usage, stdout);
        return 0;
    }
    if (!strcmp(cmd, "help")) {
        if (argc > 2 && !strcmp(argv[2], "scene")) {
            if (argc > 3)
                return fol_cli_help_scene_section(argv[3], argc > 4 ? argv[4] : NULL);
            fol_scene_write_reference(stdout);
            return 0;
        }
        if (argc > 2) {
            char *hargv[] = {argv[2], "--help", NULL};
            if (!strcmp(argv[2], "run")) return fol_cli_run(2, hargv);
            if (!strcmp(argv[2], "info")) return fol_cli_info(2, hargv);
            if (!strcmp(argv[2], "vmf")) return fol_cli_vmf(2, hargv);
            if (!strcmp(argv[2], "stability")) return fol_cli_stability(2, hargv);
            if (!strcmp(argv[2], "tissue")) return fol_cli_tissue(2, hargv);
            if (!strcmp(argv[2], "plot")) return fol_cli_plot(2, hargv);
            if (!strcmp(argv[2], "export")) return fol_cli_export(2, hargv);
            fprintf(stderr, "folia help: unknown command '%s'\n", argv[2]);
            return 2;
        }
        fputs(usage, stdout);
        return 0;
    }
    if (!strcmp(cmd, "run")) return fol_cli_run(argc - 1, argv + 1);
    if (!strcmp(cmd, "info")) return fol_cli_info(argc - 1, argv + 1);
    if (!strcmp(cmd, "vmf")) return fol_cli_vmf(argc - 1, argv + 1);
    if (!strcmp(cmd, "stability")) return fol_cli_stability(argc - 1, argv + 1);
    if (!strcmp(cmd, "tissue")) return fol_cli_tissue(argc - 1, argv + 1);
    if (!strcmp(cmd, "plot")) return fol_cli_plot(argc - 1, argv + 1);
    if (!strcmp(cmd, "export")) return fol_cli_export(argc - 1, argv + 1);
    fprintf(stderr, "folia: unknown command '%s'\n\n%s", cmd, usage);
    return 2;
}
