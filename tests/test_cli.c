/* The folia command: exit statuses, messages, info, and nothing left after failures. */
#include <criterion/criterion.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "folia/io.h"

#include "scratch.h"

static char out[1 << 22]; /* info on a checkpoint lists every finished clone's frames */

/* Run `folia ARGS` in dir; stdout+stderr into out; returns the exit status. */
static int folia(const char *args) { return scratch_sh(out, sizeof out, "%s %s", exe(), args); }

static void setup(void)
{
    scratch_make("test_cli");
}

TestSuite(cli, .init = setup);

Test(cli, version_and_help)
{
    cr_assert_eq(folia("--version"), 0);
    cr_assert(strstr(out, "folia "), "%s", out);
    cr_assert_eq(folia("--help"), 0);
    cr_assert(strstr(out, "folia run SCENE") || strstr(out, "run SCENE"), "%s", out);
    cr_assert_eq(folia("help run"), 0);
    cr_assert(strstr(out, "--resume"), "%s", out);
    cr_assert_eq(folia("frobnicate"), 2);
    cr_assert(strstr(out, "unknown command 'frobnicate'"), "%s", out);
}

/* `folia help`, each command's help and the README's synopsis agree word for word: every
 * form of each command's usage is in the other two; the exit statuses (130 too) are said;
 * `folia plot --help` lists every figure folia_plot.py writes; `folia help scene SECTION`
 * prints that section for a terminal. */
Test(cli, help_texts_and_the_readme_agree)
{
    write_file("agree.py",
               "import re, subprocess, sys\n"
               "exe, src = sys.argv[1], sys.argv[2]\n"
               "def out(*a): return subprocess.run([exe, *a], capture_output=True, text=True).stdout\n"
               "norm = lambda t: ' '.join(t.split())\n"
               "main = norm(out('help'))\n"
               "readme = open(src + '/README.md').read()\n"
               "block = norm(readme.split('## The command', 1)[1].split('```')[1])\n"
               "bad = []\n"
               "for c in ['run', 'info', 'export', 'vmf', 'stability', 'tissue', 'plot']:\n"
               "    h = out('help', c)\n"
               "    lines = h.split('\\n\\n')[0].replace('usage: ', '', 1).split('\\n')\n"
               "    forms = []\n"
               "    for l in lines:\n"
               "        if l.strip().startswith('folia ') or not forms: forms.append(l)\n"
               "        else: forms[-1] += ' ' + l\n"
               "    for f in forms:\n"
               "        f = norm(f)\n"
               "        if f not in main: bad.append('folia help lacks: ' + f)\n"
               "        if f not in block: bad.append('README lacks: ' + f)\n"
               "if '130 interrupted' not in main or '130' not in out('help', 'run'): bad.append('exit status 130 not said')\n"
               "figs = re.findall(r'w.save\\(fig, \"(\\w+)\"\\)', open(src + '/python/folia_plot.py').read())\n"
               "ph = out('help', 'plot')\n"
               "bad += ['folia help plot lacks ' + f for f in figs if f not in ph]\n"
               "print('\\n'.join(bad))\n"
               "sys.exit(1 if bad or len(figs) < 8 else 0)\n");
    cr_assert_eq(scratch_sh(out, sizeof out, "/usr/bin/python3 agree.py %s %s", exe(), src()), 0, "%s", out);
    cr_assert_eq(folia("help scene cells"), 0, "%s", out);
    cr_assert(!strncmp(out, "[cells]\n  initial = single  (choice; one of single, block)\n", 58) && !strstr(out, "| "),
              "%s", out);
    for (const char *l = out; *l; l = strchr(l, '\n') + 1) /* wrapped: no line past 80 columns off a terminal */
        cr_assert(strcspn(l, "\n") <= 80, "%.*s", (int)strcspn(l, "\n"), l);
    cr_assert_eq(folia("help scene cellz"), 2, "%s", out);
    cr_assert(strstr(out, "folia help: no scene section [cellz]; sections are scene, mechanics"), "%s", out);
}

/* Every message starts with its command's name (not getopt's "run: ", not a bare usage). */
Test(cli, every_message_starts_with_its_command_s_name)
{
    static const char *const bad[][2] = {
        {"run --bogus", "folia run: "},      {"run", "folia run: "},          {"export --bogus", "folia export: "},
        {"export", "folia export: "},        {"info", "folia info: "},        {"info a b", "folia info: "},
        {"info --bogus x", "folia info: "},  {"plot --bogus", "folia plot: "}, {"plot a b", "folia plot: "},
        {"vmf --bogus", "folia vmf: "},      {"stability --bogus", "folia stability: "},
        {"tissue --bogus", "folia tissue: "}, {"", "folia: "},               {"help bogus", "folia help: "},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        cr_assert_eq(folia(bad[i][0]), 2, "folia %s: %s", bad[i][0], out);
        cr_assert(!strncmp(out, bad[i][1], strlen(bad[i][1])), "folia %s: %s", bad[i][0], out);
    }
    write_file("fin.ini", "[scene]\nstages = stability\n[stability]\npath = ratio\neps_ratio = 0\n");
    cr_assert_eq(folia("run fin.ini -o fin.h5"), 0, "%s", out);
    cr_assert(strstr(out, "\nfolia run: finished in "), "%s", out);
}

Test(cli, force_kernel_from_the_environment)
{
    setenv("FOLIA_KERNEL", "portable", 1);
    cr_assert_eq(folia("--version"), 0);
    cr_assert(strstr(out, "force kernel: portable"), "%s", out);
    setenv("FOLIA_KERNEL", "avx-512", 1); /* a typo is an error, not silently the default */
    cr_assert_eq(folia("--version"), 2);
    cr_assert(strstr(out, "FOLIA_KERNEL is 'avx-512'; expected portable, avx2 or avx512"), "%s", out);
    unsetenv("FOLIA_KERNEL");
}

Test(cli, bad_scene_exit_2_no_result)
{
    write_file("bad.ini", "[scene]\nstages = stability\n[relax]\ntoll = 1\n");
    cr_assert_eq(folia("run bad.ini -o bad.h5"), 2);
    cr_assert(strstr(out, "bad.ini:4") && strstr(out, "toll") && strstr(out, "did you mean [relax] tol"), "%s", out);
    cr_assert(!exists("bad.h5"));
    cr_assert_eq(folia("run missing.ini"), 2);
    cr_assert(strstr(out, "missing.ini") && strstr(out, "cannot read"), "%s", out);
    cr_assert_eq(folia("run --threads 0 bad.ini"), 2);
    cr_assert(strstr(out, "--threads"), "%s", out);
}

Test(cli, set_override_is_checked)
{
    write_file("s.ini", "[scene]\nstages = stability\n[stability]\npath = ratio\neps_ratio = 0\n");
    cr_assert_eq(folia("run s.ini --set stability.mu_ratio=0.5 -o s.h5"), 2);
    cr_assert(strstr(out, "--set") && strstr(out, "mu_ratio") && strstr(out, "out of range"), "%s", out);
    cr_assert(!exists("s.h5"));
}

Test(cli, run_then_info_shows_scene_and_provenance)
{
    write_file("s.ini", "[scene]\nname = tiny\nstages = stability\n[stability]\npath = ratio\neps_ratio = 0\n");
    cr_assert_eq(folia("run s.ini --quiet --seed 7 --set stability.mu_ratio=20"), 0, "%s", out);
    cr_assert(strstr(out, "result: tiny.h5"), "%s", out);
    cr_assert(exists("tiny.h5"));
    cr_assert_eq(folia("info tiny.h5"), 0, "%s", out);
    cr_assert(strstr(out, "folia_version") && strstr(out, "git_revision") && strstr(out, "threads"), "%s", out);
    cr_assert(strstr(out, "eps_ratio = 0"), "scene text missing: %s", out);
    cr_assert_eq(folia("info tiny.h5 --json"), 0);
    cr_assert(strstr(out, "\"seed\": \"7\""), "%s", out);
    cr_assert(strstr(out, "\"path\": \"stability/onset/eps_xx\""), "%s", out);
    /* parameters are on /scene, not the root: info shows them as the scene as run (--set) */
    const char *sc = strstr(out, "\"scene_changed\": {"), *mu = strstr(out, "\"stability.mu_ratio\": \"20\"");
    cr_assert(sc && mu && mu > sc && strstr(out, "\"provenance\"") < sc, "%s", out);
    cr_assert_eq(folia("info s.ini"), 2);
    cr_assert(strstr(out, "not an HDF5 file"), "%s", out);
}

Test(cli, interrupted_ensemble_stops_with_130_no_result_and_a_checkpoint)
{
    /* an ensemble long enough that SIGINT lands mid-run */
    write_file("e.ini", "[scene]\nstages = cells, fit\n[cells]\ninitial = block\nclones = 2000\nkappa = 0, 2\n");
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "cd %s && (%s run e.ini -o e.h5 --quiet 2> e.err & pid=$!; sleep 1; kill -INT $pid; wait $pid; echo $? > e.rc)",
             dir, exe());
    cr_assert_eq(system(cmd), 0);
    char path[512];
    snprintf(path, sizeof path, "%s/e.rc", dir);
    FILE *f = fopen(path, "r");
    int rc = -1;
    cr_assert_eq(fscanf(f, "%d", &rc), 1);
    fclose(f);
    snprintf(path, sizeof path, "%s/e.err", dir);
    f = fopen(path, "r");
    size_t n = fread(out, 1, sizeof out - 1, f);
    out[n] = '\0';
    fclose(f);
    cr_assert_eq(rc, 130, "exit %d: %s", rc, out);
    cr_assert(strstr(out, "interrupted") && strstr(out, "clones finished") && strstr(out, "--resume"), "%s", out);
    /* the message counts the finished clones of every kappa, as the checkpoint holds them */
    int said = -1;
    const char *in_all = strstr(out, " of 4000 clones finished, every kappa counted");
    cr_assert(in_all, "%s", out);
    while (in_all > out && in_all[-1] >= '0' && in_all[-1] <= '9')
        in_all--;
    said = atoi(in_all);
    cr_assert(!exists("e.h5"));
    cr_assert(exists("e.h5.ckpt"), "no checkpoint of the finished clones: %s", out);
    cr_assert_eq(folia("info e.h5.ckpt"), 0, "%s", out);
    cr_assert(strstr(out, "finished clones") && strstr(out, "continue with    folia run --resume e.h5"), "%s", out);
    int held = -1;
    const char *fc = strstr(out, "finished clones  ");
    cr_assert(fc && sscanf(fc, "finished clones  %d", &held) == 1 && held == said, "said %d: %s", said, out);
    /* a fresh run over it refuses (exit 2): names the checkpoint, what it holds and the two
     * ways on, and leaves it as it was */
    char before[512], after[512];
    cr_assert_eq(scratch_sh(before, sizeof before, "cksum e.h5.ckpt"), 0);
    cr_assert_eq(folia("run e.ini -o e.h5 --quiet"), 2, "%s", out);
    char want[128];
    snprintf(want, sizeof want, "it holds %d finished clones", held);
    cr_assert(strstr(out, "folia run: e.h5.ckpt is there") && strstr(out, want) &&
                  strstr(out, "folia run --resume e.h5") && strstr(out, "--overwrite-checkpoint") &&
                  strstr(out, "nothing was computed or deleted"), "%s", out);
    cr_assert_eq(scratch_sh(after, sizeof after, "cksum e.h5.ckpt"), 0);
    cr_assert_str_eq(before, after, "the checkpoint was changed");
    cr_assert(!exists("e.h5"));
    cr_assert_eq(folia("run e.ini -o e.h5 --resume e.h5 --overwrite-checkpoint"), 2, "%s", out);
    cr_assert(strstr(out, "give one"), "%s", out);
    cr_assert_eq(folia("info e.h5.ckpt --json"), 0, "%s", out);
    cr_assert(strstr(out, "\"checkpoint\": {\"finished_clones\": ") &&
              strstr(out, "\"resume\": \"folia run --resume e.h5\"}"), "%s", out);
    /* one JSON object: Python's parser agrees on the finished clones */
    char cmd2[1024];
    snprintf(cmd2, sizeof cmd2,
             "cd %s && %s info e.h5.ckpt --json | /usr/bin/python3 -c 'import json,sys; c=json.load(sys.stdin)[\"checkpoint\"]; "
             "assert c[\"finished_clones\"] == sum(c[\"finished_by_kappa_index\"].values()); assert c[\"in_progress\"] in (True, False)'",
             dir, exe());
    cr_assert_eq(system(cmd2), 0, "the JSON of info does not parse: %s", out);
    cr_assert_eq(folia("info e.h5.ckpt --json"), 0);
    /* the explicit way to start over: the new run replaces the checkpoint, then removes it */
    cr_assert_eq(folia("run e.ini -o e.h5 --quiet --set cells.clones=2 --overwrite-checkpoint"), 0, "%s", out);
    cr_assert(exists("e.h5") && !exists("e.h5.ckpt"), "%s", out);
}

/* An output that cannot be written is found before anything is computed: the run is long
 * (minutes), the refusal immediate. */
Test(cli, an_unwritable_output_fails_before_the_computation)
{
    write_file("w.ini", "[scene]\nstages = cells, fit\n[cells]\ninitial = block\nclones = 2000\nkappa = 0, 2\n");
    time_t t0 = time(NULL);
    cr_assert_eq(folia("run w.ini -o /proc/y.h5 --quiet"), 2, "%s", out);
    cr_assert(time(NULL) - t0 < 20, "refused only after %lld s: %s", (long long)(time(NULL) - t0), out);
    cr_assert(strstr(out, "folia run: the result cannot be written, so nothing was computed: /proc/y.h5: cannot create"),
              "%s", out);
}

/* Every error of a scene file is reported, not only the first: each file:line: what was
 * expected, in line order, and how many there were. */
Test(cli, a_scene_with_several_errors_reports_them_all)
{
    write_file("m.ini", "[scene]\nstages = cells\n[relax]\ntoll = 1\n[cells]\nclones = x\nkappa = 1\nkappa = 2\n"
                        "[cellz]\na = 1\n");
    cr_assert_eq(folia("run m.ini -o m.h5"), 2, "%s", out);
    const char *a = strstr(out, "folia run: m.ini:4: unknown key 'toll'"), *b = strstr(out, "\nm.ini:6: [cells] clones = 'x'"),
               *c = strstr(out, "\nm.ini:8: [cells] kappa is set twice"), *d = strstr(out, "\nm.ini:9: unknown section [cellz]");
    cr_assert(a && b && c && d && a < b && b < c && c < d, "%s", out);
    cr_assert(strstr(out, "(4 errors in m.ini)"), "%s", out);
    cr_assert(!exists("m.h5"));
    /* one error: the one message, as before */
    write_file("one.ini", "[scene]\nstages = cells\n[cells]\nclones = x\n");
    cr_assert_eq(folia("run one.ini"), 2, "%s", out);
    cr_assert(strstr(out, "one.ini:4: [cells] clones = 'x'") && !strstr(out, "errors in"), "%s", out);
}

Test(cli, quality_flags_reach_info_and_the_fit_leaves_flagged_clones_out)
{
    /* relax.max_move = 0.01 r0: every clone of the block moves more, so each is flagged */
    write_file("q.ini", "[scene]\nstages = cells, fit\n[cells]\ninitial = block\nclones = 3\n"
                        "[relax]\nmax_move = 0.01\n");
    cr_assert_eq(folia("run q.ini -o q.h5 --quiet"), 1, "%s", out);
    cr_assert(strstr(out, "every clone (3) has a quality flag (moved 3)") && strstr(out, "keep_flagged"), "%s", out);
    cr_assert(!exists("q.h5"));
    cr_assert_eq(folia("run q.ini -o q.h5 --set fit.keep_flagged=true"), 0, "%s", out);
    cr_assert_eq(folia("info q.h5"), 0, "%s", out);
    cr_assert(strstr(out, "3 clones, 3 flagged (moved 3); left out of F: 0"), "%s", out);
    char cmd[1024];
    snprintf(cmd, sizeof cmd,
             "cd %s && %s info q.h5 --json | /usr/bin/python3 -c 'import json,sys; q=json.load(sys.stdin)[\"quality\"][0]; "
             "assert q[\"moved\"] == 3 and q[\"excluded_from_fit\"] == 0 and len(q[\"flagged_clones\"]) == 3, q'",
             dir, exe());
    cr_assert_eq(system(cmd), 0, "info --json quality: %s", out);
}

/* `folia vmf` draws from the planes stage's stream: the same seed, kappa, samples and
 * bins give the same histograms as the first kappa of a planes scene. */
Test(cli, vmf_and_the_planes_stage_share_a_stream)
{
    write_file("planes.ini", "[scene]\nstages = planes\nseed = 5\n[cells]\nkappa = 3\n"
                             "[planes]\nsamples = 3000\nbins = 6\n");
    cr_assert_eq(folia("run planes.ini -o planes.h5 --quiet"), 0, "%s", out);
    cr_assert_eq(folia("vmf --kappa 3 --samples 3000 --bins 6 --seed 5 --json"), 0, "%s", out);
    char path[512];
    snprintf(path, sizeof path, "%s/planes.h5", dir);
    fol_h5 h;
    fol_error e;
    cr_assert_eq(fol_h5_open_read(&h, path, &e), FOL_OK, "%s", e.msg);
    int64_t *hist;
    size_t n;
    cr_assert_eq(fol_h5_read_array(&h, "/planes/kappa_0/histogram", 'l', (void **)&hist, &n, &e), FOL_OK, "%s", e.msg);
    fol_h5_close(&h);
    cr_assert_eq(n, 18);
    const char *cuts[3] = {"\"sagittal\"", "\"transverse\"", "\"coronal\""};
    for (int c = 0; c < 3; c++) {
        const char *at = strstr(out, cuts[c]);
        cr_assert_not_null(at, "%s", out);
        at = strstr(at, "\"histogram\": [");
        cr_assert_not_null(at);
        at += strlen("\"histogram\": [");
        for (int b = 0; b < 6; b++) {
            char *end;
            long v = strtol(at, &end, 10);
            cr_assert_eq(v, hist[6 * c + b], "cut %d bin %d: vmf %ld, planes stage %lld", c, b, v,
                         (long long)hist[6 * c + b]);
            at = end + 1;
        }
    }
    free(hist);
}

/* A key that the scene's stages never read is accepted (scenes are shared between
 * stage lists) but named on stderr, with where it was set; keys the stages read, and
 * [cells] kappa for the planes stage, are not. */
Test(cli, keys_no_stage_reads_are_named)
{
    write_file("stab.ini", "[scene]\nstages = stability\n[cells]\nclones = 10\n[stability]\npoints = 5\n");
    cr_assert_eq(folia("run stab.ini -o stab.h5 --set relax.tol=1e-5 --set stability.grid=6"), 0, "%s", out);
    cr_assert(strstr(out, "folia run: warning: set but not read by this scene's stages"), "%s", out);
    cr_assert(strstr(out, "[cells] clones (stab.ini:4)"), "%s", out);
    cr_assert(strstr(out, "[relax] tol (--set)"), "%s", out);
    cr_assert(!strstr(out, "[stability]"), "%s", out);
    write_file("pl.ini", "[scene]\nstages = planes\n[cells]\nkappa = 3\n[planes]\nsamples = 100\n");
    cr_assert_eq(folia("run pl.ini -o pl.h5"), 0, "%s", out);
    cr_assert(!strstr(out, "warning: set but not read"), "%s", out);
}

/* The result's path is checked before anything is computed (exit 2, nothing written). */
Test(cli, output_path_checked_up_front)
{
    char d[512];
    snprintf(d, sizeof d, "%s/adir.h5", dir);
    cr_assert_eq(mkdir(d, 0755), 0);
    write_file("s.ini", "[scene]\nstages = stability\n[stability]\npoints = 3\n");
    cr_assert_eq(folia("run s.ini -o adir.h5"), 2, "%s", out);
    cr_assert(strstr(out, "adir.h5 is a directory"), "%s", out);
    cr_assert_eq(folia("run s.ini -o nodir/x.h5"), 2, "%s", out);
    cr_assert(strstr(out, "nodir/x.h5: the directory nodir: No such file or directory"), "%s", out);
    cr_assert(!strstr(out, "onset"), "computed before refusing: %s", out);
}

/* A bad --seed is reported as --seed, not as the --set it once became. */
Test(cli, bad_seed_names_the_option)
{
    write_file("s.ini", "[scene]\nstages = stability\n[stability]\npoints = 3\n");
    cr_assert_eq(folia("run s.ini -o s.h5 --seed -1"), 2, "%s", out);
    cr_assert(strstr(out, "--seed: [scene] seed = '-1'"), "%s", out);
    cr_assert_eq(folia("run s.ini -o s.h5 --set scene.seed=4 --seed 5"), 0, "%s", out);
    cr_assert_eq(folia("info s.h5"), 0, "%s", out);
    cr_assert(strstr(out, "seed           5"), "--seed wins over --set: %s", out);
}

/* On resume, a --set that the checkpoint refuses is reported as the --set (not as the
 * file the scene came from), a scene file's own line is named, the resolved scene from the
 * checkpoint raises no "set but not read" warnings, and the checkpoint's own name
 * (OUT.h5.ckpt) is taken for OUT.h5. */
Test(cli, resume_names_the_option_and_takes_the_checkpoint_name)
{
    write_file("r.ini", "[scene]\nstages = cells, fit\n[cells]\ninitial = block\nblock_n = 2\nclones = 3000\nkappa = 1\n");
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "cd %s && (%s run r.ini -o r.h5 --quiet 2> r.err & pid=$!; sleep 0.5; kill -INT $pid; wait $pid)",
             dir, exe());
    cr_assert_eq(system(cmd), 130 << 8, "the run was not interrupted");
    cr_assert(exists("r.h5.ckpt"));
    cr_assert_eq(folia("run --resume r.h5 --set cells.clones=3"), 2, "%s", out);
    cr_assert(strstr(out, "cells.clones is 3000 in the checkpoint but 3 given by --set cells.clones"), "%s", out);
    cr_assert(!strstr(out, "set but not read"), "the checkpoint's resolved scene is not the user's: %s", out);
    write_file("r2.ini", "[scene]\nname = r\nstages = cells, fit\n[cells]\ninitial = block\nblock_n = 2\nclones = 3000\nkappa = 2\n");
    cr_assert_eq(folia("run --resume r.h5 r2.ini"), 2, "%s", out);
    cr_assert(strstr(out, "cells.kappa is 1 in the checkpoint but 2 in r2.ini:8"), "%s", out);
    cr_assert_eq(folia("run --resume r.h5.ckpt --quiet --set cells.stop_factor=1.5"), 0, "%s", out);
    cr_assert(strstr(out, "result: r.h5\n") && !strstr(out, "ckpt.ckpt"), "%s", out);
    cr_assert(exists("r.h5") && !exists("r.h5.ckpt"));
}

/* On a terminal the bar is redrawn in place (no newline while it runs): the message of
 * an interruption starts a line of its own, after the bar's (under script(1)'s pty). */
Test(cli, interruption_message_on_its_own_line_on_a_terminal)
{
    if (system("command -v script > /dev/null && command -v timeout > /dev/null") != 0)
        cr_skip_test("no script(1) or timeout(1) for a terminal");
    write_file("i.ini", "[scene]\nstages = cells\n[cells]\ninitial = single\nkappa = 2\nstop_cells = 3000\nstop_factor = 0\n");
    char cmd[4096], path[512];
    snprintf(cmd, sizeof cmd, "cd %s && script -qec 'timeout -s INT 1 %s run i.ini -o i.h5' i.log > /dev/null < /dev/null",
             dir, exe());
    cr_assert_neq(system(cmd), -1);
    snprintf(path, sizeof path, "%s/i.log", dir);
    FILE *f = fopen(path, "r");
    cr_assert_not_null(f);
    size_t n = fread(out, 1, sizeof out - 1, f);
    out[n] = '\0';
    fclose(f);
    const char *bar = strstr(out, "\rcells ["), *msg = strstr(out, "folia run: interrupted");
    cr_assert(bar && msg && bar < msg, "no bar before the interruption: %s", out);
    cr_assert_eq(msg[-1], '\n', "the message continues the bar's line: %s", out);
}
