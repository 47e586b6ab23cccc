/* The cells stage over MPI ranks (src/run/distribute.c): the plan, and `mpirun -np N folia
 * run` against one process: the same file bit for bit (invocation attributes aside,
 * scripts/compare-results.sh --files) on 1, 2 and 3 ranks; a kill, then a resume on
 * another rank count; a failing rank; SIGTERM.  The ranks run one OpenMP thread each
 * (3 ranks on a 2-core machine: --oversubscribe). */
#include <criterion/criterion.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "folia_config.h"
#include "run/distribute.h"

#include "scratch.h"

static void setup(void)
{
    scratch_make("dist");
}

static void teardown(void)
{
    scratch_remove();
}

TestSuite(distribute, .init = setup, .fini = teardown, .timeout = 900); /* four runs each, under ASan on a loaded machine too */

/* A shell command in dir; its exit status. */
static int sh(const char *fmt, ...)
{
    char body[2048], cmd[2400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(body, sizeof body, fmt, ap);
    va_end(ap);
    snprintf(cmd, sizeof cmd, "cd %s && FOLIA=%s && %s", dir, exe(), body);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

/* `mpirun -np N`, one thread a rank, as the CI's root (tests/meson.build sets the OMPI_ALLOW
 * variables). */
#define MPIRUN "mpirun --oversubscribe -x OMP_NUM_THREADS=1 -np "

/* same file (scripts/compare-results.sh --files), else the test fails with the difference */
static void assert_same(const char *a, const char *b)
{
    int st = sh("%s/scripts/compare-results.sh --files %s %s > cmp.log 2>&1", src(), a, b);
    cr_assert_eq(st, 0, "%s", read_file("cmp.log"));
}

static int count(const char *hay, const char *needle)
{
    int n = 0;
    for (const char *p = hay; (p = strstr(p, needle)); p += strlen(needle))
        n++;
    return n;
}

/* Two kappa values of 8 clones each, final frames: about a second of CPU. */
static const char ENSEMBLE[] = "[scene]\nstages = cells, fit\nseed = 3\n"
                               "[cells]\ninitial = block\nblock_n = 3\nkappa = 0, 4\nclones = 8\nstop_factor = 2\n"
                               "[output]\nfinal_frame = true\n";

/* Long enough to be stopped: 2 x 12 clones, a checkpoint every ~60 ms. */
static const char LONGER[] = "[scene]\nstages = cells, fit\nseed = 3\n"
                             "[cells]\ninitial = block\nblock_n = 3\nkappa = 0, 4\nclones = 12\nstop_factor = 6\n"
                             "[output]\nfinal_frame = true\ncheckpoint_minutes = 0.001\n";

Test(distribute, the_plan_is_largest_cost_first_to_the_least_loaded_rank)
{
    int owner[8];
    double equal[7] = {1, 1, 1, 1, 1, 1, 1};
    fol_dist_assign(7, equal, 3, owner);
    for (int i = 0; i < 7; i++)
        cr_assert_eq(owner[i], i % 3, "equal costs: a round robin in order (item %d on rank %d)", i, owner[i]);
    double cost[6] = {1, 5, 1, 1, 1, 1}; /* the large one alone balances the five small ones */
    fol_dist_assign(6, cost, 2, owner);
    cr_assert_eq(owner[1], 0);
    for (int i = 0; i < 6; i++)
        cr_assert(i == 1 || owner[i] == 1, "item %d on rank %d", i, owner[i]);
    double mixed[5] = {2, 3, 7, 2, 4}; /* 7 | 4 3 | 2 2 over 3 ranks: 7, 7, 4 */
    fol_dist_assign(5, mixed, 3, owner);
    cr_assert(owner[2] == 0 && owner[4] == 1 && owner[1] == 2 && owner[0] == 2 && owner[3] == 1,
              "%d %d %d %d %d", owner[0], owner[1], owner[2], owner[3], owner[4]);
    fol_dist_assign(0, cost, 4, owner); /* nothing to do is a plan */
}

/* The issue's test: one process (2 threads, and 1), then 1, 2 and 3 ranks of one thread:
 * one file each, the same bit for bit; progress and the result reported once. */
Test(distribute, one_two_and_three_ranks_write_the_same_file)
{
    write_file("s.ini", ENSEMBLE);
    cr_assert_eq(sh("$FOLIA run s.ini -o one.h5 --threads 2 --quiet > one.log 2>&1"), 0, "%s", read_file("one.log"));
    cr_assert_eq(sh("$FOLIA run s.ini -o one_t1.h5 --threads 1 --quiet > /dev/null 2>&1"), 0);
    assert_same("one.h5", "one_t1.h5");
    for (int np = 1; np <= 3; np++) {
        char log[32];
        snprintf(log, sizeof log, "np%d.log", np);
        int st = sh(MPIRUN "%d $FOLIA run s.ini -o np%d.h5 > %s 2>&1", np, np, log);
        const char *said = read_file(log);
        cr_assert_eq(st, 0, "%d ranks: %s", np, said);
        char result[32];
        snprintf(result, sizeof result, "result: np%d.h5", np);
        cr_assert_eq(count(said, result), 1, "rank 0 alone reports the result: %s", said);
        if (np > 1)
            cr_assert_eq(count(said, "100.0% (16 of 16 clones on"), 1, "progress once, for the whole run: %s", said);
        char file[32];
        snprintf(file, sizeof file, "np%d.h5", np);
        assert_same("one.h5", file);
        /* the attribute says how it ran (one rank: none, as one process) */
        int has = sh("h5dump -a /mpi_ranks %s > /dev/null 2>&1", file) == 0;
        cr_assert_eq(has, np > 1, "%d ranks: mpi_ranks attribute %s", np, has ? "present" : "absent");
    }
    cr_assert(!exists("np2.h5.ckpt") && !exists("np3.h5.ckpt"), "a finished run leaves no checkpoint");
}

/* Under mpirun too an output that cannot be written stops every rank before any clone,
 * said once; and a fresh run over a checkpoint refuses on every rank. */
Test(distribute, an_unwritable_output_or_a_checkpoint_stops_every_rank_at_once)
{
    write_file("s.ini", LONGER);
    cr_assert_eq(sh(MPIRUN "2 $FOLIA run s.ini -o /proc/y.h5 > p.log 2>&1"), 2, "%s", read_file("p.log"));
    const char *said = read_file("p.log");
    cr_assert_eq(count(said, "folia run: the result cannot be written, so nothing was computed"), 1, "%s", said);
    cr_assert(!strstr(said, "clones on"), "a clone ran: %s", said);
    write_file("c.h5.ckpt", "not a checkpoint, but in the way");
    cr_assert_eq(sh(MPIRUN "2 $FOLIA run s.ini -o c.h5 > c.log 2>&1"), 2, "%s", read_file("c.log"));
    said = read_file("c.log");
    cr_assert_eq(count(said, "c.h5.ckpt is there"), 1, "%s", said);
    cr_assert_str_eq(read_file("c.h5.ckpt"), "not a checkpoint, but in the way");
}

/* Start LONGER on np ranks in the background (its pid in *pid), wait for its first
 * checkpoint with at least one finished clone. */
static pid_t start_longer(int np, const char *out)
{
    pid_t pid = fork();
    cr_assert(pid >= 0);
    if (pid == 0) {
        char cmd[1024];
        snprintf(cmd, sizeof cmd, "cd %s && exec " MPIRUN "%d %s run s.ini -o %s > %s.log 2>&1", dir, np,
                 exe(), out, out);
        execl("/bin/sh", "sh", "-c", cmd, (char *)NULL);
        _exit(127);
    }
    char ckpt[320];
    snprintf(ckpt, sizeof ckpt, "%s.ckpt", out);
    for (int i = 0; i < 3000 && !exists(ckpt); i++)
        nanosleep(&(struct timespec){0, 10000000}, NULL);
    cr_assert(exists(ckpt), "no checkpoint after 30 s");
    return pid;
}

static int wait_status(pid_t pid)
{
    int st;
    cr_assert_eq(waitpid(pid, &st, 0), pid);
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

/* finished clones in a checkpoint (folia info --json) */
static int finished_in(const char *ckpt)
{
    cr_assert_eq(sh("$FOLIA info %s --json > info.json 2>&1", ckpt), 0, "%s", read_file("info.json"));
    const char *j = strstr(read_file("info.json"), "\"finished_clones\": ");
    cr_assert_not_null(j, "%s", read_file("info.json"));
    return atoi(j + strlen("\"finished_clones\": "));
}

/* A rank killed (SIGKILL: no checkpoint of its own) ends the whole job and leaves no
 * result; the checkpoint rank 0 wrote resumes on 3 ranks and on one process to the file
 * of an uninterrupted run, without running its finished clones again. */
Test(distribute, a_killed_rank_ends_the_run_and_another_rank_count_resumes_it_bitwise)
{
    write_file("s.ini", LONGER);
    cr_assert_eq(sh("$FOLIA run s.ini -o ref.h5 --threads 2 --quiet > ref.log 2>&1"), 0, "%s", read_file("ref.log"));
    pid_t pid = start_longer(2, "k.h5");
    nanosleep(&(struct timespec){0, 300000000}, NULL);
    cr_assert_eq(sh("pkill -KILL -P %ld -f 'folia run s.ini -o k.h5' -n", (long)pid), 0, "no rank to kill");
    int st = wait_status(pid);
    cr_assert_neq(st, 0, "mpirun succeeded with a rank killed: %s", read_file("k.h5.log"));
    cr_assert(!exists("k.h5"), "a run with a killed rank left a result file");
    int done = finished_in("k.h5.ckpt");
    cr_assert(done > 0 && done < 24, "%d clones in the checkpoint", done);
    cr_assert_eq(sh("cp k.h5.ckpt one.h5.ckpt"), 0);
    cr_assert_eq(sh(MPIRUN "3 $FOLIA run --resume k.h5 s.ini > r3.log 2>&1"), 0, "%s", read_file("r3.log"));
    char first[64];
    snprintf(first, sizeof first, "(%d of 24 clones on 3 ranks)", done + 1);
    cr_assert(strstr(read_file("r3.log"), first), "the resume starts after the %d finished clones: %s", done,
              read_file("r3.log"));
    assert_same("ref.h5", "k.h5");
    cr_assert_eq(sh("$FOLIA run --resume one.h5 s.ini --threads 2 --quiet > r1.log 2>&1"), 0, "%s", read_file("r1.log"));
    assert_same("ref.h5", "one.h5");
}

/* SIGTERM to every rank (as SLURM's scancel and srun deliver it): each stops at its next
 * step, rank 0 checkpoints every rank's finished clones and says so once; every rank
 * exits 130, so does mpirun; --resume on 2 ranks ends where one process does. */
Test(distribute, sigterm_checkpoints_every_rank_exits_130_and_resumes_bitwise)
{
    write_file("s.ini", LONGER);
    cr_assert_eq(sh("$FOLIA run s.ini -o ref.h5 --threads 2 --quiet > ref.log 2>&1"), 0, "%s", read_file("ref.log"));
    pid_t pid = start_longer(3, "t.h5");
    cr_assert_eq(sh("pkill -TERM -P %ld -f 'folia run s.ini -o t.h5'", (long)pid), 0, "no rank to signal");
    int st = wait_status(pid);
    const char *said = read_file("t.h5.log");
    cr_assert_eq(st, 130, "exit status %d: %s", st, said);
    cr_assert_eq(count(said, "folia run: interrupted ("), 1, "%s", said);
    cr_assert(strstr(said, "on 3 ranks); checkpoint written to t.h5.ckpt"), "%s", said);
    cr_assert(!exists("t.h5"), "an interrupted run left a result file");
    cr_assert_eq(sh(MPIRUN "2 $FOLIA run --resume t.h5 s.ini --quiet > r.log 2>&1"), 0, "%s", read_file("r.log"));
    assert_same("ref.h5", "t.h5");
    cr_assert(!exists("t.h5.ckpt"), "the finished run left its checkpoint");
}

/* SIGTERM to mpirun itself: OpenMPI passes SIGTERM on to every rank after
 * odls_base_sigkill_timeout (then SIGKILL after as long again) and exits 1 whatever the
 * ranks return; the checkpoint is written all the same and resumes bitwise. */
Test(distribute, sigterm_to_mpirun_leaves_a_checkpoint_that_resumes)
{
    write_file("s.ini", LONGER);
    pid_t pid = start_longer(2, "m.h5");
    cr_assert_eq(sh("pkill -TERM -x mpirun -P %ld || kill -TERM %ld", (long)getpid(), (long)pid), 0);
    int st = wait_status(pid);
    cr_assert_neq(st, 0, "%s", read_file("m.h5.log"));
    cr_assert(!exists("m.h5"), "an interrupted run left a result file");
    cr_assert(finished_in("m.h5.ckpt") > 0);
    cr_assert_eq(sh("$FOLIA run --resume m.h5 s.ini --quiet > r.log 2>&1"), 0, "%s", read_file("r.log"));
    cr_assert_eq(sh("$FOLIA run s.ini -o ref.h5 --quiet > ref.log 2>&1"), 0, "%s", read_file("ref.log"));
    assert_same("ref.h5", "m.h5");
}

/* A clone that fails on some rank (relaxations capped, and the scene makes that an error)
 * ends every rank: one message from rank 0 naming the rank and the clone, exit 1, no
 * result file. */
Test(distribute, a_failing_rank_ends_the_run_with_one_message_and_no_result)
{
    char text[1024];
    snprintf(text, sizeof text, "%s[relax]\nmax_iter = 3\non_cap = error\n", ENSEMBLE);
    write_file("s.ini", text);
    int st = sh(MPIRUN "2 $FOLIA run s.ini -o f.h5 > f.log 2>&1");
    const char *said = read_file("f.log");
    cr_assert_eq(st, 1, "exit status %d: %s", st, said);
    cr_assert_eq(count(said, "folia run: "), 1, "one message: %s", said);
    cr_assert(strstr(said, "clone") && strstr(said, "hit the cap of 3 iterations"), "%s", said);
    cr_assert(!exists("f.h5"), "a failed run left a result file");
    cr_assert_eq(sh("ls f.h5.tmp.* > /dev/null 2>&1"), 2, "a failed run left a temporary file");
}

/* Bad input is refused before any rank starts work: once, exit 2. */
Test(distribute, bad_input_is_refused_once)
{
    write_file("s.ini", "[scene]\nstages = cells\n[cells]\nclones = 0x\n");
    int st = sh(MPIRUN "2 $FOLIA run s.ini -o b.h5 > b.log 2>&1");
    const char *said = read_file("b.log");
    cr_assert_eq(st, 2, "exit status %d: %s", st, said);
    cr_assert_eq(count(said, "folia run: "), 1, "one message: %s", said);
}

/* One clone per kappa: rank 0 steps them (frames every few steps), the others wait; the
 * same file as one process. */
Test(distribute, single_clones_run_on_rank_0_with_the_same_file)
{
    write_file("s.ini", "[scene]\nstages = cells\nseed = 5\n[cells]\ninitial = single\nkappa = 0, 16\n"
                         "stop_cells = 40\nstop_factor = 0\n[output]\nframe_every = 10\nfinal_frame = true\n");
    cr_assert_eq(sh("$FOLIA run s.ini -o one.h5 --quiet > one.log 2>&1"), 0, "%s", read_file("one.log"));
    cr_assert_eq(sh(MPIRUN "2 $FOLIA run s.ini -o two.h5 --quiet > two.log 2>&1"), 0, "%s", read_file("two.log"));
    assert_same("one.h5", "two.h5");
}

#if FOL_HAVE_TISSUE
/* cells -> fit -> tissue on 2 ranks: the clones spread, then every rank gets every history
 * (the tissue stage runs on all and takes the fit's F): the cells and fit data bitwise
 * those of one process, and the onset's bracket and strains too (test_tissue_stage.c). */
Test(distribute, cells_fit_tissue_on_two_ranks)
{
    write_file("s.ini", "[scene]\nstages = cells, fit, tissue\n[cells]\ninitial = block\nblock_n = 3\n"
                         "kappa = 0, 16\nclones = 3\nstop_factor = 2\n[tissue]\ngrowth = fit\nloading = film-growth\n"
                         "nx = 16\nnf = 2\nns = 16\n");
    cr_assert_eq(sh("$FOLIA run s.ini -o one.h5 --quiet > one.log 2>&1"), 0, "%s", read_file("one.log"));
    cr_assert_eq(sh(MPIRUN "2 $FOLIA run s.ini -o two.h5 --quiet > two.log 2>&1"), 0, "%s", read_file("two.log"));
    static const char *const same[] = {"/cells", "/fit", "/tissue/t_lo", "/tissue/t_hi", "/tissue/eps_xx",
                                       "/tissue/eps_yy", "/tissue/mode"};
    for (int i = 0; i < 7; i++)
        cr_assert_eq(sh("h5diff -q one.h5 two.h5 %s %s > d.log 2>&1", same[i], same[i]), 0, "%s differs: %s",
                     same[i], read_file("d.log"));
}
#endif
