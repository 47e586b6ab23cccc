/* folia plot: every figure type renders from small runs (PNG decodes, has the expected size,
 * is not blank), bad input is refused with exit 2, a missing Python module is named with
 * its Debian package, and the XDMF sidecar reads back through meshio equal to the HDF5
 * frames. */
#include <criterion/criterion.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "scratch.h"

static char out[1 << 17];
static char listing[1 << 16]; /* what `folia plot` printed */

/* a shell command in dir, its output into out (scratch.h) */
#define sh(...) scratch_sh(out, sizeof out, __VA_ARGS__)


/* Width and height from a PNG's signature and IHDR chunk; 0 if it is not a PNG. */
static int png_size(const char *name, uint32_t *w, uint32_t *h)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "rb");
    if (!f)
        return 0;
    unsigned char b[24];
    size_t n = fread(b, 1, sizeof b, f);
    fclose(f);
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (n < 24 || memcmp(b, sig, 8) || memcmp(b + 12, "IHDR", 4))
        return 0;
    *w = (uint32_t)b[16] << 24 | (uint32_t)b[17] << 16 | (uint32_t)b[18] << 8 | b[19];
    *h = (uint32_t)b[20] << 24 | (uint32_t)b[21] << 16 | (uint32_t)b[22] << 8 | b[23];
    return 1;
}

/* Decode with matplotlib (an independent PNG decoder) and count the colours in the plot
 * area (the central 80% x 80%) and the fraction of pixels that are not white. */
static const char *png_probe =
    "import sys\n"
    "import numpy as np\n"
    "import matplotlib.image as mi\n"
    "for p in sys.argv[1:]:\n"
    "    a = mi.imread(p)\n"
    "    h, w = a.shape[:2]\n"
    "    c = (np.asarray(a[h // 10: h - h // 10, w // 10: w - w // 10, :3]) * 255).round().astype(np.uint32)\n"
    "    key = (c[..., 0] << 16) | (c[..., 1] << 8) | c[..., 2]\n"
    "    ncol = len(np.unique(key))\n"
    "    nonwhite = float((key != 0xFFFFFF).mean())\n"
    "    print('%s %d %d %d %.4f' % (p, w, h, ncol, nonwhite))\n";

typedef struct {
    const char *stem;
    int h; /* expected height in px at 200 dpi (width is always 700) */
} expect;

/* Check each figure: listed in the plot output, PNG with the expected size (decoded the
 * same by matplotlib), and more than one colour in the plot area. */
static void check_figures(const char *sub, const expect *e, int n)
{
    snprintf(listing, sizeof listing, "%s", out);
    char files[4096] = "";
    for (int i = 0; i < n; i++) {
        char name[256], listed[300];
        snprintf(name, sizeof name, "%s/%s.png", sub, e[i].stem);
        snprintf(listed, sizeof listed, "%s\n", name);
        cr_expect(strstr(listing, listed), "`folia plot` did not list %s:\n%s", name, listing);
        uint32_t w = 0, h = 0;
        cr_assert(png_size(name, &w, &h), "%s is missing or not a PNG", name);
        cr_expect_eq(w, 700u, "%s: width %u, expected 700 (3.5 in at 200 dpi)", name, w);
        cr_expect(labs((long)h - e[i].h) <= 1, "%s: height %u, expected %d", name, h, e[i].h);
        size_t l = strlen(files);
        snprintf(files + l, sizeof files - l, " %s", name);
    }
    char probe[1024];
    snprintf(probe, sizeof probe, "%s/png_probe.py", dir);
    write_file("png_probe.py", png_probe);
    cr_assert_eq(sh("/usr/bin/python3 png_probe.py%s", files), 0, "%s", out);
    char *s = out;
    for (int i = 0; i < n; i++) {
        char name[256];
        unsigned w, h;
        int ncol;
        double nonwhite;
        int got = sscanf(s, "%255s %u %u %d %lf", name, &w, &h, &ncol, &nonwhite);
        cr_assert_eq(got, 5, "cannot parse the probe output: %s", s);
        cr_expect(strstr(name, e[i].stem), "probe order: %s vs %s", name, e[i].stem);
        cr_expect_eq(w, 700u, "%s: matplotlib decodes width %u", name, w);
        cr_expect(labs((long)h - e[i].h) <= 1, "%s: matplotlib decodes height %u", name, h);
        cr_expect_gt(ncol, 1, "%s: blank plot area (one colour)", name);
        cr_expect_gt(ncol, 8, "%s: only %d colours in the plot area", name, ncol);
        cr_expect_gt(nonwhite, 0.01, "%s: plot area %.4f non-white: nearly blank", name, nonwhite);
        s = strchr(s, '\n');
        cr_assert_not_null(s);
        s++;
    }
}

static void setup(void)
{
    scratch_make("test_plot");
}

static void teardown(void)
{
    scratch_remove();
}

TestSuite(plot, .init = setup, .fini = teardown, .timeout = 300);

/* One small scene with every stage: all seven figure types from one file. */
static const char *all_scene =
    "[scene]\nname = plot-test\nstages = cells, fit, stability, planes\nseed = 3\n"
    "[cells]\ninitial = block\nblock_n = 2\nkappa = 0, 4\nclones = 2\nstop_factor = 2\n"
    "[planes]\nsamples = 4000\nbins = 45\n"
    "[stability]\nmu_ratio = 10\npath = curve\npoints = 11\n"
    "[output]\nfinal_frame = true\n";

Test(plot, every_figure_type)
{
    write_file("all.ini", all_scene);
    cr_assert_eq(sh("%s run all.ini -o all.h5 --quiet", exe()), 0, "%s", out);
    cr_assert_eq(sh("%s plot all.h5 -o figs --formats png", exe()), 0, "%s", out);
    /* heights: see FIGURE SIZES in python/folia_plot.py (inches x 200 dpi) */
    const expect e[] = {
        {"fig3_synchrony", 700},        /* 2 kappa panels: 0.5 + 2 x 1.5 in */
        {"fig4_division_planes", 1160}, /* 2 kappa: 2 x 2.9 in */
        {"fig5_clones", 450},           /* 2 panels in one row: 1.9 + 0.35 in */
        {"fig6_growth_tensor", 380},    /* 2 panels in one row: 0.45 + 1.45 in */
        {"fig7_anisotropy", 560},
        {"fig8_onset", 660},
        {"relaxation", 640},
    };
    check_figures("figs", e, (int)(sizeof e / sizeof e[0]));
}

/* The default pipeline (fit path of the stability stage), one kappa: one-panel figures. */
Test(plot, default_pipeline_one_kappa)
{
    char cmd[2048];
    snprintf(cmd, sizeof cmd,
             "%s run %s/data/scenes/default.ini -o d.h5 --quiet --set cells.clones=2 --set cells.block_n=2 "
             "--set output.final_frame=true",
             exe(), src());
    cr_assert_eq(sh("%s", cmd), 0, "%s", out);
    cr_assert_eq(sh("%s plot d.h5 -o fd --formats png", exe()), 0, "%s", out);
    cr_expect(!strstr(out, "fd/fig4"), "a figure of a stage d.h5 lacks:\n%s", out);
    const expect d[] = {
        {"fig3_synchrony", 400},     /* one panel */
        {"fig5_clones", 678},        /* one panel: 1.6 x 1.9 + 0.35 in */
        {"fig6_growth_tensor", 496}, /* one panel: 0.45 + 1.4 x 1.45 in */
        {"fig7_anisotropy", 560},
        {"fig8_onset", 660},
        {"relaxation", 640},
    };
    check_figures("fd", d, (int)(sizeof d / sizeof d[0]));
    /* the drawn data: Fig 7's strain ratio is eps_yy/eps_xx (the options' convention, named
     * on its axis), the values the file holds; Fig 8's label says the same */
    write_file("fig7.py",
               "import sys, h5py, numpy as np, matplotlib\n"
               "matplotlib.use('Agg')\n"
               "sys.path.insert(0, sys.argv[1] + '/python')\n"
               "import folia_plot as fp\n"
               "figs = {}\n"
               "class W:\n"
               "    def save(self, fig, stem): figs[stem] = fig\n"
               "f = h5py.File('d.h5', 'r')\n"
               "fp.fig7(f, W()); fp.fig8(f, W())\n"
               "ax2 = [a for a in figs['fig7_anisotropy'].axes if 'strain ratio' in a.get_ylabel()][0]\n"
               "assert 'epsilon_{yy}/\\\\epsilon_{xx}' in ax2.get_ylabel(), ax2.get_ylabel()\n"
               "drawn = ax2.lines[-1].get_ydata()\n"
               "g = f['fit/kappa_0']\n"
               "eps = 1 - 1 / g['final_F_mean'][()][[0, 4]]\n"
               "assert np.allclose(drawn, [eps[1] / eps[0]]), (drawn, eps)\n"
               "texts = [t.get_text() for t in figs['fig8_onset'].axes[0].texts]\n"
               "assert any('epsilon_{yy}/\\\\epsilon_{xx}' in t for t in texts), texts\n"
               /* the modes in words on the legend: the wave's direction and the folds' */
               "legend = [t.get_text() for t in figs['fig8_onset'].axes[0].get_legend().get_texts()]\n"
               "assert any('wave $X_1$' in t and 'folds $X_2$' in t for t in legend), legend\n");
    cr_assert_eq(sh("/usr/bin/python3 fig7.py %s", src()), 0, "%s", out);
}

Test(plot, bad_input)
{
    cr_assert_eq(sh("%s plot missing.h5", exe()), 2, "%s", out);
    cr_expect(strstr(out, "missing.h5") && strstr(out, "cannot read"), "%s", out);
    write_file("text.h5", "not hdf5\n");
    cr_assert_eq(sh("%s plot text.h5", exe()), 2, "%s", out);
    cr_expect(strstr(out, "not an HDF5 file"), "%s", out);
    cr_assert_eq(sh("/usr/bin/python3 -c \"import h5py; h5py.File('other.h5', 'w').attrs['x'] = 1\""), 0, "%s", out);
    cr_assert_eq(sh("%s plot other.h5", exe()), 2, "%s", out);
    cr_expect(strstr(out, "not a folia result"), "%s", out);
    cr_assert_eq(sh("/usr/bin/python3 -c \"import h5py; f = h5py.File('ck.h5', 'w'); "
                    "f.attrs['folia_version'] = b'0'; f.attrs['kind'] = b'checkpoint'\""),
                 0, "%s", out);
    cr_assert_eq(sh("%s plot ck.h5", exe()), 2, "%s", out);
    cr_expect(strstr(out, "checkpoint, not a result"), "%s", out);
    /* the same with variable-length strings (h5py's default): refused by the script */
    cr_assert_eq(sh("/usr/bin/python3 -c \"import h5py; f = h5py.File('ck2.h5', 'w'); "
                    "f.attrs['folia_version'] = '0'; f.attrs['kind'] = 'checkpoint'\""),
                 0, "%s", out);
    cr_assert_eq(sh("%s plot ck2.h5", exe()), 2, "%s", out);
    cr_expect(strstr(out, "checkpoint, not a result"), "%s", out);
    cr_assert_eq(sh("%s plot", exe()), 2, "%s", out);
    cr_expect(strstr(out, "folia plot: no result file given"), "%s", out);
    cr_assert_eq(sh("%s plot a.h5 b.h5", exe()), 2, "%s", out);
    cr_assert_eq(sh("%s plot other.h5 --dpi 0", exe()), 2, "%s", out);
    cr_expect(strstr(out, "--dpi"), "%s", out);
    cr_assert_eq(sh("%s plot --help", exe()), 0, "%s", out);
    cr_expect(strstr(out, "fig8_onset") && strstr(out, "FOLIA_PYTHON"), "%s", out);

    write_file("st.ini", "[scene]\nstages = stability\n[stability]\npath = ratio\neps_ratio = 2\n");
    cr_assert_eq(sh("%s run st.ini -o st.h5 --quiet", exe()), 0, "%s", out);
    cr_assert_eq(sh("%s plot st.h5 -o f --formats png,gif", exe()), 2, "%s", out);
    cr_expect(strstr(out, "'gif'"), "%s", out);
    /* a one-point onset (path ratio) still gives Fig 8; PNG and SVG by default, into
     * OUT-figures next to the file */
    cr_assert_eq(sh("%s plot st.h5 && test -s st-figures/fig8_onset.svg && test -s st-figures/fig8_onset.png", exe()),
                 0, "%s", out);
    cr_expect(strstr(out, "st-figures/fig8_onset.svg"), "%s", out);
}

Test(plot, missing_python_module_is_named)
{
    /* an "interpreter" whose imports of h5py and matplotlib fail (exit status = bit mask) */
    write_file("fakepy", "#!/bin/sh\nexit 5\n");
    cr_assert_eq(sh("chmod +x fakepy"), 0);
    write_file("st.ini", "[scene]\nstages = stability\n[stability]\npath = ratio\neps_ratio = 2\n");
    cr_assert_eq(sh("%s run st.ini -o st.h5 --quiet", exe()), 0, "%s", out);
    cr_assert_eq(sh("FOLIA_PYTHON=%s/fakepy %s plot st.h5", dir, exe()), 1, "%s", out);
    cr_expect(strstr(out, "cannot import h5py, matplotlib") && strstr(out, "python3-h5py") &&
                  strstr(out, "python3-matplotlib") && !strstr(out, "python3-numpy"),
              "%s", out);
    cr_assert_eq(sh("FOLIA_PYTHON=%s/nonexistent %s plot st.h5", dir, exe()), 1, "%s", out);
    cr_expect(strstr(out, "FOLIA_PYTHON"), "%s", out);
    cr_assert_eq(sh("FOLIA_PLOT_SCRIPT=%s/none.py %s plot st.h5", dir, exe()), 1, "%s", out);
    cr_expect(strstr(out, "FOLIA_PLOT_SCRIPT") && strstr(out, "none.py"), "%s", out);
}

/* The XDMF sidecar, read by meshio's XDMF time-series reader, gives back every frame's
 * positions and attributes exactly as the HDF5 frames hold them. */
Test(plot, xdmf_sidecar_reads_back_with_meshio)
{
    char cmd[2048];
    snprintf(cmd, sizeof cmd,
             "%s run %s/data/scenes/fig5-clones.ini -o c.h5 --quiet --set cells.kappa=0,16 "
             "--set cells.stop_cells=16 --set output.frame_every=10",
             exe(), src());
    cr_assert_eq(sh("%s", cmd), 0, "%s", out);
    cr_assert_eq(sh("test -s c.xmf"), 0, "no XDMF sidecar c.xmf");
    cr_assert_eq(sh("/usr/bin/python3 %s/tests/plot_xdmf_check.py c.xmf c.h5 --strict", src()), 0, "%s", out);
    int frames = -1, h5frames = -2, coll = 0;
    const char *l = strstr(out, "frames ");
    cr_assert_not_null(l, "%s", out);
    cr_assert_eq(sscanf(l, "frames %d hdf5_frames %d collections %d", &frames, &h5frames, &coll), 3, "%s", out);
    cr_expect_gt(frames, 4, "%s", out);
    cr_expect_eq(frames, h5frames, "meshio saw %d frames, the HDF5 file holds %d", frames, h5frames);
    cr_expect_eq(coll, 2, "one temporal collection per (kappa, clone): %s", out);
    if (strstr(out, "patched:"))
        /* not cr_log_warn: a Criterion warning fails the run */
        fprintf(stderr, "note: the XDMF sidecar needed patching for meshio (see doc/paraview.md):\n%s", out);
}

/* Figures a reader can compare (tests/plot_layout_check.py): Fig 5's panels on one scale,
 * Fig 6's in kappa order (the scene lists them unsorted) with labels clear of each other
 * and the band labelled, Fig 8's line above its markers and the legend off the axes, the
 * residual axis logarithmic over two decades or more around both tolerances (growth and
 * division substeps apart), kappa labels rounded (0.308642 prints as 0.309). */
Test(plot, figures_compare)
{
    write_file("lay.ini", "[scene]\nstages = cells, fit, stability\n[cells]\ninitial = block\nblock_n = 2\n"
                          "kappa = 16, 0, 4, 1, 2, 8, 6, 3, 0.308642\nclones = 2\nstop_factor = 2\n"
                          "[stability]\npath = curve\npoints = 61\n[output]\nfinal_frame = true\n");
    cr_assert_eq(sh("%s run lay.ini -o lay.h5 --quiet", exe()), 0, "%s", out);
    cr_assert_eq(sh("/usr/bin/python3 %s/tests/plot_layout_check.py lay.h5 %s/python", src(), src()), 0, "%s", out);
}
