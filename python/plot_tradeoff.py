#!/usr/bin/python3
"""Plot bench_tradeoff output: error against time, log-log, one series per stage/knob.

usage: /usr/bin/python3 python/plot_tradeoff.py TRADEOFF.jsonl [-o doc/figures/tradeoff.png]
       [--time cpu|wall]

Reads the JSON lines of build/bench/bench_tradeoff; lines without an "error" (references,
exact values) are skipped, and so are errors of exactly 0 (the reference itself, which a log
axis cannot show).  One panel per stage, one line per series, each point labelled with its
setting.  Time is the process CPU time by default (wall time on a shared machine includes
waiting for a core)."""
import argparse
import json
import sys
from collections import OrderedDict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STAGES = [("relax", "relaxation tolerance"), ("ensemble", "ensemble size"),
          ("stability", "stability tolerances"), ("planes", "vMF sampler, samples (Fig 4)"),
          ("preset", "accuracy presets")]


def load(path):
    rows = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line or not line.startswith("{"):
                continue
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError as e:
                sys.exit(f"plot_tradeoff: {path}:{n}: not JSON ({e})")
    return rows


def label(v):
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("jsonl")
    ap.add_argument("-o", "--output", default="tradeoff.png")
    ap.add_argument("--time", choices=["cpu", "wall"], default="cpu")
    a = ap.parse_args(argv)
    rows = load(a.jsonl)
    tkey = "cpu_seconds" if a.time == "cpu" else "seconds"
    series = OrderedDict()
    for r in rows:
        if r.get("stage") == "preset" and "F_mean_error" in r:
            # two series per preset: the ensemble-mean F (cells + fit) and one onset
            name = str(r.get("setting"))
            t = r.get(tkey, r.get("seconds"))
            if r["F_mean_error"] > 0 and t and t > 0:
                series.setdefault(("preset", "mean F (cells + fit, %d clones)" % r.get("clones", 0)),
                                  []).append((t, r["F_mean_error"], name))
            if r.get("eps_c_error", 0) > 0 and r.get("seconds_per_onset", 0) > 0:
                series.setdefault(("preset", "eps_c (one onset point)"), []).append(
                    (r["seconds_per_onset"], r["eps_c_error"], name))
            continue
        if "error" not in r or r.get("reference"):
            continue
        t, e = r.get(tkey, r.get("seconds")), r["error"]
        if t is None or e is None or not (e > 0) or not (t > 0):
            continue
        key = (r.get("stage", "?"), r.get("series") or r.get("knob", "?"))
        series.setdefault(key, []).append((t, e, r.get("setting")))
    if not series:
        sys.exit(f"plot_tradeoff: {a.jsonl}: no rows with a positive error and time")
    stages = [s for s in STAGES if any(k[0] == s[0] for k in series)]
    stages += [(s, s) for s in OrderedDict.fromkeys(k[0] for k in series) if s not in dict(STAGES)]
    n = len(stages)
    cols = 2 if n > 1 else 1
    rows_ = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows_, cols, figsize=(6.2 * cols, 4.4 * rows_), squeeze=False)
    for ax, (st, title) in zip(axes.flat, stages):
        for (s, name), pts in series.items():
            if s != st:
                continue
            if all(isinstance(p[2], (int, float)) for p in pts):
                pts.sort(key=lambda p: p[2])
            else:
                pts.sort(key=lambda p: p[0])
            x = [p[0] for p in pts]
            y = [p[1] for p in pts]
            (line,) = ax.loglog(x, y, "o-", ms=4, label=name)
            for xi, yi, si in pts:
                ax.annotate(label(si), (xi, yi), textcoords="offset points", xytext=(3, 3),
                            fontsize=6, color=line.get_color())
        ax.set_title(title)
        ax.set_xlabel(f"{a.time} seconds" + (" per point" if st == "stability" else
                                             " (onset: wall s per point)" if st == "preset" else ""))
        ax.set_ylabel("error")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle("folia: error against time (bench_tradeoff)")
    fig.tight_layout()
    fig.savefig(a.output, dpi=120)
    print(f"plot_tradeoff: wrote {a.output} ({sum(len(v) for v in series.values())} points, "
          f"{len(series)} series)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
