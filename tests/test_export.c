/* What a user reads from a result: `folia info` (the scene as run, the numbers per kappa,
 * the warnings), `folia export` (CSV tables) and the text attributes in h5py.  Every number
 * is checked against the file read independently (the HDF5 C API here, or h5py). */
#include <criterion/criterion.h>
#include <hdf5.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "scratch.h"

static char out[1 << 20];

/* a shell command in dir, its output into out (scratch.h) */
#define sh(...) scratch_sh(out, sizeof out, __VA_ARGS__)


static void setup(void)
{
    scratch_make("test_export");
}

TestSuite(export, .init = setup);

/* two kappa values, the fit and the onset per kappa: every table but planes and tissue */
static const char *SCENE = "[scene]\nname = small\nstages = cells, fit, stability\nseed = 3\n"
                           "[cells]\ninitial = block\nblock_n = 2\nkappa = 0, 4\nclones = 6\nstop_factor = 2\n"
                           "[stability]\npath = fit\n[output]\nfinal_frame = false\n";

static void run_small(void)
{
    write_file("s.ini", SCENE);
    cr_assert_eq(sh("%s run s.ini -o s.h5 --quiet --set cells.clones=5", exe()), 0, "%s", out);
}

/* ---- h5py --------------------------------------------------------------------------------- */

Test(export, text_attributes_read_back_as_str_in_h5py)
{
    run_small();
    write_file("t.py", "import h5py, sys\n"
                       "f = h5py.File('s.h5', 'r')\n"
                       "n = 0\n"
                       "for obj in [f, f['scene'], f['fit'], f['stability/fit'], f['cells/kappa_0/quality']]:\n"
                       "    for k, v in obj.attrs.items():\n"
                       "        assert not isinstance(v, bytes), (obj.name, k, v)\n"
                       "        n += isinstance(v, str)\n"
                       "assert f.attrs['kind'] == 'result' and f['scene'].attrs['cells.kappa'] == '0, 4'\n"
                       "assert f['scene/resolved'].asstr()[()].startswith('[scene]')\n"
                       "assert n > 50, n\n");
    cr_assert_eq(sh("/usr/bin/python3 t.py"), 0, "%s", out);
}

/* ---- info --------------------------------------------------------------------------------- */

/* The per-kappa numbers of info --json, recomputed by h5py from the raw series: F at each
 * clone's last step, the clones without a quality flag, sample standard error. */
Test(export, info_numbers_are_the_file_s)
{
    run_small();
    cr_assert_eq(sh("%s info s.h5 --json > info.json", exe()), 0, "%s", out);
    write_file("t.py",
               "import h5py, json, numpy as np\n"
               "j = json.load(open('info.json'))\n"
               "f = h5py.File('s.h5', 'r')\n"
               "names = ['uniaxial-x1', 'uniaxial-x2', 'checkerboard', 'oblique']\n"
               "ks = j['results']['kappa']\n"
               "assert len(ks) == 2 and [k['kappa'] for k in ks] == [0, 4], ks\n"
               "for i, k in enumerate(ks):\n"
               "    s = f['cells/kappa_%d/series' % i]\n"
               "    off = s['offsets'][()]\n"
               "    flags = f['cells/kappa_%d/quality/flags' % i][()]\n"
               "    last = off[1:] - 1\n"
               "    F = s['F'][()][last][flags == 0]\n"
               "    d = s['detF'][()][last][flags == 0]\n"
               "    n = len(F)\n"
               "    assert k['clones'] == 5 and k['fit']['clones'] == n and k['flagged'] == int((flags != 0).sum())\n"
               "    assert np.allclose(k['fit']['final_F_mean'], F.mean(0), rtol=1e-8, atol=1e-12)\n"
               "    assert np.allclose(k['fit']['final_F_sem'], F.std(0, ddof=1) / np.sqrt(n), rtol=1e-8)\n"
               "    assert np.isclose(k['fit']['detF_mean'], d.mean(), rtol=1e-8)\n"
               "    assert np.isclose(k['fit']['detF_sem'], d.std(ddof=1) / np.sqrt(n), rtol=1e-8)\n"
               "    m = F.mean(0)\n"
               "    eps = 1 - 1 / m[[0, 4]]\n"
               "    assert np.isclose(k['fit']['eps_ratio'], eps[1] / eps[0], rtol=1e-8)\n"
               /* one convention (eps_yy/eps_xx, the options'): the fit's, the onset path's, the onset's */
               "    assert f['fit/kappa_%d' % i].attrs['eps_ratio'] == f['stability/fit/eps_ratio'][i]\n"
               "    ex, ey = f['stability/fit/eps_xx'][i], f['stability/fit/eps_yy'][i]\n"
               "    assert np.isclose(ey / ex, k['fit']['eps_ratio'], rtol=1e-9), (ey / ex, k['fit']['eps_ratio'])\n"
               "    assert k['onset']['mode'] == names[f['stability/fit/mode'][i]]\n"
               "    assert np.isclose(k['onset']['eps_xx'], f['stability/fit/eps_xx'][i], rtol=1e-9)\n"
               "assert j['scene_changed']['cells.clones'] == '5' and 'stability.mu_ratio' not in j['scene_changed']\n");
    cr_assert_eq(sh("/usr/bin/python3 t.py"), 0, "%s", out);
    cr_assert_eq(sh("%s info s.h5", exe()), 0, "%s", out);
    cr_assert(strstr(out, "kappa 4 (kappa_1): 5 clones") && strstr(out, "final F") && strstr(out, "det F") &&
              strstr(out, "strain ratio eps_yy/eps_xx") && strstr(out, "onset        eps_xx"), "%s", out);
    /* the onset's mode in words below it */
    const char *onset = strstr(out, "onset        eps_xx"), *nl = onset ? strchr(onset, '\n') : NULL;
    cr_assert(nl && !strncmp(nl + 1, "                 wave vector", 28) && strstr(nl, "dominant expansion direction"),
              "%s", out);
    cr_assert(strstr(out, "    clones = 5\n"), "the scene as run (after --set): %s", out);
}

/* The scene info shows is the one the run used: a run interrupted and resumed without its
 * scene file shows what an uninterrupted run with the same --set shows. */
Test(export, info_scene_is_the_same_for_a_fresh_and_a_resumed_run)
{
    write_file("e.ini", "[scene]\nstages = cells, fit\n[cells]\ninitial = block\nblock_n = 2\nclones = 3000\nkappa = 1\n");
    cr_assert_eq(sh("%s run e.ini -o r.h5 --quiet --set cells.stop_factor=1.5 & pid=$!; sleep 0.5; kill -INT $pid; "
                    "wait $pid; echo rc=$?", exe()), 0);
    cr_assert(strstr(out, "rc=130"), "the run was not interrupted: %s", out);
    cr_assert_eq(sh("%s run --resume r.h5 --quiet", exe()), 0, "%s", out);
    cr_assert_eq(sh("%s run e.ini -o f.h5 --quiet --set cells.stop_factor=1.5", exe()), 0, "%s", out);
    cr_assert_eq(sh("for f in r f; do %s info $f.h5 | sed -n '/^scene/,/^results/p' > $f.scene; done; "
                    "cmp r.scene f.scene && cat r.scene", exe()), 0, "%s", out);
    cr_assert(strstr(out, "stop_factor = 1.5") && strstr(out, "clones = 3000"), "%s", out);
}

/* A capped relaxation is a warning; info names its kappa, clone and step. */
Test(export, info_lists_each_warning_with_its_clone_and_step)
{
    write_file("w.ini", "[scene]\nstages = cells\n[cells]\ninitial = block\nblock_n = 2\nclones = 2\nkappa = 2\n"
                        "stop_factor = 1.5\n[relax]\nmax_iter = 3\n");
    cr_assert_eq(sh("%s run w.ini -o w.h5 --quiet", exe()), 0, "%s", out);
    cr_assert_eq(sh("%s info w.h5 --json > w.json && %s info w.h5", exe(), exe()), 0, "%s", out);
    cr_assert(strstr(out, "warnings (") && strstr(out, "kappa 2 clone 1 step "), "%s", out);
    write_file("t.py", "import h5py, json\n"
                       "j = json.load(open('w.json'))['warnings']\n"
                       "f = h5py.File('w.h5', 'r')\n"
                       "s = f['cells/kappa_0/series']\n"
                       "cap = s['relax_capped'][()]\n"
                       "want = [(int(s['clone'][r]), int(s['step'][r])) for r in range(len(cap)) for a in (0, 1) if cap[r][a]]\n"
                       "got = [(w['clone'], w['step']) for w in j['list'] if w['kind'] == 'capped']\n"
                       "assert j['count'] == f.attrs['warnings'] == len(want), (j['count'], len(want))\n"
                       "assert got == want[:40] and j['not_listed'] == max(0, len(want) - 40), (got, want)\n");
    cr_assert_eq(sh("/usr/bin/python3 t.py"), 0, "%s", out);
}

/* ---- export --------------------------------------------------------------------------------- */

typedef struct csv {
    char *header[128];
    int cols;
    size_t rows;
    char ***cell; /* [row][col] */
} csv;

static void csv_free(csv *c)
{
    for (size_t r = 0; r < c->rows; r++) {
        for (int k = 0; k < c->cols; k++)
            free(c->cell[r][k]);
        free(c->cell[r]);
    }
    for (int k = 0; k < c->cols; k++)
        free(c->header[k]);
    free(c->cell);
    memset(c, 0, sizeof *c);
}

/* name's table into c (what c held before is freed: start from csv c = {0}). */
static void csv_read(const char *name, csv *c)
{
    char path[512], line[1 << 16];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "r");
    cr_assert_not_null(f, "%s not written", name);
    csv_free(c);
    size_t cap = 0;
    for (int first = 1; fgets(line, sizeof line, f); first = 0) {
        line[strcspn(line, "\n")] = '\0';
        char **row = calloc(128, sizeof *row);
        int n = 0;
        for (char *s = line, *t; n < 128; s = t + 1) {
            t = s + strcspn(s, ",");
            int end = *t == '\0';
            *t = '\0';
            row[n++] = strdup(s);
            if (end)
                break;
        }
        if (first) {
            memcpy(c->header, row, sizeof c->header);
            c->cols = n;
            free(row);
            continue;
        }
        cr_assert_eq(n, c->cols, "%s row %zu: %d cells, header %d", name, c->rows, n, c->cols);
        if (c->rows == cap)
            c->cell = realloc(c->cell, (cap = 2 * cap + 16) * sizeof *c->cell);
        c->cell[c->rows++] = row;
    }
    fclose(f);
}

static int csv_col(const csv *c, const char *header)
{
    for (int i = 0; i < c->cols; i++)
        if (!strcmp(c->header[i], header))
            return i;
    cr_assert_fail("no column '%s'", header);
    return -1;
}

static double csv_num(const csv *c, size_t r, int col)
{
    char *end;
    double v = strtod(c->cell[r][col], &end);
    cr_assert(*end == '\0', "'%s' is not a number", c->cell[r][col]);
    return v;
}

/* A whole dataset as doubles, through the HDF5 C API (not folia's reader). */
static double *h5_doubles(const char *file, const char *path, size_t *n)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, file);
    hid_t f = H5Fopen(p, H5F_ACC_RDONLY, H5P_DEFAULT);
    cr_assert(f >= 0);
    hid_t d = H5Dopen2(f, path, H5P_DEFAULT);
    cr_assert(d >= 0, "%s: no %s", file, path);
    hid_t s = H5Dget_space(d);
    *n = (size_t)H5Sget_simple_extent_npoints(s);
    double *v = malloc(*n * sizeof *v + 1);
    cr_assert(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v) >= 0);
    H5Sclose(s);
    H5Dclose(d);
    H5Fclose(f);
    return v;
}

/* Column `header` of the rows of kappa index ki equals component comp of dataset path
 * (width values a row), bit for bit: the CSV holds 17 digits. */
static void same_column(const csv *c, int ki, const char *header, const char *file, const char *path, size_t width,
                        size_t comp)
{
    size_t n;
    double *v = h5_doubles(file, path, &n);
    int col = csv_col(c, header), kcol = ki >= 0 ? csv_col(c, "kappa_index") : -1;
    size_t k = 0;
    for (size_t r = 0; r < c->rows; r++) {
        if (kcol >= 0 && csv_num(c, r, kcol) != ki)
            continue;
        cr_assert(k < n / width, "%s: more rows for kappa_%d than %s has", header, ki, path);
        double want = v[k++ * width + comp], got = csv_num(c, r, col);
        cr_assert(got == want || (isnan(got) && isnan(want)), "%s row %zu: %.17g in the CSV, %.17g in %s", header, r, got,
                  want, path);
    }
    cr_assert_eq(k, n / width, "%s: %zu rows for kappa_%d, %s has %zu", header, k, ki, path, n / width);
    free(v);
}

Test(export, csv_tables_hold_the_datasets)
{
    run_small();
    cr_assert_eq(sh("%s export s.h5 --csv tables", exe()), 0, "%s", out);
    cr_assert(strstr(out, "tables/F_steps.csv: ") && strstr(out, "tables/series.csv: "), "%s", out);
    csv c = {0};
    csv_read("tables/F_steps.csv", &c);
    cr_assert_str_eq(c.header[0], "kappa_index");
    cr_assert_str_eq(c.header[1], "kappa [1]");
    for (int ki = 0; ki < 2; ki++) {
        char p[128];
        snprintf(p, sizeof p, "/fit/kappa_%d/F_mean", ki);
        same_column(&c, ki, "F_xx_mean [1]", "s.h5", p, 9, 0);
        same_column(&c, ki, "F_zy_mean [1]", "s.h5", p, 9, 7);
        snprintf(p, sizeof p, "/fit/kappa_%d/detF_std", ki);
        same_column(&c, ki, "detF_std [1]", "s.h5", p, 1, 0);
    }
    csv_read("tables/series.csv", &c);
    same_column(&c, 1, "relax_max_move_division [r0]", "s.h5", "/cells/kappa_1/series/relax_max_move", 2, 1);
    same_column(&c, 0, "cells", "s.h5", "/cells/kappa_0/series/cells", 1, 0);
    csv_read("tables/onset.csv", &c);
    same_column(&c, -1, "eps_yy [1]", "s.h5", "/stability/fit/eps_yy", 1, 0);
    cr_assert_str_eq(c.cell[1][csv_col(&c, "kappa [1]")], "4");
    /* final F: the last row of each clone's series */
    csv_read("tables/final_F.csv", &c);
    size_t no, nf;
    double *off = h5_doubles("s.h5", "/cells/kappa_1/series/offsets", &no), *F = h5_doubles("s.h5", "/cells/kappa_1/series/F", &nf);
    int col = csv_col(&c, "F_yy [1]"), kcol = csv_col(&c, "kappa_index"), ccol = csv_col(&c, "clone");
    size_t seen = 0;
    for (size_t r = 0; r < c.rows; r++) {
        if (csv_num(&c, r, kcol) != 1)
            continue;
        size_t cl = (size_t)csv_num(&c, r, ccol), last = (size_t)off[cl + 1] - 1;
        cr_assert_eq(csv_num(&c, r, col), F[9 * last + 4], "clone %zu", cl);
        seen++;
    }
    cr_assert_eq(seen, no - 1);
    free(off);
    free(F);
    csv_read("tables/fit.csv", &c);
    cr_assert_eq(c.rows, 2);
    same_column(&c, 1, "F_xx_sem [1]", "s.h5", "/fit/kappa_1/final_F_sem", 9, 0);
    /* the strain ratio's header names its convention, the options' one */
    cr_assert(csv_col(&c, "eps_ratio=eps_yy/eps_xx [1]") >= 0);
    double ex = csv_num(&c, 1, csv_col(&c, "eps_xx [1]")), ey = csv_num(&c, 1, csv_col(&c, "eps_yy [1]"));
    cr_assert_float_eq(csv_num(&c, 1, csv_col(&c, "eps_ratio=eps_yy/eps_xx [1]")), ey / ex, 1e-6 * ey / ex);
    csv_free(&c);
}

Test(export, planes_and_onset_curve)
{
    write_file("p.ini", "[scene]\nstages = planes, stability\n[cells]\nkappa = 0, 3\n[planes]\nsamples = 3000\nbins = 6\n"
                        "[stability]\npath = curve\npoints = 5\n");
    cr_assert_eq(sh("%s run p.ini -o p.h5 --quiet && %s export p.h5", exe(), exe()), 0, "%s", out);
    csv c = {0};
    csv_read("p-csv/planes.csv", &c); /* the default DIR: OUT-csv */
    cr_assert_eq(c.rows, 6);
    cr_assert_str_eq(c.cell[4][csv_col(&c, "cut")], "transverse");
    same_column(&c, 1, "vertical [1]", "p.h5", "/planes/kappa_1/fractions", 3, 2);
    same_column(&c, 0, "oblique_stderr [1]", "p.h5", "/planes/kappa_0/stderr", 3, 1);
    csv_read("p-csv/onset.csv", &c);
    cr_assert_eq(c.rows, 5);
    same_column(&c, -1, "kh [1]", "p.h5", "/stability/curve/kh", 1, 0);
    cr_assert_str_eq(c.cell[2][csv_col(&c, "mode_name")], "checkerboard");
    cr_assert(access("p-csv/series.csv", F_OK) != 0, "a table the file does not have");
    /* Fig 4's histograms: per kappa, cut and bin, the counts in the file */
    csv_read("p-csv/planes_histogram.csv", &c);
    cr_assert_eq(c.rows, 2 * 3 * 6);
    size_t n = 0;
    double *hist = h5_doubles("p.h5", "/planes/kappa_1/histogram", &n);
    cr_assert_eq(n, 18);
    for (size_t r = 18; r < 36; r++) { /* kappa_1: transverse is the second cut */
        cr_assert_eq(csv_num(&c, r, csv_col(&c, "count")), hist[r - 18], "row %zu", r);
        cr_assert_str_eq(c.cell[r][csv_col(&c, "cut")], r - 18 < 6 ? "sagittal" : r - 18 < 12 ? "transverse" : "coronal");
    }
    cr_assert_eq(csv_num(&c, 23, csv_col(&c, "angle_hi [deg]")), 90.0);
    free(hist);
    csv_free(&c);
}

Test(export, tissue_onsets)
{
    write_file("t.ini", "[scene]\nstages = tissue\n[tissue]\netas = 1, 0.95\nnx = 16\nnf = 2\nns = 16\n");
    /* under AddressSanitizer: OpenMPI (PETSc's) leaves allocations at exit that leak
     * detection cannot attribute (scripts/sanitize.sh); the rest of the checks stay on */
    int rc = sh("ASAN_OPTIONS=\"${ASAN_OPTIONS:-}:detect_leaks=0\" %s run t.ini -o t.h5 --quiet", exe());
    if (rc != 0 && strstr(out, "without"))
        cr_skip_test("built without the tissue model: %s", out);
    cr_assert_eq(rc, 0, "%s", out);
    cr_assert_eq(sh("%s export t.h5 --csv t", exe()), 0, "%s", out);
    csv c = {0};
    csv_read("t/tissue.csv", &c);
    cr_assert_eq(c.rows, 2);
    same_column(&c, -1, "eps_xx [1]", "t.h5", "/tissue/eps_xx", 1, 0);
    same_column(&c, -1, "g2 [1]", "t.h5", "/tissue/g", 3, 1);
    cr_assert_str_eq(c.cell[0][csv_col(&c, "loading")], "compression");
    csv_free(&c);
    /* the post-buckling amplitude series, one row per step of each point */
    write_file("q.ini", "[scene]\nstages = tissue\n[tissue]\netas = 1\nnx = 16\nnf = 2\nns = 16\npost_steps = 4\n");
    cr_assert_eq(sh("ASAN_OPTIONS=\"${ASAN_OPTIONS:-}:detect_leaks=0\" %s run q.ini -o q.h5 --quiet && %s export q.h5", exe(),
                    exe()), 0, "%s", out);
    csv_read("q-csv/post.csv", &c);
    cr_assert_eq(c.rows, 4);
    same_column(&c, -1, "amplitude [h]", "q.h5", "/tissue/point_0/post/amplitude", 1, 0);
    same_column(&c, -1, "t_over_tc [1]", "q.h5", "/tissue/point_0/post/factor", 1, 0);
    cr_assert_str_eq(c.cell[2][csv_col(&c, "point")], "0");
    csv_free(&c);
}

/* The Python reader (python/folia_results.py) opens a result by kappa value: the same
 * groups as by index, a missing value named with the ones there are. */
Test(export, python_reader_by_kappa_value)
{
    run_small();
    write_file("r.py",
               "import sys, h5py, numpy as np\n"
               "sys.path.insert(0, sys.argv[1] + '/python')\n"
               "from folia_results import Result\n"
               "f = h5py.File('s.h5', 'r')\n"
               "with Result('s.h5') as r:\n"
               "    assert r.kappas == [0.0, 4.0], r.kappas\n"
               "    k = r.kappa(4)\n"
               "    assert k.index == 1\n"
               "    assert np.array_equal(k.final_F_mean.ravel(), f['fit/kappa_1/final_F_mean'][()])\n"
               "    assert k.eps_ratio == f['fit/kappa_1'].attrs['eps_ratio']\n"
               "    off = f['cells/kappa_1/series/offsets'][()]\n"
               "    assert np.array_equal(k.series('F', clone=2), f['cells/kappa_1/series/F'][off[2]:off[3]])\n"
               "    assert 'stages = cells, fit, stability' in r.scene_text\n"
               "    try:\n"
               "        r.kappa(2)\n"
               "        sys.exit('kappa 2 found')\n"
               "    except KeyError as e:\n"
               "        assert 'the file has kappa = 0, 4' in str(e), e\n");
    cr_assert_eq(sh("/usr/bin/python3 r.py %s", src()), 0, "%s", out);
    cr_assert_eq(sh("/usr/bin/python3 %s/python/folia_results.py s.h5", src()), 0, "%s", out);
    cr_assert(strstr(out, "kappa 4: cells, fit; mean final F diagonal"), "%s", out);
}

/* Bad input: exit 2 and a message naming the problem, nothing written. */
Test(export, bad_input)
{
    run_small();
    cr_assert_eq(sh("%s export missing.h5", exe()), 2, "%s", out);
    cr_assert(strstr(out, "missing.h5: cannot read"), "%s", out);
    cr_assert_eq(sh("%s export s.ini --csv x", exe()), 2, "%s", out);
    cr_assert(strstr(out, "not an HDF5 file"), "%s", out);
    char p[512];
    snprintf(p, sizeof p, "%s/other.h5", dir);
    hid_t f = H5Fcreate(p, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    H5Fclose(f);
    cr_assert_eq(sh("%s export other.h5 --csv x", exe()), 2, "%s", out);
    cr_assert(strstr(out, "not a folia result"), "%s", out);
    cr_assert_eq(sh("%s export s.h5 --csv s.ini/tables", exe()), 2, "%s", out);
    cr_assert(strstr(out, "s.ini/tables: cannot create the directory"), "%s", out);
    cr_assert_eq(sh("%s export s.h5 --csv s.ini", exe()), 2, "%s", out);
    cr_assert(strstr(out, "s.ini: exists and is not a directory"), "%s", out);
    cr_assert_eq(sh("%s export", exe()), 2, "%s", out);
    cr_assert(strstr(out, "no result file given"), "%s", out);
    cr_assert(access("x", F_OK) != 0 && access("s-csv", F_OK) != 0, "written after an error");
    cr_assert_eq(sh("%s help export", exe()), 0, "%s", out);
    cr_assert(strstr(out, "usage: folia export OUT.h5 [--csv DIR]"), "%s", out);
}
