/* cli_plot: placeholder until the plotting engineer's command lands (lead). */
#include <stdio.h>

#include "cli.h"

int fol_cli_plot(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    fputs("folia plot: not built yet\n", stderr);
    return 1;
}
