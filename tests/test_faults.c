/* Faults: kills, signals, unwritable and full disks, bad checkpoints, resource bounds.
 *
 * Every test drives the folia command (FOLIA_EXE) on a single-clone scene that takes a
 * couple of seconds and checkpoints every ~60 ms (output.checkpoint_minutes = 0.001).
 * "Bitwise equal" compares every dataset (type, shape, bytes) and every attribute of
 * every object below the root, plus the XDMF sidecar; the root's provenance attributes
 * (date, command line, wall time, ...) are not compared.
 *
 * The kill points are random; the seed is printed with any failure and FOLIA_FAULT_SEED
 * replays it. */
/* helpers unused by one of the two suites built from this file */
#pragma GCC diagnostic ignored "-Wunused-function"

#include <criterion/criterion.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <hdf5.h>
#include <pwd.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "folia/run.h"
#include "folia/scene.h"

static char dir[256];
static char log_text[65536];

#ifndef FAULT_CELLS
#define FAULT_CELLS 140 /* ~0.4 s uninterrupted on an idle machine; the kill suite (test_kill.c) uses more */
#endif
#ifndef FAULT_SUITE
#define FAULT_SUITE faults
#endif

static char scene_text[1024];

static void make_scene_text_cells(char *buf, size_t len, int seed_value, int cells)
{
    snprintf(buf, len,
             "; fault tests: one clone, frames every 10 steps, a checkpoint every ~60 ms\n"
             "[scene]\nname = faults\nstages = cells\nseed = %d\n"
             "[cells]\ninitial = single\nkappa = 2\nstop_cells = %d\nstop_factor = 0\n"
             "[output]\nframe_every = 10\nfinal_frame = true\ncheckpoint_minutes = 0.001\n",
             seed_value, cells);
}

static void make_scene_text(char *buf, size_t len, int seed_value)
{
    make_scene_text_cells(buf, len, seed_value, FAULT_CELLS);
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void path_in(char *buf, size_t len, const char *sub, const char *name)
{
    snprintf(buf, len, "%s/%s%s%s", dir, sub, *sub ? "/" : "", name);
}

static void mkdir_in(const char *sub)
{
    char p[512];
    path_in(p, sizeof p, sub, "");
    cr_assert(mkdir(p, 0755) == 0 || errno == EEXIST, "mkdir %s: %s", p, strerror(errno));
    path_in(p, sizeof p, sub, "s.ini");
    FILE *f = fopen(p, "w");
    cr_assert_not_null(f);
    fputs(scene_text, f);
    fclose(f);
}

static int exists_in(const char *sub, const char *name)
{
    char p[512];
    path_in(p, sizeof p, sub, name);
    return access(p, F_OK) == 0;
}

/* Buffers of slurp, freed by the suite's fini (also after a failed assertion, so the
 * sanitizer run reports no leaks of the test itself). */
static void *held[256];
static int n_held;

static void release_all(void)
{
    for (int i = 0; i < n_held; i++)
        free(held[i]);
    n_held = 0;
}

/* Whole file into memory (NULL if missing); *n its size.  Freed by release_all. */
static char *slurp(const char *path, size_t *n)
{
    *n = 0;
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long sz = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *b = malloc((size_t)sz + 1);
    *n = fread(b, 1, (size_t)sz, f);
    b[*n] = '\0';
    fclose(f);
    if (n_held < 256)
        held[n_held++] = b;
    return b;
}

static void write_bytes(const char *path, const void *b, size_t n)
{
    FILE *f = fopen(path, "wb");
    cr_assert_not_null(f, "%s: %s", path, strerror(errno));
    cr_assert_eq(fwrite(b, 1, n, f), n);
    fclose(f);
}

/* How the child is started (faults injected between fork and exec). */
typedef struct child_opts {
    long fsize_limit; /* RLIMIT_FSIZE in bytes (0: none); SIGXFSZ is ignored so writes fail with EFBIG */
    int as_nobody;    /* drop root to the nobody user (so directory permissions apply) */
} child_opts;

/* Start `folia ARGS...` in dir/sub, stdout and stderr to dir/sub/log. */
static pid_t start(const char *sub, const child_opts *co, const char *const *args)
{
    const char *exe = getenv("FOLIA_EXE");
    cr_assert_not_null(exe, "FOLIA_EXE is not set (run through meson test)");
    char wd[512], lp[512];
    path_in(wd, sizeof wd, sub, "");
    snprintf(lp, sizeof lp, "%s/../%s.log", wd, *sub ? sub : "top");
    const char *argv[32];
    int n = 0;
    argv[n++] = exe;
    for (; args[n - 1] && n < 31; n++)
        argv[n] = args[n - 1];
    argv[n] = NULL;
    pid_t pid = fork();
    cr_assert(pid >= 0);
    if (pid == 0) {
        if (chdir(wd) != 0)
            _exit(99);
        int fd = open(lp, O_WRONLY | O_CREAT | O_TRUNC, 0666);
        if (fd < 0)
            _exit(98);
        dup2(fd, 1);
        dup2(fd, 2);
        close(fd);
        signal(SIGINT, SIG_DFL);
        signal(SIGTERM, SIG_DFL);
        if (co && co->fsize_limit > 0) {
            signal(SIGXFSZ, SIG_IGN);
            struct rlimit rl = {(rlim_t)co->fsize_limit, (rlim_t)co->fsize_limit};
            if (setrlimit(RLIMIT_FSIZE, &rl) != 0)
                _exit(97);
        }
        if (co && co->as_nobody && geteuid() == 0) {
            struct passwd *pw = getpwnam("nobody");
            if (!pw || setgid(pw->pw_gid) != 0 || setuid(pw->pw_uid) != 0)
                _exit(96);
            /* a checkout under a private (0700) directory is out of nobody's reach */
            if (access(exe, X_OK) != 0 || access(".", R_OK | X_OK) != 0)
                _exit(96);
        }
        execv(exe, (char *const *)argv);
        _exit(95);
    }
    return pid;
}

/* Wait for pid (at most `limit` seconds, then SIGKILL); the log goes to log_text.
 * Returns the exit status, or 128 + signal. */
static int finish(pid_t pid, const char *sub, double limit)
{
    int st = 0;
    double t0 = now();
    for (;;) {
        pid_t r = waitpid(pid, &st, WNOHANG);
        if (r == pid)
            break;
        if (now() - t0 > limit) {
            kill(pid, SIGKILL);
            waitpid(pid, &st, 0);
            cr_assert_fail("folia did not finish within %.0f s", limit);
        }
        usleep(5000);
    }
    char wd[512], lp[600];
    path_in(wd, sizeof wd, sub, "");
    snprintf(lp, sizeof lp, "%s/../%s.log", wd, *sub ? sub : "top");
    size_t n = 0;
    char *t = slurp(lp, &n);
    snprintf(log_text, sizeof log_text, "%s", t ? t : "");
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

static int folia_in(const char *sub, const child_opts *co, const char *const *args)
{
    return finish(start(sub, co, args), sub, 300);
}

#define ARGS(...) ((const char *const[]){__VA_ARGS__, NULL})

/* ---- comparing results ------------------------------------------------------------ */

typedef struct cmp_ctx {
    hid_t other;
    int objects;
    char diff[1024];
    const char *skip; /* a dataset not to compare, or NULL */
} cmp_ctx;

/* Variable-length strings (folia's text) by their contents, not their pointers. */
static int same_strings(hid_t a, hid_t b, hid_t t, size_t n, int attr)
{
    char **va = calloc(n + 1, sizeof *va), **vb = calloc(n + 1, sizeof *vb);
    herr_t ra = attr ? H5Aread(a, t, va) : H5Dread(a, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, va);
    herr_t rb = attr ? H5Aread(b, t, vb) : H5Dread(b, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, vb);
    int ok = ra >= 0 && rb >= 0;
    for (size_t i = 0; i < n; i++) {
        ok = ok && va[i] && vb[i] && !strcmp(va[i], vb[i]);
        H5free_memory(va[i]);
        H5free_memory(vb[i]);
    }
    free(va);
    free(vb);
    return ok;
}

static int same_bytes(hid_t a, hid_t b, int attr)
{
    hid_t ta = attr ? H5Aget_type(a) : H5Dget_type(a), tb = attr ? H5Aget_type(b) : H5Dget_type(b);
    hid_t sa = attr ? H5Aget_space(a) : H5Dget_space(a), sb = attr ? H5Aget_space(b) : H5Dget_space(b);
    int ok = H5Tequal(ta, tb) > 0 && H5Sextent_equal(sa, sb) > 0;
    if (ok && H5Tis_variable_str(ta) > 0) {
        ok = same_strings(a, b, ta, (size_t)H5Sget_simple_extent_npoints(sa), attr);
    } else if (ok) {
        hid_t nt = H5Tget_native_type(ta, H5T_DIR_ASCEND);
        size_t n = (size_t)H5Sget_simple_extent_npoints(sa) * H5Tget_size(nt);
        char *ba = calloc(n + 1, 1), *bb = calloc(n + 1, 1);
        if (n) {
            herr_t ra = attr ? H5Aread(a, nt, ba) : H5Dread(a, nt, H5S_ALL, H5S_ALL, H5P_DEFAULT, ba);
            herr_t rb = attr ? H5Aread(b, nt, bb) : H5Dread(b, nt, H5S_ALL, H5S_ALL, H5P_DEFAULT, bb);
            ok = ra >= 0 && rb >= 0 && memcmp(ba, bb, n) == 0;
        }
        free(ba);
        free(bb);
        H5Tclose(nt);
    }
    H5Tclose(ta); H5Tclose(tb); H5Sclose(sa); H5Sclose(sb);
    return ok;
}

typedef struct attr_ctx {
    cmp_ctx *c;
    const char *obj;
} attr_ctx;

static herr_t cmp_attr(hid_t loc, const char *name, const H5A_info_t *info, void *op)
{
    (void)info;
    attr_ctx *ac = op;
    cmp_ctx *c = ac->c;
    hid_t a = H5Aopen(loc, name, H5P_DEFAULT);
    hid_t b = H5Aopen_by_name(c->other, ac->obj, name, H5P_DEFAULT, H5P_DEFAULT);
    if (b < 0 || !same_bytes(a, b, 1))
        snprintf(c->diff, sizeof c->diff, "attribute %s of %s differs or is missing", name, ac->obj);
    H5Aclose(a);
    if (b >= 0)
        H5Aclose(b);
    return c->diff[0] ? 1 : 0;
}

static herr_t cmp_visit(hid_t f, const char *name, const H5O_info_t *info, void *op)
{
    cmp_ctx *c = op;
    c->objects++;
    if (!strcmp(name, "."))
        return 0; /* the root's attributes are provenance */
    if (c->skip && !strcmp(name, c->skip))
        return 0;
    hid_t oa = H5Oopen(f, name, H5P_DEFAULT);
    hid_t ob = H5Oopen(c->other, name, H5P_DEFAULT);
    if (ob < 0) {
        snprintf(c->diff, sizeof c->diff, "/%s is missing from the second file", name);
    } else if (info->type == H5O_TYPE_DATASET && !same_bytes(oa, ob, 0)) {
        snprintf(c->diff, sizeof c->diff, "dataset /%s differs", name);
    } else {
        attr_ctx ac = {c, name};
        H5Aiterate2(oa, H5_INDEX_NAME, H5_ITER_INC, NULL, cmp_attr, &ac);
        H5O_info_t ib;
        if (!c->diff[0] && (H5Oget_info2(ob, &ib, H5O_INFO_NUM_ATTRS) < 0 || ib.num_attrs != info->num_attrs))
            snprintf(c->diff, sizeof c->diff, "/%s: %llu attributes, the second file's has %llu", name,
                     (unsigned long long)info->num_attrs, (unsigned long long)ib.num_attrs);
    }
    H5Oclose(oa);
    if (ob >= 0)
        H5Oclose(ob);
    return c->diff[0] ? 1 : 0;
}

static herr_t count_visit(hid_t f, const char *name, const H5O_info_t *info, void *op)
{
    (void)f; (void)name; (void)info;
    ++*(int *)op;
    return 0;
}

/* "" when a and b hold the same data, else what differs. */
static const char *compare_results(const char *a, const char *b, const char *skip)
{
    static char msg[1200];
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t fa = H5Fopen(a, H5F_ACC_RDONLY, H5P_DEFAULT), fb = H5Fopen(b, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (fa < 0 || fb < 0) {
        snprintf(msg, sizeof msg, "cannot open %s", fa < 0 ? a : b);
    } else {
        cmp_ctx c = {.other = fb, .skip = skip};
        H5Ovisit2(fa, H5_INDEX_NAME, H5_ITER_INC, cmp_visit, &c, H5O_INFO_BASIC | H5O_INFO_NUM_ATTRS);
        int nb = 0;
        H5Ovisit2(fb, H5_INDEX_NAME, H5_ITER_INC, count_visit, &nb, H5O_INFO_BASIC);
        if (!c.diff[0] && nb != c.objects)
            snprintf(c.diff, sizeof c.diff, "%d objects, the second file has %d", c.objects, nb);
        snprintf(msg, sizeof msg, "%s", c.diff);
    }
    if (fa >= 0) H5Fclose(fa);
    if (fb >= 0) H5Fclose(fb);
    return msg;
}

/* ---- fixtures ------------------------------------------------------------------------ */

static unsigned seed;
static double t_ref; /* wall seconds of the uninterrupted run */

static void setup(void)
{
    snprintf(dir, sizeof dir, "/tmp/folia_test_faults_XXXXXX");
    cr_assert_not_null(mkdtemp(dir));
    const char *s = getenv("FOLIA_FAULT_SEED");
    seed = s ? (unsigned)strtoul(s, NULL, 10) : (unsigned)time(NULL) ^ (unsigned)getpid();
    srand(seed);
    make_scene_text(scene_text, sizeof scene_text, 7);
}

static void teardown(void)
{
    release_all();
    char cmd[512];
    snprintf(cmd, sizeof cmd, "umount %s/full 2>/dev/null; chmod -R u+w %s 2>/dev/null; rm -rf %s", dir, dir, dir);
    if (system(cmd) != 0) {
        /* leave it; /tmp is cleaned eventually */
    }
}

TestSuite(FAULT_SUITE, .init = setup, .fini = teardown, .timeout = 240);

/* The uninterrupted reference run in dir/ref (result ref/out.h5). */
static void reference(void)
{
    mkdir_in("ref");
    double t0 = now();
    int st = folia_in("ref", NULL, ARGS("run", "s.ini", "-o", "out.h5", "--quiet"));
    t_ref = now() - t0;
    cr_assert_eq(st, 0, "reference run failed (%d): %s", st, log_text);
    cr_assert(exists_in("ref", "out.h5") && !exists_in("ref", "out.h5.ckpt"), "%s", log_text);
}

static void assert_same_as_reference(const char *sub, const char *skip)
{
    char a[512], b[512];
    path_in(a, sizeof a, "ref", "out.h5");
    path_in(b, sizeof b, sub, "out.h5");
    const char *d = compare_results(a, b, skip);
    cr_assert_str_empty(d, "%s/out.h5 differs from the uninterrupted run: %s (seed %u)", sub, d, seed);
    size_t na = 0, nb = 0;
    path_in(a, sizeof a, "ref", "out.xmf");
    path_in(b, sizeof b, sub, "out.xmf");
    char *xa = slurp(a, &na), *xb = slurp(b, &nb);
    cr_assert(xa && xb && na == nb && !memcmp(xa, xb, na), "%s/out.xmf differs from the uninterrupted run", sub);
    cr_assert(!exists_in(sub, "out.h5.ckpt"), "the finished run left its checkpoint behind");
}

/* Start a run in dir/sub and send it sig after `after` seconds; with wait_ckpt, not before
 * the run has written its first checkpoint either (then its signal handlers are surely
 * installed, whatever the machine's load).  Returns the exit status (128 + signal if
 * killed; 0 if the run finished before the signal). */
static int run_and_signal_w(const char *sub, int sig, double after, int resume, int wait_ckpt)
{
    char ck[512];
    path_in(ck, sizeof ck, sub, "out.h5.ckpt");
    if (wait_ckpt && !resume)
        unlink(ck);
    struct stat st0;
    long long m0 = resume && stat(ck, &st0) == 0 ? (long long)st0.st_mtim.tv_sec * 1000000000LL + st0.st_mtim.tv_nsec : -1;
    pid_t pid = resume ? start(sub, NULL, ARGS("run", "s.ini", "--resume", "out.h5", "--quiet"))
                       : start(sub, NULL, ARGS("run", "s.ini", "-o", "out.h5", "--quiet"));
    double t0 = now();
    int st = 0, seen = !wait_ckpt;
    while (now() - t0 < after || !seen) {
        if (waitpid(pid, &st, WNOHANG) == pid)
            goto done; /* finished before the signal */
        if (!seen) {
            struct stat sb;
            seen = stat(ck, &sb) == 0 && (long long)sb.st_mtim.tv_sec * 1000000000LL + sb.st_mtim.tv_nsec != m0;
        }
        if (now() - t0 > 120)
            break;
        usleep(2000);
    }
    kill(pid, sig);
    waitpid(pid, &st, 0);
done:;
    char lp[512];
    snprintf(lp, sizeof lp, "%s/%s.log", dir, sub);
    size_t n;
    char *t = slurp(lp, &n);
    snprintf(log_text, sizeof log_text, "%s", t ? t : "");
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

static int run_and_signal(const char *sub, int sig, double after, int resume)
{
    return run_and_signal_w(sub, sig, after, resume, 0);
}

/* A checkpoint in dir/sub (SIGTERM half-way through the run). */
static void make_checkpoint(const char *sub)
{
    mkdir_in(sub);
    int st = run_and_signal_w(sub, SIGTERM, 0.3 * t_ref, 0, 1);
    cr_assert_eq(st, 130, "SIGTERM: exit status %d, expected 130: %s", st, log_text);
    cr_assert(exists_in(sub, "out.h5.ckpt"), "no checkpoint after SIGTERM: %s", log_text);
}

static int is_checkpoint(const char *path)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0)
        return 0;
    int ok = H5Aexists_by_name(f, "/", "kind", H5P_DEFAULT) > 0 && H5Lexists(f, "checkpoint", H5P_DEFAULT) > 0 &&
             H5Lexists(f, "/checkpoint/sim", H5P_DEFAULT) > 0 && H5Lexists(f, "scene", H5P_DEFAULT) > 0 &&
             H5Lexists(f, "/scene/resolved", H5P_DEFAULT) > 0;
    H5Fclose(f);
    return ok;
}

#ifdef FAULT_KILL_SUITE
/* ---- SIGKILL at random points ------------------------------------------------------------ */

Test(FAULT_SUITE, sigkill_at_random_points_then_resume_is_bitwise_equal)
{
    reference();
    mkdir_in("k");
    char ck[512], res[512];
    path_in(ck, sizeof ck, "k", "out.h5.ckpt");
    path_in(res, sizeof res, "k", "out.h5");
    int kills = 0, finished = 0;
    for (int round = 0; round < 8 && !finished; round++) {
        int resume = exists_in("k", "out.h5.ckpt");
        double after = (0.05 + 0.45 * rand() / (double)RAND_MAX) * t_ref;
        int st = run_and_signal("k", SIGKILL, after, resume);
        if (st == 0) {
            finished = 1;
            break;
        }
        cr_assert_eq(st, 128 + SIGKILL, "round %d: status %d (seed %u): %s", round, st, seed, log_text);
        kills++;
        /* nothing that looks complete: no result, and a checkpoint only if it is whole */
        if (exists_in("k", "out.h5")) {
            /* killed between renaming the result into place and removing the checkpoint:
             * the result is complete; it must then equal the reference (checked below) */
            finished = 2;
            break;
        }
        if (exists_in("k", "out.h5.ckpt"))
            cr_assert(is_checkpoint(ck), "round %d: out.h5.ckpt is not a complete checkpoint (seed %u)", round, seed);
    }
    if (!finished) {
        int resume = exists_in("k", "out.h5.ckpt");
        int st = resume ? folia_in("k", NULL, ARGS("run", "s.ini", "--resume", "out.h5", "--quiet"))
                        : folia_in("k", NULL, ARGS("run", "s.ini", "-o", "out.h5", "--quiet"));
        cr_assert_eq(st, 0, "final resume failed (seed %u): %s", seed, log_text);
    }
    cr_assert(kills >= 1 || finished, "no kill happened (seed %u)", seed);
    cr_log_info("%d SIGKILLs before the run completed (seed %u, reference run %.2f s)", kills, seed, t_ref);
    if (finished == 2) {
        const char *d;
        char a[512];
        path_in(a, sizeof a, "ref", "out.h5");
        d = compare_results(a, res, NULL);
        cr_assert_str_empty(d, "result present after a kill differs: %s (seed %u)", d, seed);
    } else {
        assert_same_as_reference("k", NULL);
    }
}

/* ---- SIGINT / SIGTERM ------------------------------------------------------------------- */

static void signal_then_resume(int sig, int with_scene)
{
    reference();
    mkdir_in("s");
    int st = run_and_signal_w("s", sig, 0.3 * t_ref, 0, 1);
    cr_assert_eq(st, 130, "signal %d: exit status %d, expected 130: %s", sig, st, log_text);
    cr_assert(strstr(log_text, "interrupted at step") && strstr(log_text, "checkpoint written to out.h5.ckpt") &&
                  strstr(log_text, "--resume"),
              "message: %s", log_text);
    cr_assert(!exists_in("s", "out.h5"), "an interrupted run left a result file");
    char ck[512];
    path_in(ck, sizeof ck, "s", "out.h5.ckpt");
    cr_assert(is_checkpoint(ck), "out.h5.ckpt is not a checkpoint");
    st = with_scene ? folia_in("s", NULL, ARGS("run", "s.ini", "--resume", "out.h5", "--quiet"))
                    : folia_in("s", NULL, ARGS("run", "--resume", "out.h5", "--quiet"));
    cr_assert_eq(st, 0, "resume failed (%d): %s", st, log_text);
    /* without SCENE too the result is the uninterrupted run's, /scene/text (the scene file
     * as read, kept in the checkpoint) included */
    assert_same_as_reference("s", NULL);
}

Test(FAULT_SUITE, sigterm_writes_checkpoint_exits_130_and_resumes_bitwise)
{
    signal_then_resume(SIGTERM, 1);
}

Test(FAULT_SUITE, sigint_writes_checkpoint_and_resume_without_scene_is_bitwise)
{
    signal_then_resume(SIGINT, 0);
}

#else

Test(FAULT_SUITE, resume_without_checkpoint_says_so)
{
    mkdir_in("n");
    int st = folia_in("n", NULL, ARGS("run", "s.ini", "--resume", "out.h5"));
    cr_assert_eq(st, 2, "status %d: %s", st, log_text);
    cr_assert(strstr(log_text, "out.h5.ckpt") && strstr(log_text, "cannot"), "%s", log_text);
    st = folia_in("n", NULL, ARGS("run", "--resume", "out.h5"));
    cr_assert_eq(st, 2, "status %d: %s", st, log_text);
    cr_assert(strstr(log_text, "out.h5.ckpt") && strstr(log_text, "cannot"), "%s", log_text);
    cr_assert(!exists_in("n", "out.h5"));
}

/* ---- unwritable directory, full disk ---------------------------------------------------------- */

/* After a failed run in dir/sub: no result, the checkpoint byte for byte as before
 * (before, n0), and a resume now ends as the uninterrupted run. */
static void assert_kept_then_resumes(const char *sub, const char *before, size_t n0)
{
    char ck[512];
    path_in(ck, sizeof ck, sub, "out.h5.ckpt");
    cr_assert(!exists_in(sub, "out.h5"), "the failed run left a result file");
    size_t n1 = 0;
    char *after = slurp(ck, &n1);
    cr_assert(after && n0 == n1 && !memcmp(before, after, n0), "the previous checkpoint was not kept");
    int st = folia_in(sub, NULL, ARGS("run", "s.ini", "--resume", "out.h5", "--quiet"));
    cr_assert_eq(st, 0, "resume once the fault was gone failed: %s", log_text);
    assert_same_as_reference(sub, NULL);
}

Test(FAULT_SUITE, unwritable_output_directory_keeps_checkpoint)
{
    reference();
    int st = folia_in("", NULL, ARGS("run", "ref/s.ini", "-o", "no/such/dir/out.h5", "--quiet"));
    cr_assert_neq(st, 0);
    cr_assert(strstr(log_text, "no/such/dir/out.h5") &&
                  (strstr(log_text, "writable") || strstr(log_text, "No such file or directory")),
              "message: %s", log_text);

    make_checkpoint("u");
    char ck[512], d[512];
    path_in(ck, sizeof ck, "u", "out.h5.ckpt");
    path_in(d, sizeof d, "u", "");
    size_t n0 = 0;
    char *before = slurp(ck, &n0);
    cr_assert(chmod(d, 0555) == 0);
    child_opts co = {.as_nobody = 1};
    st = folia_in("u", &co, ARGS("run", "s.ini", "--resume", "out.h5", "--quiet"));
    chmod(d, 0755);
    if (st == 96)
        cr_skip_test("the nobody user cannot reach the build or the test directory here "
                     "(a private parent directory): the read-only-directory case is not testable");
    cr_assert_neq(st, 0, "a run into a read-only directory succeeded: %s", log_text);
    cr_assert(strstr(log_text, "writable") || strstr(log_text, "ermission"), "message: %s", log_text);
    assert_kept_then_resumes("u", before, n0);
}

/* A write limit in the child: the next (bigger) checkpoint cannot be written. */
Test(FAULT_SUITE, file_size_limit_gives_clear_error_and_keeps_checkpoint)
{
    reference();
    make_checkpoint("f");
    char ck[512];
    path_in(ck, sizeof ck, "f", "out.h5.ckpt");
    size_t n0 = 0;
    char *before = slurp(ck, &n0);
    child_opts co = {.fsize_limit = (long)n0 / 2};
    int st = folia_in("f", &co, ARGS("run", "s.ini", "--resume", "out.h5", "--quiet"));
    cr_assert_neq(st, 0, "a run that cannot write succeeded: %s", log_text);
    cr_assert(st < 128, "folia died of signal %d: %s", st - 128, log_text);
    cr_assert(strstr(log_text, "disk full") || strstr(log_text, "too large") || strstr(log_text, "write"),
              "message: %s", log_text);
    cr_assert(strstr(log_text, "previous") || strstr(log_text, "result file"), "message: %s", log_text);
    assert_kept_then_resumes("f", before, n0);
}

/* A real full file system: a small tmpfs (needs root and mount permission, else skipped). */
Test(FAULT_SUITE, full_tmpfs_gives_clear_error_and_keeps_checkpoint)
{
    if (geteuid() != 0)
        cr_skip_test("needs root to mount a tmpfs");
    reference();
    make_checkpoint("full");
    char d[512], ck[512], keep[512];
    path_in(d, sizeof d, "full", "");
    path_in(ck, sizeof ck, "full", "out.h5.ckpt");
    path_in(keep, sizeof keep, "", "saved.ckpt");
    cr_assert(rename(ck, keep) == 0);
    size_t n0 = 0, n1 = 0;
    char *before = slurp(keep, &n0);
    char opts[64];
    snprintf(opts, sizeof opts, "size=%zuk", (n0 * 3 / 2) / 1024 + 8);
    if (mount("tmpfs", d, "tmpfs", 0, opts) != 0) {
        rename(keep, ck);
        cr_skip_test("cannot mount a tmpfs here: %s", strerror(errno));
    }
    write_bytes(ck, before, n0);
    char sp[512];
    path_in(sp, sizeof sp, "full", "s.ini");
    FILE *f = fopen(sp, "w");
    fputs(scene_text, f);
    fclose(f);
    int st = folia_in("full", NULL, ARGS("run", "s.ini", "--resume", "out.h5", "--quiet"));
    char *after = slurp(ck, &n1);
    int kept = after && n0 == n1 && !memcmp(before, after, n0);
    int res = exists_in("full", "out.h5");
    umount(d);
    cr_assert_neq(st, 0, "a run on a full disk succeeded: %s", log_text);
    cr_assert(st < 128, "folia died of signal %d: %s", st - 128, log_text);
    cr_assert(strstr(log_text, "disk full") || strstr(log_text, "space"), "message: %s", log_text);
    cr_assert(!res, "a result file was left on the full disk");
    cr_assert(kept, "the previous checkpoint was not kept");
}

/* ---- bad checkpoints ------------------------------------------------------------------------ */

/* Resume dir/sub from a checkpoint that must be refused: exit 2, message containing
 * `want`, nothing written, the checkpoint left as it was. */
static void assert_refused(const char *sub, const char *want, int with_scene)
{
    char ck[512];
    path_in(ck, sizeof ck, sub, "out.h5.ckpt");
    size_t n0 = 0, n1 = 0;
    char *before = slurp(ck, &n0);
    int st = with_scene ? folia_in(sub, NULL, ARGS("run", "s.ini", "--resume", "out.h5", "--quiet"))
                        : folia_in(sub, NULL, ARGS("run", "--resume", "out.h5", "--quiet"));
    cr_assert_eq(st, 2, "%s: exit status %d, expected 2: %s", want, st, log_text);
    cr_assert(strstr(log_text, want), "expected a message with '%s', got: %s", want, log_text);
    cr_assert(!exists_in(sub, "out.h5"), "%s: a result was written", want);
    char *after = slurp(ck, &n1);
    cr_assert(n0 == n1 && (!before || !memcmp(before, after, n0)), "%s: the checkpoint was changed", want);
}

/* Read dataset `path` of dir/sub's checkpoint as n elements of memory type `type` (size
 * `size`), let edit change them in place, and write them back. */
static void rewrite_dataset(const char *sub, const char *path, hid_t type, size_t size,
                            void (*edit)(void *b, size_t n, const void *arg), const void *arg)
{
    char ck[512];
    path_in(ck, sizeof ck, sub, "out.h5.ckpt");
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t file = H5Fopen(ck, H5F_ACC_RDWR, H5P_DEFAULT);
    cr_assert(file >= 0);
    hid_t ds = H5Dopen2(file, path, H5P_DEFAULT);
    cr_assert(ds >= 0, "no %s in the checkpoint", path);
    hid_t sp = H5Dget_space(ds);
    size_t n = (size_t)H5Sget_simple_extent_npoints(sp);
    void *b = malloc(n * size + 1);
    cr_assert(H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, b) >= 0);
    edit(b, n, arg);
    cr_assert(H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, b) >= 0);
    free(b);
    H5Sclose(sp);
    H5Dclose(ds);
    H5Fclose(file);
}

static void apply_bytes(void *b, size_t n, const void *arg)
{
    void (*const *f)(uint8_t *, size_t) = arg;
    (*f)(b, n);
}

/* Apply f to the bytes of dataset `path` (u8) of dir/sub's checkpoint, in place. */
static void edit_dataset(const char *sub, const char *path, void (*f)(uint8_t *b, size_t n))
{
    rewrite_dataset(sub, path, H5T_NATIVE_UINT8, 1, apply_bytes, &f);
}

/* Apply f to the /checkpoint/sim blob of dir/sub's checkpoint. */
static void edit_blob(const char *sub, void (*f)(uint8_t *b, size_t n))
{
    edit_dataset(sub, "/checkpoint/sim", f);
}

struct i64_entry { const char *path; size_t i; long long v; };

static void set_entry(void *b, size_t n, const void *arg)
{
    const struct i64_entry *e = arg;
    cr_assert(e->i < n, "%s has %zu entries", e->path, n);
    ((long long *)b)[e->i] = e->v;
}

/* Replace entry i of the int64 dataset `path` of dir/sub's checkpoint by v. */
static void set_i64_entry(const char *sub, const char *path, size_t i, long long v)
{
    struct i64_entry e = {path, i, v};
    rewrite_dataset(sub, path, H5T_NATIVE_LLONG, sizeof(long long), set_entry, &e);
}

static void flip_middle(uint8_t *b, size_t n) { b[n / 2] ^= 0x5a; }
static void bump_version(uint8_t *b, size_t n) { (void)n; uint32_t v = 99; memcpy(b + 8, &v, 4); }

static void set_root_attr(const char *sub, const char *name, const char *value)
{
    char ck[512];
    path_in(ck, sizeof ck, sub, "out.h5.ckpt");
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t file = H5Fopen(ck, H5F_ACC_RDWR, H5P_DEFAULT);
    cr_assert(file >= 0);
    H5Adelete(file, name);
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, strlen(value) + 1);
    hid_t s = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(file, name, t, s, H5P_DEFAULT, H5P_DEFAULT);
    cr_assert(a >= 0 && H5Awrite(a, t, value) >= 0);
    H5Aclose(a);
    H5Sclose(s);
    H5Tclose(t);
    H5Fclose(file);
}

static void copy_checkpoint(const char *from, const char *to)
{
    mkdir_in(to);
    char a[512], b[512];
    path_in(a, sizeof a, from, "out.h5.ckpt");
    path_in(b, sizeof b, to, "out.h5.ckpt");
    size_t n;
    char *t = slurp(a, &n);
    cr_assert_not_null(t);
    write_bytes(b, t, n);
}

Test(FAULT_SUITE, bad_checkpoints_are_refused_with_the_reason)
{
    reference();
    make_checkpoint("good");
    char p[512];
    size_t n = 0;

    copy_checkpoint("good", "trunc");
    path_in(p, sizeof p, "trunc", "out.h5.ckpt");
    char *t = slurp(p, &n);
    write_bytes(p, t, n / 2);
    assert_refused("trunc", "truncated or corrupted", 1);
    assert_refused("trunc", "truncated or corrupted", 0);

    copy_checkpoint("good", "garbage");
    path_in(p, sizeof p, "garbage", "out.h5.ckpt");
    write_bytes(p, "this is not a checkpoint\n", 25);
    assert_refused("garbage", "not an HDF5 file", 1);

    copy_checkpoint("good", "flip");
    edit_blob("flip", flip_middle);
    assert_refused("flip", "checksum mismatch", 1);
    assert_refused("flip", "checksum mismatch", 0);

    copy_checkpoint("good", "fmt");
    edit_blob("fmt", bump_version);
    assert_refused("fmt", "format version 99", 1);

    copy_checkpoint("good", "ver");
    set_root_attr("ver", "folia_version", "0.0.0");
    assert_refused("ver", "checkpoint written by folia 0.0.0", 1);

    copy_checkpoint("good", "kind");
    set_root_attr("kind", "kind", "result");
    assert_refused("kind", "not a checkpoint", 1);

    /* a different scene: the same checkpoint with another seed */
    copy_checkpoint("good", "other");
    path_in(p, sizeof p, "other", "s.ini");
    FILE *f = fopen(p, "a");
    fputs("[scene]\n", f);
    fclose(f);
    char other[1024];
    make_scene_text(other, sizeof other, 8);
    f = fopen(p, "w");
    fputs(other, f);
    fclose(f);
    assert_refused("other", "different scene", 1);

    /* a result file where the checkpoint should be */
    mkdir_in("res");
    char a[512];
    path_in(a, sizeof a, "ref", "out.h5");
    path_in(p, sizeof p, "res", "out.h5.ckpt");
    t = slurp(a, &n);
    write_bytes(p, t, n);
    assert_refused("res", "not a checkpoint", 1);

    /* the good one still resumes */
    int st = folia_in("good", NULL, ARGS("run", "s.ini", "--resume", "out.h5", "--quiet"));
    cr_assert_eq(st, 0, "%s", log_text);
    assert_same_as_reference("good", NULL);
}

static void write_scene_in(const char *sub, const char *text)
{
    char p[512];
    path_in(p, sizeof p, sub, "s.ini");
    FILE *f = fopen(p, "w");
    cr_assert_not_null(f);
    fputs(text, f);
    fclose(f);
}

/* A run checkpointed on its way to a larger target goes on under the reference scene
 * (a lower target, another checkpoint interval) and ends exactly as the reference run;
 * any other change is refused, naming the parameter. */
Test(FAULT_SUITE, resume_may_change_the_stopping_rules_only)
{
    reference();
    char text[1024];
    mkdir_in("stop");
    make_scene_text_cells(text, sizeof text, 7, 4 * FAULT_CELLS);
    write_scene_in("stop", text);
    int st = run_and_signal_w("stop", SIGTERM, 0.3 * t_ref, 0, 1);
    cr_assert_eq(st, 130, "SIGTERM: exit status %d, expected 130: %s", st, log_text);
    cr_assert(exists_in("stop", "out.h5.ckpt"), "no checkpoint after SIGTERM: %s", log_text);

    /* another parameter: refused, with the parameter and both values */
    st = folia_in("stop", NULL, ARGS("run", "s.ini", "--resume", "out.h5", "--quiet", "--set", "relax.tol=3e-5"));
    cr_assert_eq(st, 2, "a changed relax.tol was accepted (%d): %s", st, log_text);
    cr_assert(strstr(log_text, "relax.tol is 0.0001 in the checkpoint but 3e-05"), "message: %s", log_text);
    cr_assert(!exists_in("stop", "out.h5"));

    /* the reference scene: stop_cells lowered from 4x to 1x */
    write_scene_in("stop", scene_text);
    st = folia_in("stop", NULL, ARGS("run", "s.ini", "--resume", "out.h5", "--quiet"));
    cr_assert_eq(st, 0, "resume with other stopping rules failed (%d): %s", st, log_text);
    assert_same_as_reference("stop", NULL);
}

/* Interrupt a run of scene `text` once its first checkpoint is there, resume it, and
 * compare with an uninterrupted run of the same scene. */
static void interrupt_resume_equals_uninterrupted(const char *sub, const char *text, const char *message)
{
    char ref[64];
    snprintf(ref, sizeof ref, "%s_ref", sub);
    mkdir_in(ref);
    write_scene_in(ref, text);
    double t0 = now();
    int st = folia_in(ref, NULL, ARGS("run", "s.ini", "-o", "out.h5", "--quiet"));
    double t = now() - t0;
    cr_assert_eq(st, 0, "reference run failed (%d): %s", st, log_text);
    mkdir_in(sub);
    write_scene_in(sub, text);
    st = run_and_signal_w(sub, SIGTERM, 0.3 * t, 0, 1);
    cr_assert_eq(st, 130, "SIGTERM: exit status %d, expected 130 (reference run %.2f s): %s", st, t, log_text);
    cr_assert(strstr(log_text, message) && strstr(log_text, "checkpoint written to"), "message: %s", log_text);
    cr_assert(!exists_in(sub, "out.h5") && exists_in(sub, "out.h5.ckpt"), "%s", log_text);
    st = folia_in(sub, NULL, ARGS("run", "s.ini", "--resume", "out.h5", "--quiet"));
    cr_assert_eq(st, 0, "resume failed (%d): %s", st, log_text);
    char a[512], b[512];
    path_in(a, sizeof a, ref, "out.h5");
    path_in(b, sizeof b, sub, "out.h5");
    const char *d = compare_results(a, b, NULL);
    cr_assert_str_empty(d, "the resumed run differs from the uninterrupted one: %s", d);
    cr_assert(!exists_in(sub, "out.h5.ckpt"), "the finished run left its checkpoint behind");
}

static const char ENSEMBLE_SCENE[] =
    "[scene]\nstages = cells, fit\nseed = 3\n"
    "[cells]\ninitial = block\nblock_n = 3\nkappa = 0, 4\nclones = 8\nstop_factor = 2\n"
    "[output]\nfinal_frame = true\ncheckpoint_minutes = 0.001\n";

/* Ensembles checkpoint the clones they have finished (and frames, and every kappa done);
 * a resumed ensemble runs the others and ends bit for bit as an uninterrupted one. */
Test(FAULT_SUITE, interrupted_ensemble_resumes_bitwise)
{
    interrupt_resume_equals_uninterrupted("ens", ENSEMBLE_SCENE, "clones finished");
}

static void copy_ensemble_checkpoint(const char *from, const char *to)
{
    copy_checkpoint(from, to);
    write_scene_in(to, ENSEMBLE_SCENE);
}

/* The finished clones of a damaged ensemble checkpoint are refused with the reason. */
Test(FAULT_SUITE, damaged_ensemble_checkpoints_are_refused)
{
    mkdir_in("ensd");
    write_scene_in("ensd", ENSEMBLE_SCENE);
    int st = run_and_signal_w("ensd", SIGTERM, 0.0, 0, 1);
    cr_assert_eq(st, 130, "SIGTERM: exit status %d, expected 130: %s", st, log_text);

    copy_ensemble_checkpoint("ensd", "ens_sum");
    edit_dataset("ens_sum", "/checkpoint/done/records", flip_middle);
    assert_refused("ens_sum", "fail their checksum", 1);

    copy_ensemble_checkpoint("ensd", "ens_clone");
    set_i64_entry("ens_clone", "/checkpoint/done/index", 1, 99); /* clone 99 of 8 */
    assert_refused("ens_clone", "does not fit the scene", 1);

    copy_ensemble_checkpoint("ensd", "ens_len");
    set_i64_entry("ens_len", "/checkpoint/done/index", 2, 1000000); /* longer than the records */
    assert_refused("ens_len", "does not fit the scene", 1);

    copy_ensemble_checkpoint("ensd", "ens_kappa");
    set_i64_entry("ens_kappa", "/checkpoint/done/index", 0, 2); /* kappa index 2 of 2 */
    assert_refused("ens_kappa", "does not fit the scene", 1);

    /* the undamaged one resumes */
    st = folia_in("ensd", NULL, ARGS("run", "s.ini", "--resume", "out.h5", "--quiet"));
    cr_assert_eq(st, 0, "%s", log_text);
}

/* Single clones of several kappa values checkpoint too (the finished kappa values and
 * the clone in progress). */
Test(FAULT_SUITE, interrupted_single_clones_of_several_kappa_resume_bitwise)
{
    char text[512];
    snprintf(text, sizeof text,
             "[scene]\nstages = cells\nseed = 5\n"
             "[cells]\ninitial = single\nkappa = 0, 2, 16\nstop_cells = %d\nstop_factor = 0\n"
             "[output]\nframe_every = 10\nfinal_frame = true\ncheckpoint_minutes = 0.001\n",
             FAULT_CELLS);
    interrupt_resume_equals_uninterrupted("multi", text, "interrupted at step");
}

/* Temp files of a writer killed between write and rename are removed by the next run in
 * that place; a live process's are not. */
Test(FAULT_SUITE, stale_temp_files_of_dead_writers_are_removed)
{
    mkdir_in("tmp");
    pid_t child = fork();
    if (child == 0)
        _exit(0);
    cr_assert(child > 0);
    waitpid(child, NULL, 0); /* reaped: its pid names no process now */
    char dead_ck[64], dead_res[64], live[64];
    snprintf(dead_ck, sizeof dead_ck, "out.h5.ckpt.tmp.%ld", (long)child);
    snprintf(dead_res, sizeof dead_res, "out.h5.tmp.%ld", (long)child);
    snprintf(live, sizeof live, "out.h5.tmp.%ld", (long)getpid());
    const char *names[] = {dead_ck, dead_res, live};
    for (int i = 0; i < 3; i++) {
        char p[512];
        path_in(p, sizeof p, "tmp", names[i]);
        write_bytes(p, "partial", 7);
    }
    int st = folia_in("tmp", NULL, ARGS("run", "s.ini", "-o", "out.h5", "--quiet"));
    cr_assert_eq(st, 0, "%s", log_text);
    cr_assert(exists_in("tmp", "out.h5"));
    cr_assert(!exists_in("tmp", dead_ck), "%s of a dead writer is still there", dead_ck);
    cr_assert(!exists_in("tmp", dead_res), "%s of a dead writer is still there", dead_res);
    cr_assert(exists_in("tmp", live), "%s of a live process was removed", live);
}

/* A checkpoint whose frame arrays disagree in length (a hand-edited or damaged file whose
 * HDF5 structure is intact) must be refused, not read past the end of the shorter array. */
Test(FAULT_SUITE, checkpoint_with_inconsistent_frames_is_refused)
{
    reference();
    make_checkpoint("fr");
    char ck[512];
    path_in(ck, sizeof ck, "fr", "out.h5.ckpt");
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t file = H5Fopen(ck, H5F_ACC_RDWR, H5P_DEFAULT);
    cr_assert(file >= 0);
    /* the last frame (the most cells): its radius array cut to one value */
    hid_t fl = H5Dopen2(file, "/checkpoint/frames", H5P_DEFAULT);
    cr_assert(fl >= 0, "the checkpoint has no /checkpoint/frames");
    hid_t fs = H5Dget_space(fl);
    hssize_t nf = H5Sget_simple_extent_npoints(fs);
    H5Sclose(fs);
    cr_assert(nf >= 3 && nf % 3 == 0 && nf < 3000, "/checkpoint/frames has %lld numbers", (long long)nf);
    long long trip[3000];
    cr_assert(H5Dread(fl, H5T_NATIVE_LLONG, H5S_ALL, H5S_ALL, H5P_DEFAULT, trip) >= 0);
    H5Dclose(fl);
    int step = (int)trip[nf - 1];
    char ds[256], pos[256];
    snprintf(ds, sizeof ds, "/cells/kappa_0/frames/clone_0_step_%06d/radius", step);
    snprintf(pos, sizeof pos, "/cells/kappa_0/frames/clone_0_step_%06d/position", step);
    hid_t pd = H5Dopen2(file, pos, H5P_DEFAULT);
    cr_assert(pd >= 0, "no %s in the checkpoint", pos);
    hid_t ps = H5Dget_space(pd);
    hssize_t cells = H5Sget_simple_extent_npoints(ps) / 3;
    H5Sclose(ps);
    H5Dclose(pd);
    cr_assert(cells >= 4, "frame %d has only %lld cells: signal came too early", step, (long long)cells);
    cr_assert(H5Ldelete(file, ds, H5P_DEFAULT) >= 0, "no %s in the checkpoint", ds);
    hsize_t one = 1;
    double r = 1;
    hid_t sp = H5Screate_simple(1, &one, NULL);
    hid_t d = H5Dcreate2(file, ds, H5T_NATIVE_DOUBLE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    cr_assert(d >= 0 && H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, &r) >= 0);
    H5Dclose(d);
    H5Sclose(sp);
    H5Fclose(file);
    assert_refused("fr", "radius", 1);
}


/* Found by fuzz_h5 (fuzz/regressions/h5/): attributes of unexpected shape in a result
 * file.  `folia info` must print a summary, not overflow its buffers (an integer or
 * string attribute with several elements). */
Test(FAULT_SUITE, info_survives_array_attributes)
{
    reference();
    char p[512];
    path_in(p, sizeof p, "ref", "out.h5");
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t f = H5Fopen(p, H5F_ACC_RDWR, H5P_DEFAULT);
    cr_assert(f >= 0);
    hsize_t three = 3;
    hid_t s = H5Screate_simple(1, &three, NULL);
    long long v[3] = {1, 2, 3};
    H5Adelete(f, "threads");
    hid_t a = H5Acreate2(f, "threads", H5T_NATIVE_LLONG, s, H5P_DEFAULT, H5P_DEFAULT);
    cr_assert(a >= 0 && H5Awrite(a, H5T_NATIVE_LLONG, v) >= 0);
    H5Aclose(a);
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, 4);
    char txt[12] = "abcdefghijk";
    H5Adelete(f, "stages");
    a = H5Acreate2(f, "stages", t, s, H5P_DEFAULT, H5P_DEFAULT);
    cr_assert(a >= 0 && H5Awrite(a, t, txt) >= 0);
    H5Aclose(a);
    H5Tclose(t);
    H5Sclose(s);
    H5Fclose(f);
    int st = folia_in("ref", NULL, ARGS("info", "out.h5"));
    cr_assert_eq(st, 0, "folia info: status %d: %s", st, log_text);
    cr_assert(strstr(log_text, "threads") && strstr(log_text, "contents:"), "%s", log_text);
    st = folia_in("ref", NULL, ARGS("info", "--json", "out.h5"));
    cr_assert_eq(st, 0, "folia info --json: status %d: %s", st, log_text);
}

/* Found by fuzz_h5: a checkpoint whose clone state is fine but whose frames are missing
 * is refused (and, under the sanitizers, without leaking the loaded state). */
Test(FAULT_SUITE, checkpoint_with_missing_frames_is_refused)
{
    reference();
    make_checkpoint("mf");
    char ck[512];
    path_in(ck, sizeof ck, "mf", "out.h5.ckpt");
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t file = H5Fopen(ck, H5F_ACC_RDWR, H5P_DEFAULT);
    cr_assert(file >= 0);
    cr_assert(H5Ldelete(file, "/cells/kappa_0/frames/clone_0_step_000000", H5P_DEFAULT) >= 0);
    H5Fclose(file);
    assert_refused("mf", "clone_0_step_000000", 1);
}


/* Found by fuzz_scene (fuzz/regressions/scene/): a scene whose resolved text does not
 * parse back to itself (mu = 1, 1, 0 is normalised, printed with 15 digits, normalised
 * again) makes `folia run --resume OUT.h5` without SCENE refuse its own checkpoint. */
Test(FAULT_SUITE, resume_without_scene_with_unnormalised_mu)
{
    mkdir_in("mu");
    char p[512], txt[1200];
    path_in(p, sizeof p, "mu", "s.ini");
    snprintf(txt, sizeof txt, "[scene]\nname = faults\nstages = cells\nseed = 7\n"
             "[cells]\ninitial = single\nkappa = 2\nmu = 1, 1, 0\nstop_cells = 200\nstop_factor = 0\n"
             "[output]\nframe_every = 10\ncheckpoint_minutes = 0.001\n");
    FILE *f = fopen(p, "w");
    fputs(txt, f);
    fclose(f);
    double t0 = now();
    int st = folia_in("mu", NULL, ARGS("run", "s.ini", "-o", "ref.h5", "--quiet"));
    cr_assert_eq(st, 0, "%s", log_text);
    t_ref = now() - t0;
    st = run_and_signal_w("mu", SIGTERM, 0.3 * t_ref, 0, 1);
    cr_assert_eq(st, 130, "SIGTERM: status %d: %s", st, log_text);
    st = folia_in("mu", NULL, ARGS("run", "--resume", "out.h5", "--quiet"));
    cr_assert_eq(st, 0, "resume without SCENE refused its own checkpoint: %s", log_text);
}


/* The scene findings of fuzz_scene (fuzz/regressions/scene/), replayed the way the fuzz
 * target reads them (scene text, then "--set" and one override per line): an accepted
 * scene's resolved text must parse back to the same resolved text. */
Test(FAULT_SUITE, fuzz_scene_regressions_round_trip)
{
    const char *root = getenv("FOLIA_SOURCE_ROOT");
    cr_assert_not_null(root, "FOLIA_SOURCE_ROOT is not set (run through meson test)");
    char rd[1024];
    snprintf(rd, sizeof rd, "%s/fuzz/regressions/scene", root);
    DIR *d = opendir(rd);
    if (!d)
        cr_skip_test("no %s", rd);
    struct dirent *e;
    int n = 0;
    while ((e = readdir(d))) {
        size_t l = strlen(e->d_name);
        if (e->d_name[0] == '.' || (l > 3 && !strcmp(e->d_name + l - 3, ".md")))
            continue;
        char p[1400];
        snprintf(p, sizeof p, "%s/%s", rd, e->d_name);
        size_t len;
        char *text = slurp(p, &len);
        cr_assert_not_null(text);
        const char *sets[64];
        int n_sets = 0;
        char *sep = strstr(text, "\n--set\n");
        if (sep) {
            *sep = '\0';
            for (char *q = sep + 7; *q && n_sets < 64;) {
                char *nl = strchr(q, '\n');
                if (nl)
                    *nl = '\0';
                sets[n_sets++] = q;
                if (!nl)
                    break;
                q = nl + 1;
            }
        }
        fol_scene sc, sc2;
        fol_error err = {0};
        n++;
        if (fol_scene_parse(&sc, text, e->d_name, sets, n_sets, &err)) {
            cr_assert(err.msg[0], "%s: refused without a message", e->d_name);
            continue;
        }
        char *r1 = fol_scene_resolved_text(&sc);
        fol_scene_free(&sc);
        cr_assert_not_null(r1);
        int rc = fol_scene_parse(&sc2, r1, "resolved", NULL, 0, &err);
        cr_assert_eq(rc, 0, "%s: the resolved text does not parse: %s", e->d_name, err.msg);
        char *r2 = fol_scene_resolved_text(&sc2);
        fol_scene_free(&sc2);
        int same = r2 && !strcmp(r1, r2);
        if (!same)
            cr_log_error("%s: resolved text\n%s\nparses to\n%s", e->d_name, r1, r2 ? r2 : "(null)");
        free(r1);
        free(r2);
        cr_assert(same, "%s: the resolved text does not parse back to itself (see the log)", e->d_name);
    }
    closedir(d);
    cr_assert_gt(n, 0);
}


/* A checkpoint written before the first step (a signal right after start-up) resumes:
 * the frame of step 0 it holds must not be added a second time. */
Test(FAULT_SUITE, resume_from_a_step_0_checkpoint)
{
    fol_scene sc;
    fol_error err = {0};
    cr_assert_eq(fol_scene_parse(&sc, scene_text, "s.ini", NULL, 0, &err), 0, "%s", err.msg);
    char out[512], ck[600];
    path_in(out, sizeof out, "", "out.h5");
    snprintf(ck, sizeof ck, "%s.ckpt", out);
    static volatile sig_atomic_t stop = 1;
    fol_run_options o = {.output = out, .stop = &stop, .command_line = "test"};
    fol_run_summary sum;
    int rc = fol_run(&sc, &o, &sum, &err);
    cr_assert_eq(rc, FOL_EINTERRUPT, "%s", err.msg);
    cr_assert(strstr(err.msg, "interrupted at step 0"), "%s", err.msg);
    fol_run_options o2 = {.output = out, .resume = ck, .command_line = "test"};
    rc = fol_run(&sc, &o2, &sum, &err);
    fol_scene_free(&sc);
    cr_assert_eq(rc, 0, "resume from a step-0 checkpoint: %s", err.msg);
}

/* ---- resource bounds ------------------------------------------------------------------------ */

Test(FAULT_SUITE, a_billion_cells_is_refused_up_front_with_the_estimate)
{
    mkdir_in("m");
    double t0 = now();
    int st = folia_in("m", NULL, ARGS("run", "s.ini", "-o", "out.h5", "--set", "cells.stop_cells=1e9", "--quiet"));
    double dt = now() - t0;
    cr_assert_eq(st, 2, "status %d: %s", st, log_text);
    cr_assert(strstr(log_text, "would need about") && strstr(log_text, "GB") && strstr(log_text, "stop_cells"),
              "message: %s", log_text);
    cr_assert(dt < 20, "refusing took %.1f s: the check is not up front", dt);
    cr_assert(!exists_in("m", "out.h5") && !exists_in("m", "out.h5.ckpt"));
}

#endif

#ifndef FAULT_KILL_SUITE
/* SIGINT to a run in the planes or the stability stage (no checkpoint there) ends it
 * within a second or so: exit 130, the reason on stderr, no result file. */
static void interrupt_stage(const char *sub, const char *scene)
{
    mkdir_in(sub);
    write_scene_in(sub, scene);
    pid_t pid = start(sub, NULL, ARGS("run", "s.ini", "-o", "out.h5", "--quiet"));
    usleep(1500000); /* past the set-up: the stage is running */
    double t0 = now();
    kill(pid, SIGINT);
    int st = finish(pid, sub, 30);
    cr_assert_eq(st, 130, "%s: exit status %d, expected 130: %s", sub, st, log_text);
    cr_assert_lt(now() - t0, 3.0, "%s: %.1f s from SIGINT to exit", sub, now() - t0);
    cr_assert(strstr(log_text, "interrupted"), "%s: %s", sub, log_text);
    cr_assert(!exists_in(sub, "out.h5"), "%s: an interrupted run left a result file", sub);
}

Test(FAULT_SUITE, sigint_stops_the_planes_and_stability_stages)
{
    interrupt_stage("planes", "[scene]\nstages = planes\n[planes]\nsamples = 10000000000\n");
    interrupt_stage("stab", "[scene]\nstages = stability\n[stability]\npoints = 100000\n");
}
#endif
