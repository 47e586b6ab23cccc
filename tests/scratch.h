/* Helpers of the suites that drive the folia command in a scratch directory, header-only
 * (each suite is its own executable): the directory, files in it, and the paths meson
 * passes in the environment. */
#ifndef FOLIA_TESTS_SCRATCH_H
#define FOLIA_TESTS_SCRATCH_H

#include <criterion/criterion.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

static char dir[256]; /* this suite's scratch directory (scratch_make in its setup) */

static inline void scratch_make(const char *tag)
{
    snprintf(dir, sizeof dir, "/tmp/folia_%s_XXXXXX", tag);
    cr_assert_not_null(mkdtemp(dir));
}

static inline void scratch_remove(void)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
}

static inline void write_file(const char *name, const char *text)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    cr_assert_not_null(f, "cannot write %s", path);
    fputs(text, f);
    fclose(f);
}

/* The file's text (empty if it is missing), in a buffer the next call reuses. */
static inline const char *read_file(const char *name)
{
    static char buf[1 << 16];
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "r");
    size_t n = f ? fread(buf, 1, sizeof buf - 1, f) : 0;
    buf[n] = '\0';
    if (f)
        fclose(f);
    return buf;
}

static inline int exists(const char *name)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    return access(path, F_OK) == 0;
}

static inline const char *env_path(const char *var)
{
    const char *v = getenv(var);
    cr_assert_not_null(v, "%s is not set (run through meson test)", var);
    return v;
}

/* The folia executable and the source tree under test. */
static inline const char *exe(void) { return env_path("FOLIA_EXE"); }
static inline const char *src(void) { return env_path("FOLIA_SOURCE_ROOT"); }


/* Run a shell command (printf-style) in dir, its stdout and stderr into out (cap bytes,
 * NUL-terminated); its exit status, -1 when a signal ended it. */
static inline int scratch_sh(char *out, size_t cap, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static inline int scratch_sh(char *out, size_t cap, const char *fmt, ...)
{
    static char body[16000], cmd[16384];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(body, sizeof body, fmt, ap);
    va_end(ap);
    snprintf(cmd, sizeof cmd, "cd %s && { %s ; } 2>&1", dir, body);
    FILE *p = popen(cmd, "r");
    cr_assert_not_null(p, "popen: %s", cmd);
    size_t n = fread(out, 1, cap - 1, p);
    out[n] = '\0';
    int st = pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

#endif
