"""Layout checks of folia_plot's figures on a result file (run by tests/test_plot.c):

  plot_layout_check.py RESULT.h5 SCRIPT_DIR

Fig 3's in-sync label lies above Delta CN = 1, clear of any curve; Fig 5's panels show
their three axis labels, clear of each other;
Fig 5's panels share one scale; Fig 6's panels are in kappa order, their labels do not
overlap, and the band is labelled mean +- std; Fig 8's analytical line is drawn above the
markers and its legend lies clear of the axes (so of the diagonal) and inside the figure; the relaxation panel's
residual axis is logarithmic, spans at least two decades and holds both tolerances (relax.tol
and the growth substep's relax.growth_tol), the substeps drawn apart; every kappa printed
to three significant digits at most.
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


def check_fig5_labels(fig):
    """Every panel shows its three axis labels: inside the figure, not under a neighbouring
    panel (a 3-D panel's X3 label sits on its right edge)."""
    r = fig.canvas.get_renderer()
    panels = [ax for ax in fig.axes if ax.name == "3d"]
    fb = fig.bbox
    for k, ax in enumerate(panels):
        for axis, name in ((ax.xaxis, "X1"), (ax.yaxis, "X2"), (ax.zaxis, "X3")):
            lab = axis.label
            if not lab.get_text() or not lab.get_visible():
                fail("fig5: panel %d has no %s label" % (k, name))
            b = lab.get_window_extent(r)  # (3-D tick labels report no usable extents)
            if b.x0 < fb.x0 - 1 or b.x1 > fb.x1 + 1 or b.y0 < fb.y0 - 1 or b.y1 > fb.y1 + 1:
                fail("fig5: panel %d's %s label leaves the figure" % (k, name))
            for j, other in enumerate(panels):
                if j != k and overlap(b, other.get_window_extent(r)):
                    fail("fig5: panel %d's %s label lies under panel %d" % (k, name, j))


def check_fig3(fig):
    """The "in sync" label lies above Delta CN = 1, which no curve exceeds."""
    r = fig.canvas.get_renderer()
    for k, ax in enumerate(a for a in fig.axes if a.lines):
        labels = [t for t in ax.texts if "sync" in t.get_text()]
        if not labels:
            fail("fig3: panel %d has no in-sync label" % k)
        y1 = ax.transData.transform((0, 1.0))[1]
        b = labels[0].get_window_extent(r)
        if b.y0 < y1 - 0.5 or b.y1 > ax.get_window_extent(r).y1 + 0.5:
            fail("fig3: panel %d's in-sync label (%g .. %g) is not between Delta CN = 1 (%g) and the top"
                 % (k, b.y0, b.y1, y1))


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
    if shown != [float("%.3g" % k) for k in sorted(kappas)]:  # labels to three digits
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
    lb, fb = leg.get_window_extent(r), fig.bbox
    if lb.x0 < fb.x0 - 1 or lb.x1 > fb.x1 + 1 or lb.y0 < fb.y0 - 1:
        fail("fig8: the legend (%g .. %g) is cut off by the figure's edge (0 .. %g)" % (lb.x0, lb.x1, fb.x1))


def check_kappa_labels(figs):
    """Every kappa a figure prints has at most three significant digits (0.309, not 0.308642)."""
    import re
    for stem, fig in figs.items():
        texts = [t.get_text() for ax in fig.axes for t in ax.texts + [ax.title]]
        texts += [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
        for t in texts:
            for v in re.findall(r"kappa\$ ?= ?([0-9.e+-]+)", t):
                digits = v.split("e")[0].replace(".", "").replace("-", "").lstrip("0")
                if len(digits) > 3:
                    fail("%s: kappa printed as %s (%r)" % (stem, v, t))


def check_relaxation(fig, tol, growth_tol):
    a2 = fig.axes[1]
    lo, hi = a2.get_ylim()
    if a2.get_yscale() != "log" or hi / lo < 100 or not lo <= tol <= hi:
        fail("relaxation: residual axis %s %g .. %g (tol %g)" % (a2.get_yscale(), lo, hi, tol))
    # both tolerances drawn (the growth substep's is looser), each substep apart
    levels = sorted({float(line.get_ydata()[0]) for line in a2.lines if len(set(line.get_ydata())) == 1})
    want = sorted({tol, growth_tol} if growth_tol > tol else {tol})
    if not all(any(np.isclose(w, v) for v in levels) for w in want) or not lo <= max(want) <= hi:
        fail("relaxation: tolerance lines at %s, expected %s within %g .. %g" % (levels, want, lo, hi))
    labels = a2.get_legend_handles_labels()[1]
    if growth_tol > tol and not ("growth substep" in labels and "division substep" in labels):
        fail("relaxation: the substeps are not told apart: %s" % labels)


def main():
    f = h5py.File(sys.argv[1], "r")
    folia_plot.setup_style()
    w = Capture()
    for fn in (folia_plot.fig3, folia_plot.fig5, folia_plot.fig6, folia_plot.fig8, folia_plot.relaxation):
        fn(f, w)
    check_kappa_labels(w.figs)
    for stem in ("fig3_synchrony", "fig5_clones", "fig6_growth_tensor", "fig8_onset", "relaxation"):
        if stem not in w.figs:
            fail("%s not drawn" % stem)
    check_fig3(w.figs["fig3_synchrony"])
    check_fig5(w.figs["fig5_clones"])
    check_fig5_labels(w.figs["fig5_clones"])
    kappas = [float(g.attrs["kappa"]) for _, g in folia_plot.kappa_groups(f, "fit")]
    check_fig6(w.figs["fig6_growth_tensor"], kappas)
    check_fig8(w.figs["fig8_onset"])
    check_relaxation(w.figs["relaxation"], float(folia_plot.scene_value(f, "relax.tol")),
                     float(folia_plot.scene_value(f, "relax.growth_tol", 0.0) or 0.0))
    print("plot_layout_check: ok")


main()
