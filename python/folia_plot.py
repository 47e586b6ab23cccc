#!/usr/bin/python3
"""folia plot: the paper's figures from a folia result file.

usage: folia_plot.py OUT.h5 OUTDIR [--formats png,svg] [--dpi 200]

Reads only the HDF5 layout of doc/results.md and writes, for the stages the file holds:

  fig3_synchrony      Delta CN (eqn 4) and its moving maximum per step     (/cells series)
  fig4_division_planes angular density of division planes per cut and the
                      horizontal / oblique / vertical fractions             (/planes)
  fig5_clones         the final clone, cells as spheres of their radii,
                      coloured by clone label, one panel per kappa          (/cells frames)
  fig6_growth_tensor  mean F_xx, F_yy, F_zz against mean det F, +-1 std band (/fit)
  fig7_anisotropy     final F_ii (mean +- std) and eps_yy/eps_xx against
                      1/sqrt(kappa); kappa = 0 sits at the right edge ("inf") (/fit)
  fig8_onset          onset of wrinkling in (eps_xx, eps_yy), mode marked   (/stability)
                      with the tissue stage's numerical points, a marker
                      per Fig 8 case (or loading)                            (/tissue)
  fig9d_postbuckling  wrinkle amplitude against t/t_c per point (its kappa with
                      growth = fit) and the deformed top of each point's last
                      step                                       (/tissue/point_<i>/post)
  relaxation          relaxation iterations and residual per step           (/cells series)

Figures are 3.5 in wide (one paper column); at the default 200 dpi a PNG is 700 px
wide.  Heights depend on the number of panels (see FIGURE SIZES below).  Prints one
line per file written.  Exit status: 0 ok, 2 bad input (not a folia result), 1 failure.
"""
import argparse
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

# ---- FIGURE SIZES (inches; width is always one column) -------------------------------
WIDTH = 3.5
FIG3_PANEL_H, FIG3_EXTRA_H, FIG3_MAX_PANELS = 1.5, 0.5, 4
FIG4_ROW_H = 2.9            # per kappa: polar row + bar row
FIG5_PANEL_H = 1.9          # per row of 2 panels (+ FIG5_LEGEND_H)
FIG5_LEGEND_H = 0.35
FIG5_MAX_SPHERES = 3000     # above this, cells are drawn as markers instead of spheres
FIG6_PANEL_H, FIG6_EXTRA_H = 1.45, 0.45
FIG7_H = 2.8
FIG8_H = 3.3
FIG9D_H = 4.0
RELAX_H = 3.2

COMP = [(0, "$F_{xx}$", "C0"), (4, "$F_{yy}$", "C1"), (8, "$F_{zz}$", "C2")]
# mode code -> (label, marker, colour); the labels say what the mode means for the tissue,
# as fol_mode_meaning does: the wave vector's direction and the folds', against X1 (the
# dominant expansion direction)
MODE_STYLE = {
    0: ("uniaxial-x1: wave $X_1$, folds $X_2$", "o", "C0"),
    1: ("uniaxial-x2: wave $X_2$, folds $X_1$", "s", "C1"),
    2: ("checkerboard: no fold direction", "*", "C3"),
    3: ("oblique: folds at an angle to $X_1$", "D", "C4"),
}


class BadInput(Exception):
    pass


def setup_style():
    plt.rcParams.update({
        "font.size": 7, "axes.labelsize": 7, "axes.titlesize": 7, "legend.fontsize": 6,
        "xtick.labelsize": 6, "ytick.labelsize": 6, "lines.linewidth": 1.0,
        "axes.linewidth": 0.6, "xtick.major.width": 0.6, "ytick.major.width": 0.6,
        "legend.frameon": False, "savefig.facecolor": "white", "figure.facecolor": "white",
        "svg.fonttype": "none",
    })


def text_attr(obj, name, default=""):
    v = obj.attrs.get(name, default)
    if isinstance(v, bytes):
        v = v.decode("utf-8", "replace")
    if isinstance(v, np.ndarray) and v.shape == ():
        v = v[()]
    return v


def kappa_groups(f, stage):
    """[(index, group)] of /<stage>/kappa_<i>, sorted by i."""
    if stage not in f:
        return []
    out = []
    for name, g in f[stage].items():
        if name.startswith("kappa_") and isinstance(g, h5py.Group):
            try:
                out.append((int(name[6:]), g))
            except ValueError:
                pass
    return sorted(out, key=lambda t: t[0])


def kappa_value(k):
    """kappa to three significant digits: 1/sqrt(kappa) grids give 0.308642 and the like."""
    return "%.3g" % k


def kappa_label(k):
    return r"$\kappa$ = " + kappa_value(k)


def scene_value(f, key, default=None):
    if "scene" in f and key in f["scene"].attrs:
        v = text_attr(f["scene"], key)
        try:
            return float(v)
        except (TypeError, ValueError):
            return default
    return default


class Writer:
    def __init__(self, outdir, formats, dpi):
        self.outdir, self.formats, self.dpi = outdir, formats, dpi
        self.written = []

    def save(self, fig, stem):
        for ext in self.formats:
            path = os.path.join(self.outdir, stem + "." + ext)
            fig.savefig(path, dpi=self.dpi, format=ext)
            self.written.append(path)
            print(path, flush=True)
        plt.close(fig)


# ---- Fig 3 -------------------------------------------------------------------------------

def clone_rows(series, clone):
    off = series["offsets"][()]
    return slice(int(off[clone]), int(off[clone + 1]))


def fig3(f, w):
    groups = [(i, g) for i, g in kappa_groups(f, "cells") if "series" in g and "dcn" in g["series"]]
    if not groups:
        return
    shown = groups[:FIG3_MAX_PANELS]
    if len(groups) > len(shown):
        print("fig3: showing the first %d of %d kappa values" % (len(shown), len(groups)), file=sys.stderr)
    n = len(shown)
    fig, axes = plt.subplots(n, 1, figsize=(WIDTH, FIG3_EXTRA_H + FIG3_PANEL_H * n), sharex=False,
                             squeeze=False, layout="constrained")
    for ax, (i, g) in zip(axes[:, 0], shown):
        s = g["series"]
        r = clone_rows(s, 0)
        step = s["step"][r]
        window = int(text_attr(s, "dcn_window", 0) or 0)
        ax.plot(step, s["dcn"][r], color="0.55", lw=0.6, label=r"$\Delta$CN (eqn 4)")
        ax.plot(step, s["dcn_moving_max"][r], color="C3", lw=1.2,
                label="moving maximum" + (" (%d steps)" % window if window else ""))
        ax.axhline(1.0, color="k", ls=":", lw=0.6)
        # above the line: Delta CN never exceeds 1, so the curve cannot run through the label
        ax.text(0.99, 1.01, "all cells dividing in sync", transform=ax.get_yaxis_transform(), fontsize=5,
                va="bottom", ha="right", color="0.3")
        ax.set_ylim(-0.03, 1.16)
        ax.set_xlim(step.min(), step.max())
        ax.set_ylabel(r"$\Delta$CN (-)")
        ncl = int(text_attr(g, "clones", 1))
        cells = s["cells"][r]
        title = "%s, %d $\\to$ %d cells" % (kappa_label(float(text_attr(g, "kappa", 0))), cells[0], cells[-1])
        if ncl > 1:
            title += " (clone 0 of %d)" % ncl
        ax.set_title(title, loc="left")
        ax.legend(loc="upper right", bbox_to_anchor=(1.0, 0.84))  # below the in-sync line
    axes[-1, 0].set_xlabel("step k (-)")
    w.save(fig, "fig3_synchrony")


# ---- Fig 4 -------------------------------------------------------------------------------

CUTS = ["sagittal ($X_1$-$X_3$)", "transverse ($X_1$-$X_2$)", "coronal ($X_2$-$X_3$)"]


def fig4(f, w):
    groups = [(i, g) for i, g in kappa_groups(f, "planes") if "histogram" in g]
    if not groups:
        return
    n = len(groups)
    fig = plt.figure(figsize=(WIDTH, FIG4_ROW_H * n), layout="constrained")
    sub = fig.subfigures(n, 1, squeeze=False)[:, 0] if n > 1 else [fig]
    for sf, (i, g) in zip(sub, groups):
        hist = np.asarray(g["histogram"][()], dtype=float)
        frac = np.asarray(g["fractions"][()], dtype=float)
        err = np.asarray(g["stderr"][()], dtype=float)
        nb = hist.shape[1]
        edges = np.linspace(0.0, 90.0, nb + 1)
        centres = 0.5 * (edges[1:] + edges[:-1])
        kappa = float(text_attr(g, "kappa", 0))
        samples = int(text_attr(g, "samples", 0))
        gs = sf.add_gridspec(2, 3, height_ratios=[1.25, 1])
        for c in range(3):
            ax = sf.add_subplot(gs[0, c], projection="polar")
            tot = hist[c].sum()
            dens = hist[c] / (tot * math.radians(90.0 / nb)) if tot > 0 else hist[c]
            # a plane angle theta in [0, 90] deg is the same line as 180 - theta, 180 + theta, 360 - theta
            th = np.concatenate([centres, 180 - centres[::-1], 180 + centres, 360 - centres[::-1]])
            rr = np.concatenate([dens, dens[::-1], dens, dens[::-1]])
            th = np.radians(np.append(th, th[0]))
            rr = np.append(rr, rr[0])
            ax.plot(th, rr, color="C3", lw=0.9)
            ax.fill(th, rr, color="C3", alpha=0.15, lw=0)
            ax.set_rlim(0, max(rr.max() * 1.05, 1e-9))
            ax.set_yticklabels([])
            ax.set_xticks(np.radians([0, 30, 60, 90, 120, 150, 180, 210, 240, 270, 300, 330]))
            ax.set_xticklabels(["0°", "", "", "90°", "", "", "", "", "", "", "", ""], fontsize=5)
            ax.tick_params(pad=0)
            ax.grid(lw=0.3)
            ax.set_title(CUTS[c], fontsize=6, pad=4)
        for c in range(3):
            ax = sf.add_subplot(gs[1, c])
            ax.bar([0, 1, 2], frac[c], yerr=err[c], color=["C0", "C1", "C2"], width=0.7,
                   error_kw={"lw": 0.6, "capsize": 1.5})
            ax.set_xticks([0, 1, 2], ["hor.", "obl.", "vert."], fontsize=6)
            ax.set_ylim(0, max(0.6, float(np.nanmax(frac)) * 1.15))
            ax.yaxis.set_major_locator(MaxNLocator(4))
            if c == 0:
                ax.set_ylabel("fraction of divisions (-)")
            else:
                ax.set_yticklabels([])
            for x, v in enumerate(frac[c]):
                ax.text(x, v + 0.02, "%.2f" % v, ha="center", va="bottom", fontsize=5)
        sf.suptitle("division planes, %s, %d samples (angular density, red; horizontal 0-30°, oblique "
                    "30-60°, vertical 60-90°)" % (kappa_label(kappa), samples), fontsize=5.5, wrap=True)
    w.save(fig, "fig4_division_planes")


# ---- Fig 5 -------------------------------------------------------------------------------

def final_frame(g):
    """(step, frame group) of clone 0's last frame, or None."""
    if "frames" not in g:
        return None
    best = None
    for name, fr in g["frames"].items():
        if not isinstance(fr, h5py.Group) or "position" not in fr:
            continue
        clone = int(text_attr(fr, "clone", -1))
        step = int(text_attr(fr, "step", -1))
        if clone == 0 and (best is None or step > best[0]):
            best = (step, fr)
    return best


def sphere_polys(pos, rad, colours, nu=12, nv=7):
    """Quadrilaterals of low-poly spheres, with Lambert-shaded face colours."""
    u = np.linspace(0, 2 * np.pi, nu + 1)
    v = np.linspace(0, np.pi, nv + 1)
    su, sv = np.meshgrid(u, v, indexing="ij")
    unit = np.stack([np.cos(su) * np.sin(sv), np.sin(su) * np.sin(sv), np.cos(sv)], axis=-1)
    quad = np.stack([unit[:-1, :-1], unit[1:, :-1], unit[1:, 1:], unit[:-1, 1:]], axis=2)  # nu nv 4 3
    quad = quad.reshape(-1, 4, 3)
    normal = quad.mean(axis=1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    light = np.array([-0.4, -0.5, 0.75])
    light /= np.linalg.norm(light)
    shade = 0.45 + 0.55 * np.clip(normal @ light, 0, 1)
    polys = pos[:, None, None, :] + rad[:, None, None, None] * quad[None]
    fc = colours[:, None, :3] * shade[None, :, None]
    fc = np.concatenate([fc, np.ones(fc.shape[:2] + (1,))], axis=2)
    return polys.reshape(-1, 4, 3), fc.reshape(-1, 4)


def label_colours(labels):
    uniq = np.unique(labels)
    cmap = plt.get_cmap("tab10" if len(uniq) <= 10 else "viridis")
    lut = {int(u): cmap(k if len(uniq) <= 10 else k / max(len(uniq) - 1, 1)) for k, u in enumerate(uniq)}
    return uniq, lut


def fig5(f, w):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    panels = []
    for i, g in kappa_groups(f, "cells"):
        fr = final_frame(g)
        if fr is not None:
            panels.append((i, g, fr))
    if not panels:
        return
    n = len(panels)
    ncols = 1 if n == 1 else 2
    nrows = (n + ncols - 1) // ncols
    height = (FIG5_PANEL_H * 1.6 if n == 1 else FIG5_PANEL_H * nrows) + FIG5_LEGEND_H
    fig = plt.figure(figsize=(WIDTH, height))
    all_labels = np.unique(np.concatenate([fr[1]["label"][()] for _, _, fr in panels]))
    _, lut = label_colours(all_labels)
    top = 1 - 0.02
    bottom = FIG5_LEGEND_H / height
    cell_h = (top - bottom) / nrows
    # one common scale: every panel spans the largest clone's extent (about its own centre),
    # so the clones of different kappa compare by size as well as by shape
    half = 0.0
    for _, _, (_, fr) in panels:
        pos = np.asarray(fr["position"][()], dtype=float)
        rad = np.asarray(fr["radius"][()], dtype=float)
        half = max(half, 0.5 * float(((pos + rad[:, None]).max(axis=0) - (pos - rad[:, None]).min(axis=0)).max()) * 1.02)
    for k, (i, g, (step, fr)) in enumerate(panels):
        row, col = divmod(k, ncols)
        # 0.86 of the column: the X3 label, on the cube's right, stays clear of the next panel
        rect = [col / ncols, top - (row + 1) * cell_h, 0.86 / ncols, cell_h]
        ax = fig.add_axes(rect, projection="3d")
        pos = np.asarray(fr["position"][()], dtype=float)
        rad = np.asarray(fr["radius"][()], dtype=float)
        lab = np.asarray(fr["label"][()])
        col_rgba = np.array([lut[int(l)] for l in lab])
        lo = (pos - rad[:, None]).min(axis=0)
        hi = (pos + rad[:, None]).max(axis=0)
        c = 0.5 * (lo + hi)
        if len(pos) <= FIG5_MAX_SPHERES:
            polys, fc = sphere_polys(pos, rad, col_rgba)
            pc = Poly3DCollection(polys, facecolors=fc, edgecolors="none", linewidths=0)
            pc.set_rasterized(True)
            ax.add_collection3d(pc)
        else:
            ax.scatter(pos[:, 0], pos[:, 1], pos[:, 2], c=col_rgba, s=2, depthshade=True, rasterized=True)
        ax.set_xlim(c[0] - half, c[0] + half)
        ax.set_ylim(c[1] - half, c[1] + half)
        ax.set_zlim(c[2] - half, c[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=22, azim=-60)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(MaxNLocator(3))
            axis.set_tick_params(labelsize=4.5, pad=-3)
            axis.labelpad = -9
        ax.set_xlabel(r"$X_1$ (µm)", fontsize=5)
        ax.set_ylabel(r"$X_2$ (µm)", fontsize=5)
        ax.set_zlabel(r"$X_3$ (µm)", fontsize=5)
        ax.set_title("%s: %d cells, step %d" % (kappa_label(float(text_attr(g, "kappa", 0))), len(pos), step),
                     fontsize=6, pad=-2, y=0.98)
    handles = [Patch(color=lut[int(l)], label="clone %d" % (int(l) + 1)) for l in all_labels[:12]]
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 6), fontsize=6,
               # labels are given once a clone first has four or more cells (8 for a 2^3 block)
               title="cells descended from each of the first %d cells" % len(all_labels), title_fontsize=5.5,
               bbox_to_anchor=(0.5, 0.0), handlelength=1.0, columnspacing=1.0)
    w.save(fig, "fig5_clones")


# ---- Fig 6 -------------------------------------------------------------------------------

def fig6(f, w):
    groups = [(i, g) for i, g in kappa_groups(f, "fit") if "F_mean" in g]
    if not groups:
        return
    groups.sort(key=lambda t: float(text_attr(t[1], "kappa", 0)))  # panels in kappa order
    n = len(groups)
    ncols = 1 if n == 1 else (2 if n <= 6 else 3)
    nrows = (n + ncols - 1) // ncols
    ph = FIG6_PANEL_H * (1.4 if n == 1 else 1.0)
    fig, axes = plt.subplots(nrows, ncols, figsize=(WIDTH, FIG6_EXTRA_H + ph * nrows), squeeze=False,
                             sharex=True, sharey=True, layout="constrained")
    for k, (i, g) in enumerate(groups):
        ax = axes[k // ncols, k % ncols]
        Fm = np.asarray(g["F_mean"][()], dtype=float)
        Fs = np.asarray(g["F_std"][()], dtype=float)
        d = np.asarray(g["detF_mean"][()], dtype=float)
        ok = np.isfinite(d)
        if "n_valid" in g:
            ok &= np.asarray(g["n_valid"][()]) > 0
        for idx, name, colour in COMP:
            m, s = Fm[ok, idx], Fs[ok, idx]
            ax.fill_between(d[ok], m - s, m + s, color=colour, alpha=0.2, lw=0)
            ax.plot(d[ok], m, color=colour, label=name)
        # the label inside the panel (lower right, below the curves' ends): titles over
        # many short rows run into the panel above
        ax.text(0.97, 0.05, "%s\n%d clones" % (kappa_label(float(text_attr(g, "kappa", 0))),
                                               int(text_attr(g, "clones", 0))),
                transform=ax.transAxes, ha="right", va="bottom", fontsize=5.5, linespacing=1.1)
        ax.grid(lw=0.3, alpha=0.5)
    for k in range(n, nrows * ncols):
        axes[k // ncols, k % ncols].set_visible(False)
    for r in range(nrows):
        axes[r, 0].set_ylabel("mean $F_{ii}$ (-)")
    for c in range(ncols):
        axes[min(nrows - 1, (n - 1 - c) // ncols if c < n else 0), c].set_xlabel(r"mean det $\mathbf{F}$ (-)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles.append(Patch(color="0.6", alpha=0.4, lw=0))
    labels.append(r"band: mean $\pm$ std")  # short: a long label pushed the columns apart
    axes[0, 0].legend(handles, labels, loc="upper left", handlelength=1.0, fontsize=5, borderaxespad=0.3)
    w.save(fig, "fig6_growth_tensor")


# ---- Fig 7 -------------------------------------------------------------------------------

def eps_ratio(g):
    """eps_yy/eps_xx of a /fit/kappa_<i> group, the options' convention (files of folia
    <= 0.7 hold strain_ratio = eps_xx/eps_yy instead)."""
    if "eps_ratio" in g.attrs:
        return float(text_attr(g, "eps_ratio", np.nan))
    return 1.0 / float(text_attr(g, "strain_ratio", np.nan))


def fig7(f, w):
    groups = [(i, g) for i, g in kappa_groups(f, "fit") if "final_F_mean" in g]
    if not groups:
        return
    kap = np.array([float(text_attr(g, "kappa", 0)) for _, g in groups])
    Fm = np.array([np.asarray(g["final_F_mean"][()], dtype=float) for _, g in groups])
    Fs = np.array([np.asarray(g["final_F_std"][()], dtype=float) for _, g in groups])
    ratio = np.array([eps_ratio(g) for _, g in groups])
    finite = kap > 0
    x = np.full(len(kap), np.nan)
    x[finite] = 1.0 / np.sqrt(kap[finite])
    xmax = float(np.nanmax(x)) if finite.any() else 1.0
    x_inf = xmax * 1.18 + 0.05  # kappa = 0 (1/sqrt(kappa) = inf) is drawn here, marked "inf"
    x[~finite] = x_inf
    order = np.argsort(x)
    fig, ax = plt.subplots(figsize=(WIDTH, FIG7_H), layout="constrained")
    off = 0.008 * x_inf
    for j, (idx, name, colour) in enumerate(COMP):
        xs = x + (j - 1) * off
        fin = order[finite[order]]
        ax.plot(xs[fin], Fm[fin, idx], color=colour, lw=0.6, alpha=0.6)
        ax.errorbar(xs, Fm[:, idx], yerr=Fs[:, idx], fmt="o", ms=2.5, color=colour, lw=0.6, capsize=1.2,
                    label=name)
    ax.set_xlabel(r"$1/\sqrt{\kappa}$ (-)")
    ax.set_ylabel(r"final $F_{ii}$ (mean $\pm$ std) (-)")
    ax2 = ax.twinx()
    fin = order[finite[order]]
    ax2.plot(x[fin], ratio[fin], color="k", lw=0.6, alpha=0.6)
    ax2.plot(x, ratio, "s", mfc="white", mec="k", ms=3, mew=0.7, label=r"$\epsilon_{yy}/\epsilon_{xx}$")
    ax2.set_ylabel(r"strain ratio $\epsilon_{yy}/\epsilon_{xx}$ (-)")
    if np.isfinite(ratio).any():
        rlo, rhi = float(np.nanmin(ratio)), max(1.0, float(np.nanmax(ratio)))
        ax2.set_ylim(rlo - 0.05 * (rhi - rlo + 0.1), rhi + 0.35 * (rhi - rlo + 0.1))
    ax.set_xlim(-0.05 * x_inf, x_inf * 1.06)
    ticks = [float(t) for t in MaxNLocator(5).tick_values(0.0, xmax) if 0 <= t <= xmax * 1.02 + 1e-12] \
        if finite.any() else []
    if (~finite).any():
        ax.set_xticks(ticks + [x_inf], ["%g" % t for t in ticks] + [r"$\infty$" + "\n" + r"($\kappa$=0)"])
        ax.axvline(0.5 * (xmax * 1.02 + x_inf) if finite.any() else x_inf - 0.2, color="0.6", ls=(0, (2, 2)),
                   lw=0.6)
    ax.set_xlim(-0.05 * x_inf, x_inf * 1.06)
    ax.grid(lw=0.3, alpha=0.5)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", ncol=2, handlelength=1.2)
    lo = min(float(np.nanmin(Fm[:, [0, 4, 8]] - Fs[:, [0, 4, 8]])), 1.0)
    hi = float(np.nanmax(Fm[:, [0, 4, 8]] + Fs[:, [0, 4, 8]]))
    ax.set_ylim(lo - 0.02, hi + 0.25 * (hi - lo) + 0.02)
    w.save(fig, "fig7_anisotropy")


# ---- Fig 8 -------------------------------------------------------------------------------

TISSUE_CASE_STYLE = {  # Fig 8 case -> (label, marker, colour); -1: by loading
    0: ("compression (numerical)", "x", "k"),
    1: ("case 1: film growth, with $e_3$", "^", "C2"),
    2: ("case 2: film growth, without $e_3$", "v", "C4"),
    3: ("case 3: film + substrate, with $e_3$", "<", "C5"),
    4: ("case 4: film + substrate, without $e_3$", ">", "C6"),
}
TISSUE_LOADING = ["compression", "film growth", "film + substrate growth"]


def tissue_overlay(ax, f, mu):
    """The tissue stage's onset points, one marker style per case; their largest strain.
    Points at another mu_f/mu_s than the curve's say so in their label."""
    if "tissue" not in f or "eps_xx" not in f["tissue"]:
        return 0.0
    t = f["tissue"]
    ex = np.asarray(t["eps_xx"][()], dtype=float)
    ey = np.asarray(t["eps_yy"][()], dtype=float)
    case = np.asarray(t["case"][()], dtype=int)
    load = np.asarray(t["loading"][()], dtype=int)
    e3 = np.asarray(t["e3_growth"][()], dtype=int)
    tmu = np.asarray(t["mu_ratio"][()], dtype=float)
    other = ", $\\mu_f/\\mu_s$ = %g" % tmu[0] if len(tmu) and np.isfinite(mu) and tmu[0] != mu else ""
    keys = sorted(set(zip(case, load, e3)))
    for n, (c, l, e) in enumerate(keys):
        sel = (case == c) & (load == l) & (e3 == e)
        if c >= 0:
            lab, mk, colour = TISSUE_CASE_STYLE[c]
        else:
            lab = "%s%s (numerical)" % (TISSUE_LOADING[l], ", with $e_3$" if e else "")
            mk, colour = "+", "C%d" % (5 + n % 5)
        ax.plot(ex[sel], ey[sel], mk, color=colour, ms=5, mfc="none", mew=0.8, label=lab + other, zorder=5)
    # the numerical points' equi-biaxial tie (the reduced model names it as l.s.a. does)
    tie = np.asarray(t["tie"][()], dtype=int) if "tie" in t else np.zeros(len(ex), int)
    if tie.any():
        ax.plot(ex[tie != 0], ey[tie != 0], "o", color="k", ms=9, mfc="none", mew=0.6,
                label="numerical tie: checkerboard", zorder=5)
    return float(np.nanmax(np.concatenate([ex, ey, [0.0]])))


def fig8(f, w):
    st = f["stability"] if "stability" in f else {}
    kind = next((k for k in ("curve", "fit", "onset") if k in st and "eps_xx" in st[k]), None)
    if kind is None and "tissue" not in f:
        return
    if kind is None:  # the tissue points alone
        kind, g = "tissue", {"eps_xx": np.zeros(0), "eps_yy": np.zeros(0)}
    else:
        g = st[kind]
    ex = np.asarray(g["eps_xx"][()], dtype=float)
    ey = np.asarray(g["eps_yy"][()], dtype=float)
    mode = np.asarray(g["mode"][()]) if "mode" in g else np.zeros(len(ex), int)
    tie = np.asarray(g["tie"][()]) if "tie" in g else np.zeros(len(ex), int)
    mu = float(text_attr(st, "mu_ratio", np.nan)) if kind != "tissue" else float(f["tissue"]["mu_ratio"][0])
    fig, ax = plt.subplots(figsize=(WIDTH, FIG8_H), layout="constrained")
    top = tissue_overlay(ax, f, mu)
    for line in ax.lines:  # compression above the growth cases (their points sit on one another), below the curve
        if line.get_label().startswith("compression"):
            line.set_zorder(5.5)
    lim = (1.12 if kind == "curve" else 1.6) * max(top, float(np.nanmax(np.concatenate([ex, ey, [1e-3]]))))
    ax.plot([0, lim], [0, lim], "k--", lw=0.7, label=r"$\epsilon_{xx} = \epsilon_{yy}$")
    if kind == "curve":  # above the markers (zorder 3-5): the analytical line stays visible
        ax.plot(ex, ey, color="C3", lw=1.1, label="onset (l.s.a.)", zorder=6)
    shown = set()
    for code in sorted(set(int(m) for m in mode)):
        lab, mk, colour = MODE_STYLE.get(code, ("mode %d" % code, "x", "k"))
        sel = (mode == code) & (tie == 0)
        if kind == "curve":  # every few points: a marker per point hid the line it sits on
            sel &= np.arange(len(sel)) % max(1, len(sel) // 24) == 0
        if sel.any():
            ax.plot(ex[sel], ey[sel], mk, color=colour, ms=3 if kind == "curve" else 5, mfc=colour, mec="k",
                    mew=0.3, label=lab, zorder=3)
            shown.add(code)
    if tie.any():
        ax.plot(ex[tie != 0], ey[tie != 0], "*", color="C3", ms=9, mec="k", mew=0.4,
                label="tie (equi-biaxial): checkerboard", zorder=4)
    if kind == "fit":
        kap = np.asarray(g["kappa"][()], dtype=float) if "kappa" in g else np.full(len(ex), np.nan)
        if "eps_ratio" in g:
            rat = np.asarray(g["eps_ratio"][()], dtype=float)
        elif "strain_ratio" in g:  # files of folia <= 0.7: eps_xx/eps_yy
            rat = 1.0 / np.asarray(g["strain_ratio"][()], dtype=float)
        else:
            rat = ey / ex
        for a, b, k, r in zip(ex, ey, kap, rat):
            ax.annotate(r"$\kappa$=%s, $\epsilon_{yy}/\epsilon_{xx}$=%.2f" % (kappa_value(k), r), (a, b), xytext=(5, -9),
                        textcoords="offset points", fontsize=5.5, ha="left")
            ax.plot([0, a], [0, b], ":", color="0.5", lw=0.6)
    ax.set_xlim(0, lim)
    ax.set_ylim(0, lim)
    ax.set_aspect("equal")
    ax.set_xlabel(r"compressive strain $\epsilon_{xx}$ (-)")
    ax.set_ylabel(r"compressive strain $\epsilon_{yy}$ (-)")
    title = "wrinkling onset, $\\mu_f/\\mu_s$ = %g" % mu
    if kind != "curve":
        title += " (%s path)" % kind
    ax.set_title(title)
    ax.grid(lw=0.3, alpha=0.5)
    # the legend below the axes: inside, it covered the diagonal or the curve
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=5.5, handlelength=1.5)
    w.save(fig, "fig8_onset")


# ---- Fig 9d: post-buckling ------------------------------------------------------------------

def top_profile(p):
    """The last step's deformed top of a /post group: (position along the top, normal
    displacement from its mean), in h; on the cylinder arc length R theta and r - mean r.
    A 3-D grid (s2 > 1) gives the cut through the top's largest normal displacement
    along X1 (the arc) or, when the wave runs along it, along X2 (the axis)."""
    s1, s3, n = int(text_attr(p, "s1")), int(text_attr(p, "s3")), len(p["t"])
    s2 = int(text_attr(p, "s2", 1))
    x = np.asarray(p["x_%d" % (n - 1)][()], dtype=float).reshape(s3, s2, s1, 3)[-1]
    X = np.asarray(p["X"][()], dtype=float).reshape(s3, s2, s1, 3)[-1]
    if s2 > 1:
        normal = x[:, :, 2] if np.ptp(X[:, :, 2]) < 1e-9 else np.hypot(x[:, :, 0], x[:, :, 2])
        j, i = (int(v) for v in np.unravel_index(np.argmax(normal), normal.shape))
        if np.ptp(normal[:, i]) > np.ptp(normal[j, :]):  # the wave runs along the axis
            return x[:, i, 1], normal[:, i] - normal[:, i].mean()
        x, X = x[j], X[j]
    else:
        x, X = x[0], X[0]
    if np.ptp(X[:, 2]) < 1e-9:  # the flat box: its top is X3 = h
        return x[:, 0], x[:, 2] - x[:, 2].mean()
    r, radius = np.hypot(x[:, 0], x[:, 2]), float(np.hypot(X[0, 0], X[0, 2]))
    theta = np.unwrap(np.arctan2(x[:, 0], x[:, 2]))
    return radius * (theta - theta[0]), r - r.mean()


def fig9d(f, w):
    t = f["tissue"] if "tissue" in f else {}
    pts = [int(i) for i in t["point"][()]] if "point" in t else []
    rows = [(k, i) for k, i in enumerate(pts) if "point_%d" % i in t and "post" in t["point_%d" % i]]
    if not rows:
        return
    kap = {i: float(text_attr(g, "kappa", np.nan)) for i, g in kappa_groups(f, "cells")}
    kidx = np.asarray(t["kappa_index"][()], dtype=int)
    pv = np.asarray(t["path_value"][()], dtype=float)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(WIDTH, FIG9D_H), layout="constrained")
    for n, (k, i) in enumerate(rows):
        p = t["point_%d" % i]["post"]
        lab = kappa_label(kap.get(int(kidx[k]), np.nan)) if kidx[k] >= 0 else "point %d (path %g)" % (i, pv[k])
        colour = "C%d" % (n % 10)
        a1.plot(p["factor"][()], p["amplitude"][()], "o-", color=colour, ms=3, lw=0.8, label=lab)
        s, un = top_profile(p)
        a2.plot(s, un, color=colour, lw=0.8, label=lab)
    a1.axvline(1.0, color="0.5", ls=":", lw=0.7)
    a1.set_xlabel(r"load $t / t_c$ (-)")
    a1.set_ylabel("wrinkle amplitude / $h$ (-)")
    a1.set_title("post-buckling (Fig 9d)")
    a1.legend(loc="upper left", fontsize=5.5)
    a2.set_xlabel("position along the top / $h$ (-)")
    a2.set_ylabel("normal displacement / $h$ (-)")
    a2.set_title("deformed top at the last step", fontsize=7)
    for ax in (a1, a2):
        ax.grid(lw=0.3, alpha=0.5)
    w.save(fig, "fig9d_postbuckling")


# ---- relaxation ---------------------------------------------------------------------------

def relaxation(f, w):
    groups = [(i, g) for i, g in kappa_groups(f, "cells") if "series" in g and "relax_iterations" in g["series"]]
    if not groups:
        return
    tol = scene_value(f, "relax.tol")
    # the growth substep before a division relaxes only to relax.growth_tol (0.4.0 on):
    # drawn apart with its own tolerance, so a converged growth substep does not look failed
    growth_tol = scene_value(f, "relax.growth_tol", 0.0) or 0.0
    max_iter = scene_value(f, "relax.max_iter")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(WIDTH, RELAX_H), sharex=True, layout="constrained")
    cmap = plt.get_cmap("viridis")
    many = len(groups) > 8
    res_all = []
    for k, (i, g) in enumerate(groups):
        s = g["series"]
        step = np.asarray(s["step"][()])
        it = np.asarray(s["relax_iterations"][()], dtype=float).reshape(len(step), -1).sum(axis=1)
        res2 = np.asarray(s["relax_residual"][()], dtype=float).reshape(len(step), -1)
        steps = np.unique(step)
        mean_it = np.array([it[step == t].mean() for t in steps])
        # per step the largest residual of each substep: growth (column 0), division (1)
        max_res = [np.array([res2[step == t, j].max() for t in steps]) for j in range(res2.shape[1])]
        colour = cmap(k / max(len(groups) - 1, 1)) if len(groups) > 1 else "C0"
        ncl = int(text_attr(g, "clones", 1))
        lab = kappa_label(float(text_attr(g, "kappa", 0)))
        if not many or k in (0, len(groups) - 1):
            pass
        else:
            lab = None
        a1.plot(steps, mean_it, color=colour, lw=0.7, label=lab)
        for j, mr in enumerate(max_res):
            pos = mr > 0
            a2.plot(steps[pos], mr[pos], color=colour, lw=0.7 if j else 0.5, ls="-" if j else ":",
                    label=(("division substep" if j else "growth substep") if k == 0 and len(max_res) > 1 else None))
            res_all.append(mr[pos])
    ncl = int(text_attr(groups[0][1], "clones", 1))
    a1.set_ylabel("iterations per step (-)" if ncl == 1 else "mean iterations\nper step (-)")
    a1.set_title("relaxation (growth + division substeps%s)" % ("" if ncl == 1 else ", %d clones" % ncl))
    if max_iter:
        a1.text(0.99, 0.96, "max_iter = %g per relaxation" % max_iter, transform=a1.transAxes, ha="right",
                va="top", fontsize=5.5)
    a1.legend(loc="upper left", ncol=3 if len(groups) > 3 else 1, handlelength=1.2)
    a2.set_ylabel("max residual\n" + r"$\max_j |f_j| / (E r_0^2)$ (-)")
    r = np.concatenate(res_all) if res_all else np.array([])
    # always a log axis spanning at least two decades around the tolerance: autoscaled on a
    # linear axis, residuals that all sit just below tol looked like a dip
    a2.set_yscale("log")
    tols = [t for t in (tol, growth_tol if growth_tol > (tol or 0) else 0) if t]
    if r.size:
        lo = min([float(r.min())] + tols)
        hi = max([float(r.max())] + tols)
        mid = np.sqrt(lo * hi)
        span = max(hi / lo, 100.0)
        a2.set_ylim(min(lo, mid / np.sqrt(span)) / 1.5, max(hi, mid * np.sqrt(span)) * 1.5)
    if tol:
        a2.axhline(tol, color="C3", ls="--", lw=0.7, label="relax.tol %g" % tol)
    if growth_tol > (tol or 0):
        a2.axhline(growth_tol, color="C1", ls="-.", lw=0.7,
                   label="relax.growth_tol %g (growth before a division)" % growth_tol)
    if a2.get_legend_handles_labels()[0]:  # below the axes: inside, it hid the residuals
        a2.legend(loc="upper center", bbox_to_anchor=(0.5, -0.32), ncol=2, fontsize=5, handlelength=2.2)
    a2.set_xlabel("step (-)")
    for ax in (a1, a2):
        ax.grid(lw=0.3, alpha=0.5)
    w.save(fig, "relaxation")


# ---- main ----------------------------------------------------------------------------------

def open_result(path):
    if not os.path.isfile(path):
        raise BadInput("%s: no such file" % path)
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise BadInput("%s: not an HDF5 file (%s)" % (path, e))
    if "folia_version" not in f.attrs:
        f.close()
        raise BadInput("%s: an HDF5 file, but not a folia result (no folia_version attribute)" % path)
    kind = text_attr(f, "kind", "")
    if kind != "result":
        f.close()
        raise BadInput("%s: a folia %s, not a result file" % (path, kind or "file of unknown kind"))
    return f


def main(argv):
    ap = argparse.ArgumentParser(prog="folia plot", description="the paper's figures from a folia result")
    ap.add_argument("file")
    ap.add_argument("outdir")
    ap.add_argument("--formats", default="png,svg", help="comma-separated: png, svg, pdf (default png,svg)")
    ap.add_argument("--dpi", type=float, default=200.0)
    a = ap.parse_args(argv)
    formats = [x.strip().lower() for x in a.formats.split(",") if x.strip()]
    bad = [x for x in formats if x not in ("png", "svg", "pdf")]
    if bad or not formats:
        print("folia plot: unknown format(s) %s (use png, svg, pdf)" % ",".join(bad), file=sys.stderr)
        return 2
    if not (10 <= a.dpi <= 2000):
        print("folia plot: --dpi %g out of range [10, 2000]" % a.dpi, file=sys.stderr)
        return 2
    try:
        f = open_result(a.file)
    except BadInput as e:
        print("folia plot: %s" % e, file=sys.stderr)
        return 2
    try:
        os.makedirs(a.outdir, exist_ok=True)
    except OSError as e:
        print("folia plot: cannot create %s: %s" % (a.outdir, e), file=sys.stderr)
        return 1
    setup_style()
    w = Writer(a.outdir, formats, a.dpi)
    stages = text_attr(f, "stages", "?")
    with f:
        for fn in (fig3, fig4, fig5, fig6, fig7, fig8, fig9d, relaxation):
            try:
                fn(f, w)
            except (KeyError, ValueError, IndexError, TypeError) as e:
                print("folia plot: %s: %s: malformed or incomplete data (%s: %s)"
                      % (a.file, fn.__name__, type(e).__name__, e), file=sys.stderr)
                return 2
    if not w.written:
        print("folia plot: %s holds nothing to plot (stages: %s)" % (a.file, stages),
              file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
