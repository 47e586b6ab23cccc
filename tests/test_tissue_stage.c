/* Tests of the tissue stage of a run (src/run/tissue_stage.c): the stage against the library's
 * fol_tissue_onset for the same parameters, the /tissue datasets and the control net,
 * the XDMF sidecar's references, PETSc only with the stage, a resume after SIGKILL that
 * skips the finished points and gives the same data, a failing Newton solve; with
 * post_steps, the continuation against fol_tissue_postbuckle (flat and curved), its
 * sidecar OUT.post.xmf and its resume.  Coarse meshes (nx 16, nf 2, ns 16: 0.1-0.3 s a
 * point, about 1 s with 7 post-buckling steps). */
#include <criterion/criterion.h>
#include <dirent.h>
#include <hdf5.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "folia/io.h"
#include "folia/run.h"
#include "folia/scene.h"
#include "folia/stability.h"
#include "folia/tissue.h"

#include "scratch.h"


static void setup(void)
{
    scratch_make("test_tissue_stage");
}

static void teardown(void)
{
    scratch_remove();
}

TestSuite(tissue_stage, .init = setup, .fini = teardown, .timeout = 300);

#define POST "post_steps = 7\npost_from = 0.9\npost_to = 1.2\npost_amplitude = 5e-3\n"
/* the cell (tissue.model = cell): these tests are of its search, checkpoints and fields */
#define MESH "model = cell\nnx = 16\nnf = 2\nns = 16\n"
/* compression and case 1 (film growth with e3 growth) at eps_yy/eps_xx = 0 and 0.5 */
static const char *SCENE = "[scene]\nstages = tissue\n[tissue]\nmu_ratio = 10\ncases = 0, 1\npath = ratio\n"
                           "eps_ratios = 0, 0.5\n" MESH;

static int run_text(const char *text, const char *out, fol_run_summary *sum, fol_error *err)
{
    fol_scene sc;
    int rc = fol_scene_parse(&sc, text, "test.ini", NULL, 0, err);
    if (rc)
        return rc;
    fol_run_options o = {.output = out};
    rc = fol_run(&sc, &o, sum, err);
    fol_scene_free(&sc);
    return rc;
}

static void *read_all(fol_h5 *h, const char *path, char type, size_t *n)
{
    void *v = NULL;
    fol_error e;
    cr_assert_eq(fol_h5_read_array(h, path, type, &v, n, &e), FOL_OK, "%s", e.msg);
    return v;
}

/* The stage's points equal fol_tissue_onset on the same parameters to every bit. */
Test(tissue_stage, reproduces_fol_tissue_onset_and_writes_every_field)
{
    char out[512];
    snprintf(out, sizeof out, "%s/t.h5", dir);
    fol_run_summary sum;
    fol_error e;
    cr_assert_eq(fol_tissue_initialized(), 0);
    cr_assert_eq(run_text(SCENE, out, &sum, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(sum.tissue_points_run, 4);
    cr_assert_eq(fol_tissue_initialized(), 1, "the stage brings PETSc up");
    fol_h5 h;
    cr_assert_eq(fol_h5_open_read(&h, out, &e), FOL_OK, "%s", e.msg);
    size_t n, m;
    double *eps = read_all(&h, "/tissue/eps_xx", 'd', &n), *tlo = read_all(&h, "/tissue/t_lo", 'd', &m);
    double *thi = read_all(&h, "/tissue/t_hi", 'd', &m), *eig = read_all(&h, "/tissue/eig_hi", 'd', &m);
    int32_t *mode = read_all(&h, "/tissue/mode", 'i', &m), *steps = read_all(&h, "/tissue/steps", 'i', &m);
    int32_t *ld = read_all(&h, "/tissue/loading", 'i', &m), *cs = read_all(&h, "/tissue/case", 'i', &m);
    double *pv = read_all(&h, "/tissue/path_value", 'd', &m);
    int64_t *dofs = read_all(&h, "/tissue/dofs", 'l', &m);
    cr_assert_eq(n, 4);
    static const int want_case[4] = {0, 0, 1, 1};
    static const double want_c[4] = {0, 0.5, 0, 0.5};
    for (size_t i = 0; i < n; i++) {
        cr_assert_eq(cs[i], want_case[i]);
        cr_assert_eq(pv[i], want_c[i]);
        fol_tissue_params p;
        fol_tissue_defaults(&p);
        p.mu_ratio = 10;
        p.nx = 16, p.nf = 2, p.ns = 16;
        p.path = FOL_PATH_RATIO;
        p.path_value = want_c[i];
        p.loading = cs[i] ? FOL_TISSUE_FILM_GROWTH : FOL_TISSUE_COMPRESSION;
        p.e3_growth = cs[i] == 1;
        cr_assert_eq(ld[i], p.loading);
        fol_tissue_result r;
        cr_assert_eq(fol_tissue_onset(&p, &r, &e), FOL_OK, "%s", e.msg);
        cr_assert(r.eps_xx == eps[i] && r.t_lo == tlo[i] && r.t_hi == thi[i] && r.eig_hi == eig[i],
                  "point %zu: stage %.17g [%.17g, %.17g], library %.17g [%.17g, %.17g]", i, eps[i], tlo[i], thi[i],
                  r.eps_xx, r.t_lo, r.t_hi);
        cr_assert_eq(mode[i], r.mode);
        cr_assert_eq(steps[i], r.steps);
        cr_assert_eq(dofs[i], r.dofs);
        /* the history: every converged step, the start first, n_neg > 0 exactly at the unstable
         * steps, the eigenvalues known at the bracket ends */
        char path[128];
        snprintf(path, sizeof path, "/tissue/point_%zu/history/t", i);
        double *ht = read_all(&h, path, 'd', &m);
        cr_assert_eq((int)m, r.n_history);
        cr_assert_eq(ht[0], 0.0);
        snprintf(path, sizeof path, "/tissue/point_%zu/history/n_neg", i);
        int32_t *hn = read_all(&h, path, 'i', &m);
        snprintf(path, sizeof path, "/tissue/point_%zu/history/eig", i);
        double *he = read_all(&h, path, 'd', &m);
        int known = 0;
        for (size_t k = 0; k < m; k++) {
            cr_assert_eq(ht[k], r.history[k].t);
            cr_assert_eq(hn[k] > 0, ht[k] >= thi[i], "step %zu at t = %g: %d negative eigenvalues", k, ht[k], hn[k]);
            if (!isnan(he[k])) {
                known++;
                cr_assert(ht[k] == tlo[i] ? he[k] > 0 : ht[k] == thi[i] && he[k] < 0, "eig %g at t = %g", he[k], ht[k]);
            }
        }
        cr_assert_eq(known, 2, "eigenvalues known at the two bracket ends");
        free(ht);
        free(hn);
        free(he);
    }
    free(eps); free(tlo); free(thi); free(eig); free(mode); free(steps); free(ld); free(cs); free(pv); free(dofs);
    fol_h5_close(&h);
}

/* The control net: the reference net spans the cell (top at h = 1, bottom clamped: u = 0
 * there), x = Fbar X + u for compression, the mode normalised to max |component| 1. */
Test(tissue_stage, control_net_is_the_state_and_mode)
{
    char out[512];
    snprintf(out, sizeof out, "%s/c.h5", dir);
    fol_error e;
    fol_run_summary sum;
    cr_assert_eq(run_text("[scene]\nstages = tissue\n[tissue]\netas = 1\n" MESH, out, &sum, &e), FOL_OK, "%s", e.msg);
    fol_h5 h;
    cr_assert_eq(fol_h5_open_read(&h, out, &e), FOL_OK, "%s", e.msg);
    size_t n, m;
    double *X = read_all(&h, "/tissue/point_0/mesh/X", 'd', &n), *u = read_all(&h, "/tissue/point_0/mesh/u", 'd', &m);
    double *x = read_all(&h, "/tissue/point_0/mesh/x", 'd', &m), *md = read_all(&h, "/tissue/point_0/mesh/mode", 'd', &m);
    double *thi = read_all(&h, "/tissue/t_hi", 'd', &m), n1;
    cr_assert_eq(fol_h5_read_attr_f64(&h, "/tissue/point_0/mesh", "n1", &n1, &e), FOL_OK, "%s", e.msg);
    double top = -1e9, bottom = 1e9, big = 0;
    for (size_t i = 0; i < n / 3; i++) {
        top = fmax(top, X[3 * i + 2]);
        bottom = fmin(bottom, X[3 * i + 2]);
        cr_assert_float_eq(x[3 * i], (1 - thi[0]) * X[3 * i] + u[3 * i], 1e-12);
        cr_assert_float_eq(x[3 * i + 2], X[3 * i + 2] + u[3 * i + 2], 1e-12);
        for (int d = 0; d < 3; d++)
            big = fmax(big, fabs(md[3 * i + d]));
        if (i < (size_t)n1) /* the first row of control points is the clamped bottom */
            cr_assert(u[3 * i] == 0 && u[3 * i + 2] == 0);
    }
    cr_assert_float_eq(top, 1.0, 1e-12);
    cr_assert(bottom < -10.0, "substrate at least 10 h deep: %g", bottom);
    cr_assert_float_eq(big, 1.0, 1e-12);
    free(X); free(u); free(x); free(md); free(thi);
    fol_h5_close(&h);
}

/* Every HDF5 reference "BASE.h5:/path" of the XDMF file xmf names a dataset of out with the
 * stated size; the count of references. */
static int sidecar_refs(const char *xmf, const char *out)
{
    FILE *f = fopen(xmf, "r");
    cr_assert_not_null(f);
    size_t cap = 1 << 16, len = 0, got;
    char *text = malloc(cap);
    while ((got = fread(text + len, 1, cap - 1 - len, f)) > 0)
        if ((len += got) == cap - 1)
            cr_assert_not_null(text = realloc(text, cap *= 2));
    text[len] = '\0';
    fclose(f);
    const char *slash = strrchr(out, '/');
    char base[256];
    snprintf(base, sizeof base, "%s:", slash ? slash + 1 : out);
    fol_error e;
    fol_h5 h;
    cr_assert_eq(fol_h5_open_read(&h, out, &e), FOL_OK, "%s", e.msg);
    int refs = 0;
    for (const char *s = text; (s = strstr(s, "<DataItem Dimensions=\"")); s++) {
        size_t a = 0, b = 1;
        char path[256];
        int k = sscanf(s, "<DataItem Dimensions=\"%zu %zu\"", &a, &b);
        const char *at = strstr(s, base);
        cr_assert(k == 2 && at && sscanf(at + strlen(base), "%255[^<]", path) == 1, "bad DataItem near %.80s", s);
        cr_assert(fol_h5_exists(&h, path), "the sidecar names %s, which %s lacks", path, out);
        void *v;
        size_t n;
        cr_assert_eq(fol_h5_read_array(&h, path, 'd', &v, &n, &e), FOL_OK, "%s", e.msg);
        cr_assert_eq(n, a * b, "%s holds %zu numbers, the sidecar says %zu x %zu", path, n, a, b);
        free(v);
        refs++;
    }
    fol_h5_close(&h);
    free(text);
    return refs;
}

/* Every HDF5 reference of OUT.tissue.xmf names a dataset of OUT.h5 with the stated size. */
Test(tissue_stage, xdmf_refers_to_datasets_that_exist)
{
    char out[512], xmf[512];
    snprintf(out, sizeof out, "%s/x.h5", dir);
    snprintf(xmf, sizeof xmf, "%s/x.tissue.xmf", dir);
    fol_error e;
    fol_run_summary sum;
    cr_assert_eq(run_text(SCENE, out, &sum, &e), FOL_OK, "%s", e.msg);
    cr_assert_str_eq(sum.tissue_xdmf, xmf);
    cr_assert_eq(sidecar_refs(xmf, out), 4 * 5, "4 points x (cells, x, mode, u, X)");
    cr_assert_str_eq(sum.post_xdmf, "", "no post-buckling, no OUT.post.xmf");
    /* and meshio, an independent reader, takes it */
    char cmd[1200];
    snprintf(cmd, sizeof cmd,
             "/usr/bin/python3 -c \"import meshio; r = meshio.xdmf.TimeSeriesReader('%s'); p, c = r.read_points_cells(); "
             "assert r.num_steps == 4 and c[0].type == 'quad', (r.num_steps, c[0].type)\"", xmf);
    cr_assert_eq(system(cmd), 0, "meshio cannot read %s", xmf);
}

/* A scene without the tissue stage never brings PETSc up. */
Test(tissue_stage, a_scene_without_the_stage_does_not_initialise_petsc)
{
    char out[512];
    snprintf(out, sizeof out, "%s/s.h5", dir);
    fol_error e;
    fol_run_summary sum;
    cr_assert_eq(run_text("[scene]\nstages = stability\n[stability]\npath = eta\neta = 1\n[tissue]\nnx = 8\n", out, &sum, &e), FOL_OK, "%s",
                 e.msg);
    cr_assert_eq(fol_tissue_initialized(), 0);
    cr_assert_eq(sum.tissue_points_run, 0);
    cr_assert_str_eq(sum.tissue_xdmf, "");
}

/* ---- the folia command: a failing point, a kill and a resume ---------------------------------- */

static int sh(const char *fmt, const char *a)
{
    char cmd[2048];
    snprintf(cmd, sizeof cmd, "cd %s && ", dir);
    snprintf(cmd + strlen(cmd), sizeof cmd - strlen(cmd), fmt, getenv("FOLIA_EXE"), a);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

Test(tissue_stage, a_failing_newton_solve_names_the_point_and_step_and_writes_no_result)
{
    write_file("s.ini", SCENE);
    int st = sh("PETSC_OPTIONS='-tissue_snes_max_it 1 -tissue_snes_rtol 1e-30 -tissue_snes_atol 1e-300' "
                "%s run s.ini -o out.h5 --quiet > log 2>&1%s", "");
    const char *log = read_file("log");
    cr_assert_eq(st, 1, "exit status %d: %s", st, log);
    cr_assert(strstr(log, "tissue point 1 of 4 (case 0 (compression), eps_ratio 0)") &&
              strstr(log, "Newton did not converge at load step"), "%s", log);
    char path[512];
    snprintf(path, sizeof path, "%s/out.h5", dir);
    cr_assert_neq(access(path, F_OK), 0, "a failed run left a result file");
}

/* data of a and b equal, /tissue/seconds (wall time) aside */
static herr_t same_dataset(hid_t fa, const char *name, const H5O_info_t *info, void *op)
{
    hid_t fb = *(hid_t *)op;
    if (info->type != H5O_TYPE_DATASET || !strcmp(name, "tissue/seconds"))
        return 0;
    hid_t a = H5Dopen2(fa, name, H5P_DEFAULT), b = H5Dopen2(fb, name, H5P_DEFAULT);
    cr_assert(b >= 0, "/%s is missing after the resume", name);
    hid_t t = H5Dget_type(a), s = H5Dget_space(a), sb = H5Dget_space(b);
    size_t n = (size_t)H5Sget_simple_extent_npoints(s) * H5Tget_size(t);
    cr_assert_eq(H5Sextent_equal(s, sb), 1, "/%s: shapes differ", name);
    if (H5Tis_variable_str(t) > 0) { /* text (the scene): by contents, not by pointers */
        char *sx = NULL, *sy = NULL;
        cr_assert(H5Dread(a, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, &sx) >= 0 && H5Dread(b, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, &sy) >= 0);
        cr_assert(sx && sy && !strcmp(sx, sy), "/%s differs after the resume", name);
        H5free_memory(sx); H5free_memory(sy);
        H5Tclose(t); H5Sclose(s); H5Sclose(sb); H5Dclose(a); H5Dclose(b);
        return 0;
    }
    char *x = calloc(n + 1, 1), *y = calloc(n + 1, 1);
    cr_assert(H5Dread(a, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, x) >= 0 && H5Dread(b, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, y) >= 0);
    cr_assert(!memcmp(x, y, n), "/%s differs after the resume", name);
    free(x); free(y);
    H5Tclose(t); H5Sclose(s); H5Sclose(sb); H5Dclose(a); H5Dclose(b);
    return 0;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* Runs scene (n points) to ref.h5, then again killed once its first checkpoint is there
 * and resumed (with_scene: naming the scene again, else from the checkpoint alone): the
 * resumed run computes only the points the checkpoint lacks and writes the same data as
 * ref.h5 (wall time aside), /scene/text included.  In between, the checkpoint (of a
 * tissue-only run: no word of clones) stops a fresh run over it. */
static void kill_resume_compare(const char *scene, int n, int with_scene)
{
    write_file("s.ini", scene);
    cr_assert_eq(sh("%s run s.ini -o ref.h5 --quiet > ref.log 2>&1%s", ""), 0, "%s", read_file("ref.log"));
    /* a run killed once its first checkpoint (after point 1) is there */
    char ck[512];
    snprintf(ck, sizeof ck, "%s/out.h5.ckpt", dir);
    pid_t pid = fork();
    cr_assert(pid >= 0);
    if (pid == 0) {
        if (chdir(dir) != 0 || !freopen("kill.log", "w", stderr))
            _exit(99);
        execl(getenv("FOLIA_EXE"), "folia", "run", "s.ini", "-o", "out.h5", (char *)NULL);
        _exit(98);
    }
    struct stat sb;
    double t0 = now();
    int st = 0, finished = 0;
    while (stat(ck, &sb) != 0 && now() - t0 < 120) {
        if (waitpid(pid, &st, WNOHANG) == pid) {
            finished = 1;
            break;
        }
        usleep(1000);
    }
    cr_assert(!finished, "the run ended before its first checkpoint: %s", read_file("kill.log"));
    kill(pid, SIGKILL);
    waitpid(pid, &st, 0);
    char path[512];
    snprintf(path, sizeof path, "%s/out.h5", dir);
    cr_assert_neq(access(path, F_OK), 0, "a killed run left a result file");
    cr_assert_eq(sh("%s info out.h5.ckpt > info.log 2>&1%s", ""), 0, "%s", read_file("info.log"));
    const char *info = read_file("info.log");
    cr_assert(strstr(info, "tissue points") && !strstr(info, "clone"), "%s", info);
    cr_assert_eq(sh("%s run s.ini -o out.h5 --quiet > fresh.log 2>&1%s", ""), 2, "%s", read_file("fresh.log"));
    const char *fresh = read_file("fresh.log");
    cr_assert(strstr(fresh, "out.h5.ckpt is there") && strstr(fresh, "finished tissue point") &&
                  strstr(fresh, "--overwrite-checkpoint") && !strstr(fresh, "clone"), "%s", fresh);
    cr_assert_eq(sh(with_scene ? "%s run s.ini --resume out.h5 > resume.log 2>&1%s" : "%s run --resume out.h5 > resume.log 2>&1%s", ""),
                 0, "%s", read_file("resume.log"));
    const char *log = read_file("resume.log");
    int kept = 0, total = 0, computed = 0;
    const char *l = strstr(log, "tissue: ");
    cr_assert(l && sscanf(l, "tissue: %d of %d points from the checkpoint", &kept, &total) == 2, "%s", log);
    for (int i = 1; i <= n; i++) {
        char what[32];
        snprintf(what, sizeof what, "tissue %d/%d ", i, n);
        computed += strstr(log, what) != NULL;
    }
    cr_assert(kept >= 1 && total == n && computed == n - kept, "kept %d of %d, computed %d: %s", kept, total, computed,
              log);
    /* each point's line carries the stage's ETA; after the last one nothing is left */
    char last[32];
    snprintf(last, sizeof last, "tissue %d/%d ", n, n);
    const char *lp = strstr(log, last), *eta = lp ? strstr(lp, "stage ETA ") : NULL;
    cr_assert(eta && !strncmp(eta, "stage ETA 0 s)", 14), "%s", log);
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    char ref[512];
    snprintf(ref, sizeof ref, "%s/ref.h5", dir);
    hid_t fa = H5Fopen(ref, H5F_ACC_RDONLY, H5P_DEFAULT), fb = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    cr_assert(fa >= 0 && fb >= 0);
    H5Ovisit2(fa, H5_INDEX_NAME, H5_ITER_INC, same_dataset, &fb, H5O_INFO_BASIC);
    H5Fclose(fa);
    H5Fclose(fb);
    cr_assert_neq(access(ck, F_OK), 0, "the finished run left its checkpoint behind");
    /* info's table of the points: a point without a case (a path of its own) shows none,
     * not the -1 the file holds */
    cr_assert_eq(sh("%s info out.h5 > info2.log 2>&1%s", ""), 0, "%s", read_file("info2.log"));
    const char *table = strstr(read_file("info2.log"), "onset points):");
    cr_assert(table && !strstr(table, " -1 "), "%s", read_file("info2.log"));
}

Test(tissue_stage, resume_after_sigkill_skips_finished_points_and_gives_the_same_data)
{
    kill_resume_compare(SCENE, 4, 1);
}

/* growth = fit (cells -> fit -> tissue): the given growth g1, g2, g3 is the diagonal of
 * each kappa's mean final F, the cell's X1 along the larger in-plane growth; the same
 * point from fol_tissue_onset, the onset's g on the path g1 = 1/(1 - t), g_i = g_i^s. */
Test(tissue_stage, growth_from_the_fit_grows_the_film_along_F)
{
    char out[512];
    snprintf(out, sizeof out, "%s/f.h5", dir);
    fol_error e;
    fol_run_summary sum;
    const char *text = "[scene]\nstages = cells, fit, tissue\n[cells]\ninitial = block\nblock_n = 2\nkappa = 0, 8\n"
                       "stop_factor = 2\n[tissue]\ngrowth = fit\nloading = film-growth\n" MESH;
    cr_assert_eq(run_text(text, out, &sum, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(sum.tissue_points_run, 2);
    fol_h5 h;
    cr_assert_eq(fol_h5_open_read(&h, out, &e), FOL_OK, "%s", e.msg);
    size_t n, m;
    double *given = read_all(&h, "/tissue/growth_given", 'd', &n), *g = read_all(&h, "/tissue/g", 'd', &m);
    double *tlo = read_all(&h, "/tissue/t_lo", 'd', &m), *thi = read_all(&h, "/tissue/t_hi", 'd', &m);
    double *eps = read_all(&h, "/tissue/eps_xx", 'd', &m), *pv = read_all(&h, "/tissue/path_value", 'd', &m);
    int32_t *sw = read_all(&h, "/tissue/swapped", 'i', &m), *ki = read_all(&h, "/tissue/kappa_index", 'i', &m);
    cr_assert_eq(n, 6);
    for (int i = 0; i < 2; i++) {
        char path[64];
        snprintf(path, sizeof path, "/fit/kappa_%d/final_F_mean", i);
        double *F = read_all(&h, path, 'd', &m);
        cr_assert_eq(ki[i], i);
        cr_assert_eq(sw[i], F[4] > F[0]);
        cr_assert_eq(given[3 * i + sw[i]], F[0]);
        cr_assert_eq(given[3 * i + 1 - sw[i]], F[4]);
        cr_assert_eq(given[3 * i + 2], F[8]);
        double t = 0.5 * (tlo[i] + thi[i]), s = log(1.0 / (1.0 - t)) / log(given[3 * i]);
        cr_assert_float_eq(g[3 * i + sw[i]], 1.0 / (1.0 - t), 1e-12, "g1 = 1/(1 - t)");
        cr_assert_float_eq(g[3 * i + 1 - sw[i]], pow(given[3 * i + 1], s), 1e-12, "g2 = g2^s on the path to F");
        cr_assert_float_eq(eps[i], 1.0 - 1.0 / g[3 * i], 1e-12);
        fol_tissue_params p;
        fol_tissue_defaults(&p);
        p.nx = 16, p.nf = 2, p.ns = 16;
        p.loading = FOL_TISSUE_FILM_GROWTH;
        p.path = FOL_PATH_RATIO;
        p.path_value = pv[i];
        p.g1 = given[3 * i], p.g2 = given[3 * i + 1], p.g3 = given[3 * i + 2];
        fol_tissue_result r;
        cr_assert_eq(fol_tissue_onset(&p, &r, &e), FOL_OK, "%s", e.msg);
        cr_assert(r.t_lo == tlo[i] && r.t_hi == thi[i], "kappa index %d: [%.17g, %.17g] against [%.17g, %.17g]", i, r.t_lo,
                  r.t_hi, tlo[i], thi[i]);
        free(F);
    }
    free(given); free(g); free(tlo); free(thi); free(eps); free(pv); free(sw); free(ki);
    fol_h5_close(&h);
}

/* tissue.model = auto (the default): the flat onsets by the reduced model, both sides of
 * equi-biaxial (c = 2: uniaxial-x2, which plane strain refused before), the model in the
 * file (column and attribute), no control net or XDMF grid for them; the same point by the
 * plane-strain cell (its mirror image) within its in-plane discretisation error. */
Test(tissue_stage, the_reduced_model_answers_flat_onsets_by_default)
{
    char out[512], cell[512];
    snprintf(out, sizeof out, "%s/r.h5", dir);
    snprintf(cell, sizeof cell, "%s/rc.h5", dir);
    fol_error e;
    fol_run_summary sum;
    cr_assert_eq(run_text("[scene]\nstages = tissue\n[tissue]\nmu_ratio = 10\npath = ratio\neps_ratios = 0.5, 2\n", out,
                          &sum, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(run_text("[scene]\nstages = tissue\n[tissue]\nmu_ratio = 10\npath = ratio\neps_ratios = 0.5, 2\n"
                          "model = cell\n", cell, &sum, &e), FOL_OK, "%s", e.msg);
    fol_h5 h, c;
    cr_assert_eq(fol_h5_open_read(&h, out, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(fol_h5_open_read(&c, cell, &e), FOL_OK, "%s", e.msg);
    size_t n, m;
    int32_t *model = read_all(&h, "/tissue/model", 'i', &n), *mode = read_all(&h, "/tissue/mode", 'i', &m);
    int32_t *cmodel = read_all(&c, "/tissue/model", 'i', &m), *cmode = read_all(&c, "/tissue/mode", 'i', &m);
    int32_t *mirrored = read_all(&c, "/tissue/mirrored", 'i', &m);
    double *ey = read_all(&h, "/tissue/eps_yy", 'd', &m), *cey = read_all(&c, "/tissue/eps_yy", 'd', &m);
    double *rho = read_all(&h, "/tissue/rho_h", 'd', &m), *kh = read_all(&h, "/tissue/kh", 'd', &m);
    cr_assert_eq(n, 2);
    for (int i = 0; i < 2; i++) {
        cr_assert_eq(model[i], FOL_TISSUE_MODEL_REDUCED);
        cr_assert_eq(cmodel[i], FOL_TISSUE_MODEL_CELL);
        cr_assert_eq(mode[i], i ? FOL_MODE_UNIAXIAL_X2 : FOL_MODE_UNIAXIAL_X1);
        cr_assert_eq(cmode[i], mode[i]);
        cr_assert_eq(mirrored[i], i);
        cr_assert(fabs(cey[i] / ey[i] - 1.0) < 1e-3, "point %d: cell eps_yy %.9f, reduced %.9f", i, cey[i], ey[i]);
    }
    cr_assert(kh[1] == 0.0 && rho[1] > 0.5 && rho[1] < 0.6, "c = 2: kh %g rho_h %g", kh[1], rho[1]);
    cr_assert(!fol_h5_exists(&h, "/tissue/point_0/mesh") && fol_h5_exists(&c, "/tissue/point_0/mesh"));
    char *name = NULL;
    cr_assert_eq(fol_h5_read_attr_text(&h, "/tissue/point_1", "model", &name, &e), FOL_OK, "%s", e.msg);
    cr_assert_str_eq(name, "reduced");
    free(name);
    free(model); free(mode); free(cmodel); free(cmode); free(mirrored); free(ey); free(cey); free(rho); free(kh);
    fol_h5_close(&h);
    fol_h5_close(&c);
    /* post-buckling needs the cell: tissue.model = reduced cannot give it */
    cr_assert_eq(run_text("[scene]\nstages = tissue\n[tissue]\netas = 1\nmodel = reduced\n" POST, out, &sum, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "post-buckling needs the cell"), "%s", e.msg);
}

/* folia info prints the points; folia plot overlays them on the Fig 8 curve. */
Test(tissue_stage, info_table_and_fig8_overlay)
{
    write_file("p.ini", "[scene]\nstages = stability, tissue\n[stability]\npath = curve\npoints = 9\n[tissue]\n"
                         "cases = 1, 2, 0\npath = ratio\neps_ratios = 0.5\n" MESH);
    cr_assert_eq(sh("%s run p.ini -o p.h5 --quiet > run.log 2>&1%s", ""), 0, "%s", read_file("run.log"));
    cr_assert_eq(sh("%s info p.h5 > info.log 2>&1%s", ""), 0, "%s", read_file("info.log"));
    const char *info = read_file("info.log");
    cr_assert(strstr(info, "tissue (3 onset points):") && strstr(info, "film-growth     yes 1    ratio 0.5") &&
              strstr(info, "\n  path: ratio C is eps_yy/eps_xx = C") &&
              strstr(info, "uniaxial-x1") && strstr(info, "\n  uniaxial-x1: wave vector along X1"), "%s", info);
    cr_assert_eq(sh("%s plot p.h5 > plot.log 2>&1 && test -s p-figures/fig8_onset.png%s", ""), 0, "%s", read_file("plot.log"));
    /* the compression points are drawn above the growth cases' (they sit on one another) */
    write_file("z.py", "import sys, h5py, matplotlib\nmatplotlib.use('Agg')\n"
                       "sys.path.insert(0, sys.argv[1] + '/python')\nimport folia_plot as fp\n"
                       "figs = {}\nclass W:\n    def save(self, fig, stem): figs[stem] = fig\n"
                       "fp.fig8(h5py.File('p.h5', 'r'), W())\n"
                       "z = {l.get_label(): l.get_zorder() for l in figs['fig8_onset'].axes[0].lines}\n"
                       "comp = [v for k, v in z.items() if k.startswith('compression')]\n"
                       "cases = [v for k, v in z.items() if k.startswith('case ')]\n"
                       "assert comp and cases and min(comp) > max(cases), z\n"
                       /* and the legend of cases and modes fits in the figure */
                       "fig = figs['fig8_onset']; fig.canvas.draw(); r = fig.canvas.get_renderer()\n"
                       "lb = fig.axes[0].get_legend().get_window_extent(r)\n"
                       "assert lb.x0 >= -1 and lb.x1 <= fig.bbox.x1 + 1, (lb, fig.bbox)\n");
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "cd %s && /usr/bin/python3 z.py %s > z.log 2>&1", dir, getenv("FOLIA_SOURCE_ROOT"));
    cr_assert_eq(system(cmd), 0, "%s", read_file("z.log"));
}

/* ---- post-buckling through the stage (post_steps > 0) ------------------------------------- */


/* a direct call's frames, kept by the callback (rank 0) */
typedef struct frames {
    int n, s1, s3;
    double *x; /* n x s1 s3 x 2: (X1, X3) */
} frames;

static int keep(void *ctx, const fol_tissue_post_step *st, const fol_tissue_frame *fr, fol_error *err)
{
    frames *f = ctx;
    (void)st, (void)err;
    const size_t ns = (size_t)fr->s1 * fr->s3;
    f->s1 = fr->s1, f->s3 = fr->s3;
    f->x = realloc(f->x, (size_t)(f->n + 1) * 2 * ns * sizeof *f->x);
    memcpy(f->x + (size_t)f->n * 2 * ns, fr->x, 2 * ns * sizeof *fr->x);
    f->n++;
    return 0;
}

/* /tissue/point_I/post of the result h against fol_tissue_postbuckle on p, to every bit:
 * the steps table, the onset bracket and each step's deformed sample grid. */
static void post_equals_the_library(fol_h5 *h, int i, const fol_tissue_params *p, int nsteps, double from, double to,
                                    double amp)
{
    fol_tissue_result r;
    fol_tissue_post_step st[16];
    frames fr = {0};
    fol_error e;
    cr_assert_eq(fol_tissue_postbuckle(p, from, to, nsteps, amp, &r, st, keep, &fr, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(fr.n, nsteps);
    size_t n, m;
    double *tlo = read_all(h, "/tissue/t_lo", 'd', &m), *thi = read_all(h, "/tissue/t_hi", 'd', &m);
    cr_assert(tlo[i] == r.t_lo && thi[i] == r.t_hi, "the onset bracket is the library's");
    char g[96], path[160];
    snprintf(g, sizeof g, "/tissue/point_%d/post", i);
#define COL(var, name, type) snprintf(path, sizeof path, "%s/%s", g, name); var = read_all(h, path, type, &m)
    double *t, *fac, *a, *al, *gg;
    int32_t *its, *neg;
    COL(t, "t", 'd');
    n = m;
    cr_assert_eq((int)n, nsteps);
    COL(fac, "factor", 'd');
    COL(a, "amplitude", 'd');
    COL(al, "alignment", 'd');
    COL(gg, "g", 'd');
    cr_assert_eq(m, 3 * n);
    COL(its, "newton_its", 'i');
    COL(neg, "n_neg", 'i');
    for (size_t k = 0; k < n; k++) {
        cr_assert(t[k] == st[k].t && fac[k] == st[k].factor && a[k] == st[k].amplitude && al[k] == st[k].alignment &&
                      its[k] == st[k].newton_its && neg[k] == st[k].n_neg,
                  "step %zu: stage t %.17g A %.17g, library t %.17g A %.17g", k, t[k], a[k], st[k].t, st[k].amplitude);
        for (int c = 0; c < 3; c++)
            cr_assert_eq(gg[3 * k + c], st[k].g[c]);
        char name[32];
        snprintf(name, sizeof name, "x_%zu", k);
        double *x;
        COL(x, name, 'd');
        cr_assert_eq(m, 3 * (size_t)fr.s1 * fr.s3);
        for (size_t j = 0; j < m / 3; j++)
            cr_assert(x[3 * j] == fr.x[(k * m / 3 + j) * 2] && x[3 * j + 1] == 0 && x[3 * j + 2] == fr.x[(k * m / 3 + j) * 2 + 1],
                      "step %zu, sample %zu", k, j);
        free(x);
    }
#undef COL
    /* the continuation goes up through the onset (on the load grid under load control)
     * and the wave grows past it */
    for (size_t k = 0; k + 1 < n; k++) {
        if (p->post_control == FOL_TISSUE_POST_LOAD)
            cr_assert_float_eq(fac[k], from + (to - from) * k / (nsteps - 1.0), 1e-12);
        cr_assert(a[k + 1] > a[k], "amplitude %g then %g", a[k], a[k + 1]);
    }
    cr_assert(a[0] < 3 * amp && a[n - 1] > 50 * amp, "A from %g to %g h (imperfection %g h)", a[0], a[n - 1], amp);
    free(tlo); free(thi); free(t); free(fac); free(a); free(al); free(gg); free(its); free(neg); free(fr.x);
}

/* The flat box with post_steps: the onset as without it (the control net of
 * fol_tissue_onset_field), /post as the library's continuation, a path that stays stable
 * (A_imp = 5e-3: doc/tissue.md), OUT.post.xmf's references, meshio reads it. */
Test(tissue_stage, post_buckling_equals_the_library_and_its_sidecar_names_its_datasets)
{
    char out[512], xmf[512];
    snprintf(out, sizeof out, "%s/b.h5", dir);
    snprintf(xmf, sizeof xmf, "%s/b.post.xmf", dir);
    fol_error e;
    fol_run_summary sum;
    cr_assert_eq(run_text("[scene]\nstages = tissue\n[tissue]\netas = 1\n" MESH POST, out, &sum, &e), FOL_OK, "%s", e.msg);
    cr_assert_str_eq(sum.post_xdmf, xmf);
    fol_tissue_params p;
    fol_tissue_defaults(&p);
    p.nx = 16, p.nf = 2, p.ns = 16;
    fol_h5 h;
    cr_assert_eq(fol_h5_open_read(&h, out, &e), FOL_OK, "%s", e.msg);
    post_equals_the_library(&h, 0, &p, 7, 0.9, 1.2, 5e-3);
    fol_tissue_result r;
    fol_tissue_field f;
    cr_assert_eq(fol_tissue_onset_field(&p, &r, &f, &e), FOL_OK, "%s", e.msg);
    size_t m;
    double *x = read_all(&h, "/tissue/point_0/mesh/x", 'd', &m), *eps = read_all(&h, "/tissue/eps_xx", 'd', &m);
    int32_t *neg = read_all(&h, "/tissue/point_0/post/n_neg", 'i', &m);
    cr_assert_eq(eps[0], r.eps_xx);
    for (size_t j = 0; j < 3 * (size_t)f.n1 * f.n2 * f.n3; j++)
        cr_assert_eq(x[j], f.x[j], "the onset's control net, as without post-buckling");
    for (size_t k = 0; k < m; k++)
        cr_assert_eq(neg[k], 0, "step %zu: stable along the imperfect path", k);
    fol_tissue_field_free(&f);
    free(x); free(eps); free(neg);
    fol_h5_close(&h);
    cr_assert_eq(sidecar_refs(xmf, out), 7 * 3, "7 steps x (cells, x_K, X)");
    char cmd[1400];
    snprintf(cmd, sizeof cmd,
             "/usr/bin/python3 -c \"import meshio; r = meshio.xdmf.TimeSeriesReader('%s'); p, c = r.read_points_cells(); "
             "ts = [r.read_data(k)[0] for k in range(r.num_steps)]; "
             "assert r.num_steps == 7 and c[0].type == 'quad' and p.shape[1] == 3, (r.num_steps, c[0].type); "
             "assert all(abs(t - (0.9 + 0.05 * k)) < 1e-9 for k, t in enumerate(ts)), ts\"", xmf);
    cr_assert_eq(system(cmd), 0, "meshio cannot read %s", xmf);
    /* folia info: the points as without, and the last step's amplitude */
    char info[512];
    snprintf(info, sizeof info, "%s/info.txt", dir);
    FILE *fi = fopen(info, "w");
    cr_assert_not_null(fi);
    fol_run_describe_tissue(out, fi, 0);
    fclose(fi);
    const char *txt = read_file("info.txt");
    cr_assert(strstr(txt, "tissue (1 onset points):") && strstr(txt, "A_post") && strstr(txt, "compression"), "%s", txt);
    /* folia plot: the Fig 9d figure of the continuation */
    cr_assert_eq(sh("%s plot b.h5 -o bf --formats png > plot.log 2>&1 && test -s bf/fig9d_postbuckling.png%s", ""), 0,
                 "%s", read_file("plot.log"));
}

/* A point and its continuation are one unit of the checkpoint: killed after the first,
 * the resumed run computes the second only and writes the same /post data. */
Test(tissue_stage, resume_keeps_the_finished_points_post_buckling)
{
    kill_resume_compare("[scene]\nstages = tissue\n[tissue]\netas = 1, 0.95\n" MESH "post_steps = 4\n", 2, 0);
}

/* the library's parameters of the scenes' one-wavelength sector (MESH, film growth, R = 30 h) */
static void sector_params(fol_tissue_params *p)
{
    fol_tissue_defaults(p);
    p->nx = 16, p->nf = 2, p->ns = 16;
    p->loading = FOL_TISSUE_FILM_GROWTH;
    p->geometry = FOL_TISSUE_CYLINDER;
    p->radius = 30;
}

/* The curved domain (a one-wavelength sector at R = 30 h, the film growing by a given
 * anisotropic F^g as growth = fit gives it) through the stage: /post equals the
 * library's continuation. */
Test(tissue_stage, curved_post_buckling_through_the_stage)
{
    char out[512];
    snprintf(out, sizeof out, "%s/cy.h5", dir);
    fol_error e;
    fol_run_summary sum;
    cr_assert_eq(run_text("[scene]\nstages = tissue\n[tissue]\netas = 1\nloading = film-growth\ngeometry = cylinder\n"
                          "radius = 30\ng1 = 1.25\ng2 = 1.1\ng3 = 1.05\n" MESH POST,
                          out, &sum, &e), FOL_OK, "%s", e.msg);
    fol_tissue_params p;
    sector_params(&p);
    p.g1 = 1.25, p.g2 = 1.1, p.g3 = 1.05;
    fol_h5 h;
    cr_assert_eq(fol_h5_open_read(&h, out, &e), FOL_OK, "%s", e.msg);
    post_equals_the_library(&h, 0, &p, 7, 0.9, 1.2, 5e-3);
    fol_h5_close(&h);
}

/* post_control = amplitude through the stage: the key reaches the continuation, /post
 * equals the library's amplitude-controlled path (its loads are its own, the last at
 * post_to t_c) */
Test(tissue_stage, amplitude_controlled_post_buckling_through_the_stage)
{
    char out[512];
    snprintf(out, sizeof out, "%s/am.h5", dir);
    fol_error e;
    fol_run_summary sum;
    cr_assert_eq(run_text("[scene]\nstages = tissue\n[tissue]\netas = 1\nloading = film-growth\ngeometry = cylinder\n"
                          "radius = 30\npost_control = amplitude\n" MESH POST,
                          out, &sum, &e), FOL_OK, "%s", e.msg);
    fol_tissue_params p;
    sector_params(&p);
    p.post_control = FOL_TISSUE_POST_AMPLITUDE;
    fol_h5 h;
    cr_assert_eq(fol_h5_open_read(&h, out, &e), FOL_OK, "%s", e.msg);
    post_equals_the_library(&h, 0, &p, 7, 0.9, 1.2, 5e-3);
    size_t m;
    double *f = read_all(&h, "/tissue/point_0/post/factor", 'd', &m);
    cr_assert(m == 7 && fabs(f[6] - 1.2) < 1e-8 && fabs(f[1] - 0.95) > 1e-3, "the amplitude's loads, the last 1.2 t_c");
    free(f);
    fol_h5_close(&h);
}

/* The 3-D segment (Fig 9d's paper scene on a coarse 6/2/4 mesh) through the stage: /post
 * holds a hexahedral sample grid (s1 x s2 x s3, the axis s2 > 1) whose reference top is
 * the outer radius and whose deformed top's radius varies by each step's amplitude;
 * OUT.post.xmf names datasets of those sizes, meshio reads hexahedra at the 7 load
 * factors, and folia plot draws fig9d from it. */
Test(tissue_stage, segment_post_buckling_frames_are_a_hexahedral_grid)
{
    char out[512], xmf[512];
    snprintf(out, sizeof out, "%s/seg.h5", dir);
    snprintf(xmf, sizeof xmf, "%s/seg.post.xmf", dir);
    fol_error e;
    fol_run_summary sum;
    cr_assert_eq(run_text("[scene]\nstages = tissue\n[tissue]\netas = 1\nloading = film-growth\ngeometry = cylinder\n"
                          "radius = 30\ng1 = 1.25\ng2 = 1.1\ng3 = 1.05\ndim = 3\nnx = 6\nnf = 2\nns = 4\n" POST,
                          out, &sum, &e), FOL_OK, "%s", e.msg);
    cr_assert_str_eq(sum.post_xdmf, xmf);
    fol_h5 h;
    cr_assert_eq(fol_h5_open_read(&h, out, &e), FOL_OK, "%s", e.msg);
    double s[3];
    static const char *sn[] = {"s1", "s2", "s3"};
    for (int c = 0; c < 3; c++)
        cr_assert_eq(fol_h5_read_attr_f64(&h, "/tissue/point_0/post", sn[c], &s[c], &e), FOL_OK, "%s", e.msg);
    const size_t s1 = (size_t)s[0], s2 = (size_t)s[1], s3 = (size_t)s[2], ns = s1 * s2 * s3;
    cr_assert(s1 == 13 && s2 == 13 && s3 > 3, "6 elements each way in-plane: %zu x %zu x %zu", s1, s2, s3);
    size_t m;
    double *X = read_all(&h, "/tissue/point_0/post/X", 'd', &m), *amp = read_all(&h, "/tissue/point_0/post/amplitude", 'd', &m);
    cr_assert_eq(m, 7);
    int64_t *cells = read_all(&h, "/tissue/point_0/post/cells", 'l', &m);
    cr_assert_eq(m, 8 * (s1 - 1) * (s2 - 1) * (s3 - 1), "hexahedra: %zu numbers", m);
    free(cells);
    double ymax = 0.0;
    for (size_t j = (s3 - 1) * s1 * s2; j < ns; j++) { /* the top layer */
        cr_assert_float_eq(hypot(X[3 * j], X[3 * j + 2]), 30.0, 1e-11, "the reference top is at R");
        ymax = fmax(ymax, X[3 * j + 1]);
    }
    cr_assert(ymax > 5.0, "the segment spans the axis: %g", ymax);
    for (int k = 0; k < 7; k++) {
        char path[96];
        snprintf(path, sizeof path, "/tissue/point_0/post/x_%d", k);
        double *x = read_all(&h, path, 'd', &m), lo = INFINITY, hi = -INFINITY;
        cr_assert_eq(m, 3 * ns);
        for (size_t j = (s3 - 1) * s1 * s2; j < ns; j++) {
            lo = fmin(lo, hypot(x[3 * j], x[3 * j + 2]));
            hi = fmax(hi, hypot(x[3 * j], x[3 * j + 2]));
        }
        cr_assert(fabs(0.5 * (hi - lo) / amp[k] - 1.0) < 0.05, "step %d: top radius varies by %g, amplitude %g", k,
                  0.5 * (hi - lo), amp[k]);
        free(x);
    }
    cr_assert(amp[0] < 3 * 5e-3 && amp[6] > 50 * 5e-3, "A from %g to %g", amp[0], amp[6]);
    free(X);
    free(amp);
    fol_h5_close(&h);
    cr_assert_eq(sidecar_refs(xmf, out), 7 * 3, "7 steps x (cells, x_K, X)");
    char cmd[1400];
    snprintf(cmd, sizeof cmd,
             "/usr/bin/python3 -c \"import meshio; r = meshio.xdmf.TimeSeriesReader('%s'); p, c = r.read_points_cells(); "
             "ts = [r.read_data(k)[0] for k in range(r.num_steps)]; "
             "assert r.num_steps == 7 and c[0].type == 'hexahedron' and p.shape == (%zu, 3), (r.num_steps, c[0].type, p.shape); "
             "assert c[0].data.shape == (%zu, 8), c[0].data.shape; "
             "assert all(abs(t - (0.9 + 0.05 * k)) < 1e-9 for k, t in enumerate(ts)), ts\"",
             xmf, ns, (s1 - 1) * (s2 - 1) * (s3 - 1));
    cr_assert_eq(system(cmd), 0, "meshio cannot read %s", xmf);
    cr_assert_eq(sh("%s plot seg.h5 -o segf --formats png > plot.log 2>&1 && test -s segf/fig9d_postbuckling.png%s", ""), 0,
                 "%s", read_file("plot.log"));
}

/* `mpirun -np 2 folia run`: the tissue stage on two ranks, one writer.  The onset's
 * integer decisions (the inertia's bisection) make the brackets, strains, modes and wave
 * numbers the same to every bit as one process; the eigenvalues and fields agree to the
 * solver tolerance (parallel sums round differently); one result file, no other. */
Test(tissue_stage, two_mpi_ranks_give_one_file_with_the_same_onsets)
{
    write_file("s.ini", SCENE);
    cr_assert_eq(sh("%s run %s -o one.h5 --quiet", "s.ini"), 0);
    char cmd[1024], said[4096];
    snprintf(cmd, sizeof cmd, "cd %s && mpirun --oversubscribe -np 2 %s run s.ini -o two.h5 2>&1", dir, getenv("FOLIA_EXE"));
    FILE *pp = popen(cmd, "r");
    size_t k = fread(said, 1, sizeof said - 1, pp);
    said[k] = '\0';
    cr_assert_eq(pclose(pp), 0, "%s", said);
    const char *first = strstr(said, "result: two.h5"), *tp = strstr(said, "tissue 1/4");
    cr_assert(first && !strstr(first + 1, "result: two.h5"), "rank 0 alone reports the result: %s", said);
    cr_assert(tp && !strstr(tp + 1, "tissue 1/4"), "rank 0 alone reports progress: %s", said);
    DIR *d = opendir(dir); /* the two-rank run left its result and sidecar, nothing else */
    cr_assert_not_null(d);
    for (struct dirent *de; (de = readdir(d));)
        if (!strncmp(de->d_name, "two", 3))
            cr_assert(!strcmp(de->d_name, "two.h5") || !strcmp(de->d_name, "two.tissue.xmf"), "stray file %s",
                      de->d_name);
    closedir(d);
    char p1[512], p2[512];
    snprintf(p1, sizeof p1, "%s/one.h5", dir);
    snprintf(p2, sizeof p2, "%s/two.h5", dir);
    fol_h5 a, b;
    fol_error e;
    cr_assert_eq(fol_h5_open_read(&a, p1, &e), FOL_OK, "%s", e.msg);
    cr_assert_eq(fol_h5_open_read(&b, p2, &e), FOL_OK, "%s", e.msg);
    static const char *const same[] = {"/tissue/t_lo", "/tissue/t_hi", "/tissue/eps_xx", "/tissue/eps_yy", "/tissue/kh"};
    for (int i = 0; i < 5; i++) {
        size_t n, m;
        double *x = read_all(&a, same[i], 'd', &n), *y = read_all(&b, same[i], 'd', &m);
        cr_assert(n == 4 && m == 4 && !memcmp(x, y, n * sizeof *x), "%s differs between 1 and 2 ranks", same[i]);
        free(x);
        free(y);
    }
    size_t n, m;
    int32_t *ma = read_all(&a, "/tissue/mode", 'i', &n), *mb = read_all(&b, "/tissue/mode", 'i', &m);
    int32_t *ra = read_all(&a, "/tissue/ranks", 'i', &n), *rb = read_all(&b, "/tissue/ranks", 'i', &m);
    double *ea = read_all(&a, "/tissue/eig_hi", 'd', &n), *eb = read_all(&b, "/tissue/eig_hi", 'd', &m);
    for (size_t i = 0; i < n; i++) {
        cr_assert_eq(ma[i], mb[i]);
        cr_assert(ra[i] == 1 && rb[i] == 2, "ranks %d, %d", ra[i], rb[i]);
        cr_assert_lt(fabs(ea[i] - eb[i]), 1e-4 * fabs(ea[i]), "eig_hi %.10g against %.10g", ea[i], eb[i]);
    }
    free(ma); free(mb); free(ra); free(rb); free(ea); free(eb);
    fol_h5_close(&a);
    fol_h5_close(&b);
}

/* ---- a point between load steps: stopped, saved and continued (tissue_snapshot) ------------ */

#include "tissue/tissue_snapshot.h"

/* hooks that stop at the stop-th poll and keep a deep copy of the snapshot saved there */
typedef struct stopper {
    int polls, stop;
    tissue_snapshot snap;
    fol_tissue_post_step *steps; /* the continuation's table at the save (snap.next rows) */
    const fol_tissue_post_step *table;
} stopper;

static int stop_poll(void *ctx)
{
    stopper *s = ctx;
    return ++s->polls == s->stop ? 2 : 0;
}

static int stop_save(void *ctx, const tissue_snapshot *snap, fol_error *err)
{
    stopper *s = ctx;
    (void)err;
    s->snap = *snap;
    for (int i = 0; i < TISSUE_SNAP_VECS; i++) {
        s->snap.vec[i] = malloc((size_t)snap->n * sizeof *snap->vec[i]);
        memcpy(s->snap.vec[i], snap->vec[i], (size_t)snap->n * sizeof *snap->vec[i]);
    }
    if (snap->phase == TISSUE_SNAP_POST) {
        s->steps = malloc((size_t)snap->next * sizeof *s->steps);
        memcpy(s->steps, s->table, (size_t)snap->next * sizeof *s->steps);
    }
    return 0;
}

static void coarse(fol_tissue_params *p)
{
    fol_error e;
    cr_assert_eq(fol_tissue_init(&e), FOL_OK, "%s", e.msg);
    fol_tissue_defaults(p);
    p->nx = 16, p->nf = 2, p->ns = 16;
}

/* a and b the same to every bit but the wall time */
static void same_result(fol_tissue_result a, fol_tissue_result b, int k)
{
    a.seconds = b.seconds = 0;
    cr_assert_eq(memcmp(&a, &b, sizeof a), 0, "stopped at poll %d: the resumed result differs (t_hi %.17g, %.17g; "
                 "newton_its %d, %d)", k, a.t_hi, b.t_hi, a.newton_its, b.newton_its);
}

static void same_field(const fol_tissue_field *a, const fol_tissue_field *b, int k)
{
    const size_t n = 3 * (size_t)a->n1 * a->n2 * a->n3 * sizeof(double);
    cr_assert(a->n1 == b->n1 && a->n2 == b->n2 && a->n3 == b->n3);
    cr_assert(!memcmp(a->X, b->X, n) && !memcmp(a->u, b->u, n) && !memcmp(a->x, b->x, n) && !memcmp(a->mode, b->mode, n),
              "stopped at poll %d: the resumed control net differs", k);
}

/* Stopped after each load step k of the onset search in turn and continued from the
 * snapshot: the bracket, eigenvalues, mode, history, counters and control net of an
 * uninterrupted search to every bit, and the resumed search makes only the steps after
 * k (its history's Newton iterations past the snapshot sum to the rest). */
Test(tissue_stage, an_onset_stopped_at_any_load_step_resumes_to_the_same_bits)
{
    fol_tissue_params p;
    coarse(&p);
    fol_tissue_result ref, r;
    fol_tissue_field fref, f;
    fol_error e;
    cr_assert_eq(fol_tissue_onset_field(&p, &ref, &fref, &e), FOL_OK, "%s", e.msg);
    int k = 1;
    for (;; k++) {
        stopper st = {.stop = k};
        tissue_hooks h = {.poll = stop_poll, .save = stop_save, .ctx = &st};
        int rc = tissue_onset_hooked(&p, &h, &r, &f, &e);
        if (rc == FOL_OK) { /* past the last load step: never stopped */
            same_result(ref, r, k);
            fol_tissue_field_free(&f);
            break;
        }
        cr_assert_eq(rc, FOL_EINTERRUPT, "%s", e.msg);
        cr_assert(strstr(e.msg, "stopped after load step"), "%s", e.msg);
        cr_assert_eq(st.snap.phase, TISSUE_SNAP_ONSET);
        cr_assert_eq(st.snap.res.n_history, st.snap.steps + 1, "the start and one entry per load step");
        stopper go = {.stop = -1};
        h = (tissue_hooks){.poll = stop_poll, .save = stop_save, .ctx = &go, .from = &st.snap};
        cr_assert_eq(tissue_onset_hooked(&p, &h, &r, &f, &e), FOL_OK, "%s", e.msg);
        same_result(ref, r, k);
        same_field(&fref, &f, k);
        cr_assert_eq(go.polls, ref.n_history - st.snap.res.n_history, "the resumed search's steps: the rest only");
        long after = 0;
        for (int i = st.snap.res.n_history; i < r.n_history; i++)
            after += r.history[i].newton_its;
        cr_assert_eq(st.snap.newton_its + after, ref.newton_its);
        fol_tissue_field_free(&f);
        tissue_snapshot_free(&st.snap);
    }
    cr_assert(k > 8, "only %d load steps", k - 1);
    fol_tissue_field_free(&fref);
}

/* A snapshot continues its own point only: another point's (another mu_f/mu_s), another
 * mesh's, the onset's given to the continuation are refused, never used. */
Test(tissue_stage, a_snapshot_of_another_point_or_mesh_is_refused)
{
    fol_tissue_params p, q;
    coarse(&p);
    fol_tissue_result r;
    fol_error e;
    stopper st = {.stop = 3};
    tissue_hooks h = {.poll = stop_poll, .save = stop_save, .ctx = &st};
    cr_assert_eq(tissue_onset_hooked(&p, &h, &r, NULL, &e), FOL_EINTERRUPT, "%s", e.msg);
    h = (tissue_hooks){.from = &st.snap};
    q = p;
    q.mu_ratio = 20;
    cr_assert_eq(tissue_onset_hooked(&q, &h, &r, NULL, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "does not fit") && strstr(e.msg, "another point"), "%s", e.msg);
    q = p;
    q.nx = 24;
    cr_assert_eq(tissue_onset_hooked(&q, &h, &r, NULL, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "not the cell's size"), "%s", e.msg);
    st.snap.phase = TISSUE_SNAP_POST;
    st.snap.next = 2;
    fol_tissue_post_step steps[4];
    cr_assert_eq(tissue_postbuckle_hooked(&p, 0.9, 1.2, 4, 5e-3, &h, &r, NULL, steps, NULL, NULL, &e), FOL_EINPUT);
    cr_assert(strstr(e.msg, "onset bracket"), "%s", e.msg);
    tissue_snapshot_free(&st.snap);
}

/* the frames of a continuation, appended by the callback */
static int keep_frames(void *ctx, const fol_tissue_post_step *st, const fol_tissue_frame *fr, fol_error *err)
{
    return keep(ctx, st, fr, err);
}

/* A post-buckling point (load or amplitude control) stopped in its onset search and
 * after continuation steps 1 and 4, each continued from its snapshot: the onset, the
 * steps table and the frames of an uninterrupted run to every bit; the resumed
 * continuation computes the remaining steps only (its frames). */
static void stopped_continuation_resumes(int control)
{
    fol_tissue_params p;
    coarse(&p);
    p.post_control = control;
    enum { N = 6 };
    fol_tissue_result ref, r;
    fol_tissue_post_step sref[N], s[N];
    frames fr_ref = {0};
    fol_error e;
    stopper count = {.stop = -1};
    tissue_hooks h = {.poll = stop_poll, .save = stop_save, .ctx = &count};
    cr_assert_eq(tissue_postbuckle_hooked(&p, 0.9, 1.2, N, 5e-3, &h, &ref, NULL, sref, keep_frames, &fr_ref, &e), FOL_OK,
                 "%s", e.msg);
    const int onset_polls = count.polls - (N - 1), at[] = {3, onset_polls + 1, onset_polls + 4};
    for (int j = 0; j < 3; j++) {
        stopper st = {.stop = at[j], .table = s};
        frames fr = {0};
        h = (tissue_hooks){.poll = stop_poll, .save = stop_save, .ctx = &st};
        cr_assert_eq(tissue_postbuckle_hooked(&p, 0.9, 1.2, N, 5e-3, &h, &r, NULL, s, keep_frames, &fr, &e),
                     FOL_EINTERRUPT, "%s", e.msg);
        const int k0 = st.snap.phase == TISSUE_SNAP_POST ? st.snap.next : 0;
        cr_assert_eq(k0, j == 0 ? 0 : j == 1 ? 1 : 4);
        cr_assert_eq(fr.n, k0, "frames up to the stop");
        memset(s, 0xff, sizeof s);
        if (k0)
            memcpy(s, st.steps, (size_t)k0 * sizeof *s);
        stopper go = {.stop = -1, .table = s};
        h = (tissue_hooks){.poll = stop_poll, .save = stop_save, .ctx = &go, .from = &st.snap};
        cr_assert_eq(tissue_postbuckle_hooked(&p, 0.9, 1.2, N, 5e-3, &h, &r, NULL, s, keep_frames, &fr, &e), FOL_OK,
                     "%s", e.msg);
        same_result(ref, r, at[j]);
        cr_assert_eq(memcmp(s, sref, sizeof s), 0, "stopped at poll %d: the steps table differs", at[j]);
        cr_assert_eq(fr.n, N);
        cr_assert_eq(memcmp(fr.x, fr_ref.x, (size_t)N * 2 * fr.s1 * fr.s3 * sizeof *fr.x), 0,
                     "stopped at poll %d: a frame differs", at[j]);
        cr_assert_eq(go.polls, count.polls - at[j], "the resumed run's steps: the rest only");
        free(fr.x);
        free(st.steps);
        tissue_snapshot_free(&st.snap);
    }
    free(fr_ref.x);
}

Test(tissue_stage, a_continuation_stopped_between_steps_resumes_to_the_same_bits)
{
    stopped_continuation_resumes(FOL_TISSUE_POST_LOAD);
}

/* under amplitude control the loads are the path's own: the snapshot carries the
 * constraint's state (the last two amplitudes and loads, the secants, the mode) */
Test(tissue_stage, an_amplitude_controlled_continuation_stopped_between_steps_resumes_to_the_same_bits)
{
    stopped_continuation_resumes(FOL_TISSUE_POST_AMPLITUDE);
}

/* ---- the folia command: a signal or a kill between load steps, --resume ----------------------- */

/* every load step is due a checkpoint (checkpoint_minutes: 6e-8 s) */
#define EVERY_STEP "[output]\ncheckpoint_minutes = 1e-9\n"
/* one point of many load steps (a 1e-6 bracket) */
static const char *ONSET_SCENE = "[scene]\nstages = tissue\n" EVERY_STEP "[tissue]\netas = 1\ntol = 1e-6\n" MESH;
static const char *POST_SCENE = "[scene]\nstages = tissue\n" EVERY_STEP "[tissue]\netas = 1\n" MESH POST;
/* each Newton solve says so on stdout: the count of a run's solves */
#define SOLVES "PETSC_OPTIONS=-tissue_snes_converged_reason "

static int count_solves(const char *name)
{
    int n = 0;
    for (const char *s = read_file(name); (s = strstr(s, "Nonlinear tissue_ solve")); s++)
        n++;
    return n;
}

/* `folia run s.ini -o out.h5` in the scratch directory, stdout into stop.out, stderr stop.err */
static pid_t spawn_run(void)
{
    pid_t pid = fork();
    cr_assert(pid >= 0);
    if (pid == 0) {
        if (chdir(dir) != 0 || !freopen("stop.out", "w", stdout) || !freopen("stop.err", "w", stderr))
            _exit(99);
        setenv("PETSC_OPTIONS", "-tissue_snes_converged_reason", 1);
        execl(getenv("FOLIA_EXE"), "folia", "run", "s.ini", "-o", "out.h5", (char *)NULL);
        _exit(98);
    }
    return pid;
}

/* The step of the point in progress of out.h5.ckpt once its phase starts with `phase` and
 * its step is at least `step` (polled while the run goes on; the run must not end first). */
static int wait_in_progress(pid_t pid, const char *phase, int step)
{
    char ck[512];
    snprintf(ck, sizeof ck, "%s/out.h5.ckpt", dir);
    double t0 = now();
    int st;
    while (now() - t0 < 120) {
        fol_h5 h;
        char *ph = NULL;
        double k = -1;
        if (access(ck, F_OK) == 0 && fol_h5_open_read(&h, ck, NULL) == FOL_OK) {
            if (fol_h5_exists(&h, "/checkpoint/tissue/in_progress") &&
                !fol_h5_read_attr_text(&h, "/checkpoint/tissue/in_progress", "phase", &ph, NULL))
                fol_h5_read_attr_f64(&h, "/checkpoint/tissue/in_progress", "step", &k, NULL);
            fol_h5_close(&h);
        }
        int hit = ph && !strncmp(ph, phase, strlen(phase)) && k >= step;
        free(ph);
        if (hit)
            return (int)k;
        cr_assert_neq(waitpid(pid, &st, WNOHANG), pid, "the run ended before its point was in progress: %s",
                      read_file("stop.err"));
        usleep(2000);
    }
    cr_assert_fail("no point in progress after 120 s");
    return -1;
}

/* out.h5 and ref.h5 hold the same data (wall time aside) */
static void same_files(void)
{
    char a[512], b[512];
    snprintf(a, sizeof a, "%s/ref.h5", dir);
    snprintf(b, sizeof b, "%s/out.h5", dir);
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t fa = H5Fopen(a, H5F_ACC_RDONLY, H5P_DEFAULT), fb = H5Fopen(b, H5F_ACC_RDONLY, H5P_DEFAULT);
    cr_assert(fa >= 0 && fb >= 0);
    H5Ovisit2(fa, H5_INDEX_NAME, H5_ITER_INC, same_dataset, &fb, H5O_INFO_BASIC);
    H5Fclose(fa);
    H5Fclose(fb);
}

/* SIGTERM in the middle of an onset search: the run writes the point in progress at the
 * next load step and exits 130; --resume continues it from there: the two runs' Newton
 * solves add up to the uninterrupted run's (nothing is solved twice) and the result is
 * its data to every bit. */
Test(tissue_stage, sigterm_stops_between_load_steps_and_resume_solves_only_the_rest)
{
    write_file("s.ini", ONSET_SCENE);
    cr_assert_eq(sh(SOLVES "%s run s.ini -o ref.h5 --quiet > ref.out 2>&1%s", ""), 0, "%s", read_file("ref.out"));
    const int ref = count_solves("ref.out");
    pid_t pid = spawn_run();
    wait_in_progress(pid, "onset", 2);
    kill(pid, SIGTERM);
    int st;
    waitpid(pid, &st, 0);
    const char *err = read_file("stop.err");
    cr_assert(WIFEXITED(st) && WEXITSTATUS(st) == 130, "status %d: %s", st, err);
    cr_assert(strstr(err, "interrupted in tissue point 1 of 1") && strstr(err, "stopped after load step") &&
              strstr(err, "--resume"), "%s", err);
    const int before = count_solves("stop.out");
    cr_assert(!exists("out.h5"), "an interrupted run left a result");
    cr_assert_eq(sh("%s info out.h5.ckpt > info.log 2>&1%s", ""), 0, "%s", read_file("info.log"));
    cr_assert(strstr(read_file("info.log"), "tissue point 1 in progress (onset search"), "%s", read_file("info.log"));
    cr_assert_eq(sh(SOLVES "%s run s.ini --resume out.h5 > res.out 2> res.err%s", ""), 0, "%s", read_file("res.err"));
    cr_assert(strstr(read_file("res.err"), "tissue 1/1: resumed after load step"), "%s", read_file("res.err"));
    /* no sentinel in what the user reads: a bracket without its upper end says so in words */
    cr_assert(!strstr(read_file("res.err"), " -1") && !strstr(err, " -1"), "%s\n%s", err, read_file("res.err"));
    const int after = count_solves("res.out");
    cr_assert(before >= 3 && after >= 3 && before + after == ref, "solves: %d before the stop, %d after, %d in one run",
              before, after, ref);
    same_files();
}

/* SIGKILL in the middle of a continuation (a checkpoint at every step): --resume continues
 * after the last saved step and writes the uninterrupted run's data to every bit (the
 * steps table, every frame, the onset and its control net). */
static void killed_continuation_resumes(const char *scene)
{
    write_file("s.ini", scene);
    cr_assert_eq(sh(SOLVES "%s run s.ini -o ref.h5 --quiet > ref.out 2>&1%s", ""), 0, "%s", read_file("ref.out"));
    const int ref = count_solves("ref.out");
    pid_t pid = spawn_run();
    const int k = wait_in_progress(pid, "post", 2);
    kill(pid, SIGKILL);
    int st;
    waitpid(pid, &st, 0);
    cr_assert(!exists("out.h5"), "a killed run left a result");
    cr_assert_eq(sh(SOLVES "%s run s.ini --resume out.h5 > res.out 2> res.err%s", ""), 0, "%s", read_file("res.err"));
    int k1 = -1;
    const char *l = strstr(read_file("res.err"), "tissue 1/1: resumed after post-buckling step ");
    cr_assert(l && sscanf(l, "tissue 1/1: resumed after post-buckling step %d of", &k1) == 1 && k1 >= k,
              "%s", read_file("res.err"));
    const int after = count_solves("res.out");
    cr_assert(after > 0 && after < ref, "the resumed run solved %d times, the whole run %d", after, ref);
    same_files();
    cr_assert(!exists("out.h5.ckpt"), "the finished run left its checkpoint");
}

Test(tissue_stage, sigkill_in_a_continuation_resumes_after_its_last_saved_step)
{
    killed_continuation_resumes(POST_SCENE);
}

/* the same in 3-D (the flat cell at eta = 1 on 6/2/6, 4 steps to 1.05 t_c; about 20 s): the
 * frames so far are hexahedral grids, grown to the scene's steps on resume (a
 * plane-strain-sized buffer there corrupted the heap).  Not under AddressSanitizer, where
 * it outlasts the suite's 300 s; the 2-D test above runs there. */
Test(tissue_stage, sigkill_in_a_3d_continuation_resumes_after_its_last_saved_step)
{
#if defined(__SANITIZE_ADDRESS__)
    cr_skip_test("3-D continuations take over 300 s under AddressSanitizer");
#endif
    killed_continuation_resumes("[scene]\nstages = tissue\n" EVERY_STEP "[tissue]\netas = 1\ndim = 3\nnx = 6\nnf = 2\n"
                                "ns = 6\npost_steps = 4\npost_from = 0.9\npost_to = 1.05\npost_amplitude = 5e-3\n");
}

/* A checkpoint whose point in progress is damaged (one flipped byte of its record) is
 * refused, with the reason, and kept; never continued. */
Test(tissue_stage, a_damaged_point_in_progress_is_refused)
{
    write_file("s.ini", ONSET_SCENE);
    pid_t pid = spawn_run();
    wait_in_progress(pid, "onset", 1);
    kill(pid, SIGTERM);
    int st;
    waitpid(pid, &st, 0);
    cr_assert(WIFEXITED(st) && WEXITSTATUS(st) == 130, "status %d: %s", st, read_file("stop.err"));
    char ck[512];
    snprintf(ck, sizeof ck, "%s/out.h5.ckpt", dir);
    hid_t f = H5Fopen(ck, H5F_ACC_RDWR, H5P_DEFAULT);
    hid_t d = H5Dopen2(f, "/checkpoint/tissue/in_progress/record", H5P_DEFAULT);
    cr_assert(f >= 0 && d >= 0);
    hid_t sp = H5Dget_space(d);
    size_t n = (size_t)H5Sget_simple_extent_npoints(sp);
    unsigned char *b = malloc(n);
    cr_assert(H5Dread(d, H5T_NATIVE_UCHAR, H5S_ALL, H5S_ALL, H5P_DEFAULT, b) >= 0);
    b[n / 3] ^= 0x04; /* inside the vectors */
    cr_assert(H5Dwrite(d, H5T_NATIVE_UCHAR, H5S_ALL, H5S_ALL, H5P_DEFAULT, b) >= 0);
    free(b);
    H5Sclose(sp);
    H5Dclose(d);
    H5Fclose(f);
    st = sh("%s run s.ini --resume out.h5 > res.out 2> res.err%s", "");
    const char *err = read_file("res.err");
    cr_assert(st != 0 && strstr(err, "cannot resume") && strstr(err, "in progress fails its checksum"), "%d: %s", st, err);
    cr_assert(exists("out.h5.ckpt") && !exists("out.h5"));
}

/* out.h5 against ref.h5 of two-rank runs: two uninterrupted two-rank runs differ at
 * round-off themselves (MUMPS's parallel factorisation; measured: eig_hi -7.5418e-08 and
 * -7.54157e-08, u by < 1e-9), so the integer decisions (bracket, mode, kh, history) to
 * every bit, the eigenvalues and the state within the solver tolerance; the mode's phase
 * within its cos/sin pair is arbitrary at round-off, not compared. */
static void same_onsets(void)
{
    char a[512], b[512];
    snprintf(a, sizeof a, "%s/ref.h5", dir);
    snprintf(b, sizeof b, "%s/out.h5", dir);
    fol_h5 ha, hb;
    cr_assert_eq(fol_h5_open_read(&ha, a, NULL), FOL_OK);
    cr_assert_eq(fol_h5_open_read(&hb, b, NULL), FOL_OK);
    static const char *const bits[] = {"/tissue/t_lo", "/tissue/t_hi", "/tissue/eps_xx", "/tissue/kh", "/tissue/mode",
                                       "/tissue/n_neg", "/tissue/steps", "/tissue/newton_its",
                                       "/tissue/point_0/history/t", "/tissue/point_0/history/n_neg",
                                       "/tissue/point_0/history/newton_its"};
    for (size_t i = 0; i < sizeof bits / sizeof *bits; i++) {
        size_t n, m;
        void *x = read_all(&ha, bits[i], 'd', &n), *y = read_all(&hb, bits[i], 'd', &m);
        cr_assert(n == m && !memcmp(x, y, n * sizeof(double)), "%s differs after the resume", bits[i]);
        free(x);
        free(y);
    }
    static const char *const near[] = {"/tissue/eig_lo", "/tissue/eig_hi", "/tissue/point_0/mesh/u"};
    const double tol[] = {1e-3, 1e-3, 1e-6}; /* eigenvalues of 1e-8 next to the onset, relative to themselves */
    for (int i = 0; i < 3; i++) {
        size_t n, m;
        double *x = read_all(&ha, near[i], 'd', &n), *y = read_all(&hb, near[i], 'd', &m), big = 0, diff = 0;
        cr_assert_eq(n, m);
        for (size_t k = 0; k < n; k++)
            big = fmax(big, fabs(x[k])), diff = fmax(diff, fabs(x[k] - y[k]));
        cr_assert_leq(diff, tol[i] * big, "%s: %.3g apart (largest %.3g)", near[i], diff, big);
        free(x);
        free(y);
    }
    fol_h5_close(&ha);
    fol_h5_close(&hb);
}

/* On two MPI ranks, SIGTERM to one rank only: every rank stops at the same load step (the
 * ranks agree on the poll), rank 0 writes the point in progress (gathered, in natural
 * order) and the job exits 130; resumed on two ranks (the vectors scattered back) the
 * solves add up to an uninterrupted two-rank run's, and its onset is that run's
 * (same_onsets). */
Test(tissue_stage, two_ranks_stopped_by_a_signal_to_one_resume_to_the_same_onset)
{
    write_file("s.ini", ONSET_SCENE);
    cr_assert_eq(sh("mpirun --oversubscribe -np 2 -x PETSC_OPTIONS=-tissue_snes_converged_reason %s run s.ini -o ref.h5 "
                    "> ref.out 2>&1%s", ""), 0, "%s", read_file("ref.out"));
    const int ref = count_solves("ref.out");
    pid_t pid = fork();
    cr_assert(pid >= 0);
    if (pid == 0) {
        if (chdir(dir) != 0 || !freopen("stop.out", "w", stdout) || !freopen("stop.err", "w", stderr))
            _exit(99);
        execlp("mpirun", "mpirun", "--oversubscribe", "-np", "2", "-x", "PETSC_OPTIONS=-tissue_snes_converged_reason",
               getenv("FOLIA_EXE"), "run", "s.ini", "-o", "out.h5", (char *)NULL);
        _exit(98);
    }
    wait_in_progress(pid, "onset", 2);
    char cmd[64], kids[256] = "";
    snprintf(cmd, sizeof cmd, "pgrep -P %d", (int)pid);
    FILE *pp = popen(cmd, "r");
    size_t k = fread(kids, 1, sizeof kids - 1, pp);
    kids[k] = '\0';
    pclose(pp);
    int a = 0, b = 0;
    cr_assert_eq(sscanf(kids, "%d %d", &a, &b), 2, "the ranks' processes: %s", kids);
    kill(b, SIGTERM); /* one rank */
    int st;
    waitpid(pid, &st, 0);
    cr_assert(WIFEXITED(st) && WEXITSTATUS(st) != 0, "status %d", st);
    cr_assert(strstr(read_file("stop.err"), "stopped after load step"), "%s", read_file("stop.err"));
    const int before = count_solves("stop.out");
    cr_assert_eq(sh("mpirun --oversubscribe -np 2 -x PETSC_OPTIONS=-tissue_snes_converged_reason %s run s.ini --resume "
                    "out.h5 > res.out 2> res.err%s", ""), 0, "%s", read_file("res.err"));
    const int after = count_solves("res.out");
    cr_assert(before >= 3 && after >= 1 && before + after == ref, "solves: %d before, %d after, %d in one run", before,
              after, ref);
    same_onsets();
}
