/* folia command line: one function per subcommand; argv[0] is the subcommand name.
 * Each returns the process exit status: 0 ok, 2 bad input, 1 any other failure. */
#ifndef FOLIA_CLI_H
#define FOLIA_CLI_H

int fol_cli_run(int argc, char **argv);
int fol_cli_info(int argc, char **argv);
int fol_cli_vmf(int argc, char **argv);
int fol_cli_stability(int argc, char **argv);
int fol_cli_tissue(int argc, char **argv);
int fol_cli_plot(int argc, char **argv);
int fol_cli_export(int argc, char **argv);
/* `folia help scene SECTION`: that section's parameters wrapped for a terminal (extra: an
 * unexpected further argument, or NULL). */
int fol_cli_help_scene_section(const char *section, const char *extra);

/* A whole token as a number: 0, or -1 when malformed or out of range. */
int fol_cli_parse_double(const char *s, double *out);
int fol_cli_parse_u64(const char *s, unsigned long long *out);

/* "folia COMMAND: message" and a pointer to --help on stderr; returns 2. */
int fol_cli_bad(const char *command, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Exit status for a library status code: 0 ok, 2 bad input, 1 any other failure. */
int fol_cli_exit_status(int code);

#endif
