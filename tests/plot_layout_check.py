"""Layout checks of folia_plot's figures on a result file (run by tests/test_plot.c):

  plot_layout_check.py RESULT.h5 SCRIPT_DIR

Fig 5's panels share one scale; Fig 6's panels are in kappa order, their labels do not
overlap, and the band is labelled mean +- std; Fig 8's analytical line is drawn above the
markers and its legend lies clear of the axes (so of the diagonal); the relaxation panel's
residual axis is logarithmic, spans at least two decades and holds the tolerance.
Exit status 0 when every check passes, 1 with the first failure otherwise."""
import sys

import h5py
import numpy as np

sys.path.insert(0, sys.argv[2])
import folia_plot  # noqa: E402


class Capture(folia_plot.Writer):
    def __init__(self):
        super().__init__("/nonexistent", [], 100)
        self.figs = {}

    def save(self, fig, stem):
        fig.canvas.draw()  # the layout engine places everything: bounding boxes are final
        self.figs[stem] = fig


def fail(msg):
    print("plot_layout_check: " + msg)
    sys.exit(1)


def overlap(a, b):
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def check_fig5(fig):
    spans = [tuple(np.ptp(lim) for lim in (ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d())) for ax in fig.axes
             if ax.name == "3d"]
    if len(spans) < 2:
        fail("fig5: %d panels" % len(spans))
    if not np.allclose(spans, spans[0], rtol=1e-9):
        fail("fig5: the panels' scales differ: %s" % spans)


def check_fig6(fig, kappas):
    axes = [ax for ax in fig.axes if ax.get_visible() and ax.lines]
    labels = [t for ax in axes for t in ax.texts if "kappa" in t.get_text()]
    if len(labels) != len(kappas):
        fail("fig6: %d panel labels for %d kappa values" % (len(labels), len(kappas)))
    shown = [float(t.get_text().split("=")[1].split()[0]) for t in labels]
    if shown != sorted(kappas):
        fail("fig6: panels not in kappa order: %s" % shown)
    r = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(r) for t in labels] + [ax.title.get_window_extent(r) for ax in axes if ax.get_title()]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            if overlap(boxes[i], boxes[j]):
                fail("fig6: panel labels overlap (%d, %d)" % (i, j))
    legend = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    if not any("mean" in t and "pm" in t and "std" in t for t in legend):
        fail("fig6: the band is not labelled mean +- std: %s" % legend)


def check_fig8(fig):
    ax = fig.axes[0]
    curve = [l for l in ax.lines if l.get_label() == "onset (l.s.a.)"]
    markers = [l for l in ax.lines if l.get_linestyle() in ("None", "") and l.get_marker() not in (None, "None", "")]
    if not curve or not markers:
        fail("fig8: no curve (%d) or markers (%d)" % (len(curve), len(markers)))
    if curve[0].get_zorder() <= max(m.get_zorder() for m in markers):
        fail("fig8: the analytical line is drawn below the markers")
    leg = ax.get_legend() or (fig.legends[0] if fig.legends else None)
    r = fig.canvas.get_renderer()
    if leg is None or overlap(leg.get_window_extent(r), ax.get_window_extent(r)):
        fail("fig8: the legend lies on the axes (on the diagonal)")


def check_relaxation(fig, tol):
    a2 = fig.axes[1]
    lo, hi = a2.get_ylim()
    if a2.get_yscale() != "log" or hi / lo < 100 or not lo <= tol <= hi:
        fail("relaxation: residual axis %s %g .. %g (tol %g)" % (a2.get_yscale(), lo, hi, tol))


def main():
    f = h5py.File(sys.argv[1], "r")
    folia_plot.setup_style()
    w = Capture()
    for fn in (folia_plot.fig5, folia_plot.fig6, folia_plot.fig8, folia_plot.relaxation):
        fn(f, w)
    for stem in ("fig5_clones", "fig6_growth_tensor", "fig8_onset", "relaxation"):
        if stem not in w.figs:
            fail("%s not drawn" % stem)
    check_fig5(w.figs["fig5_clones"])
    kappas = [float(g.attrs["kappa"]) for _, g in folia_plot.kappa_groups(f, "fit")]
    check_fig6(w.figs["fig6_growth_tensor"], kappas)
    check_fig8(w.figs["fig8_onset"])
    check_relaxation(w.figs["relaxation"], float(folia_plot.scene_value(f, "relax.tol")))
    print("plot_layout_check: ok")


main()
