#!/usr/bin/python3
"""Plot the cost of growing one clone against its size (doc/performance.md, "Scaling"):
wall seconds and force evaluations to each milestone, log-log, one line per run.

usage: /usr/bin/python3 python/plot_scaling.py LABEL=RUN.jsonl [LABEL=RUN.jsonl ...]
       [-o doc/figures/scaling.png]

Each RUN.jsonl is the output of build/bench/bench_clone (its "clone" lines: one per
doubling from 1 024 cells and per power of ten); other lines are skipped.  The dotted line
in the time panel is the slope of a cost proportional to the cells, for scale."""
import argparse
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def milestones(path):
    rows = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line.startswith("{"):
                continue
            try:
                d = json.loads(line)
            except json.JSONDecodeError as e:
                sys.exit(f"plot_scaling: {path}:{n}: not JSON ({e})")
            if d.get("bench") == "clone":
                rows.append(d)
    if not rows:
        sys.exit(f"plot_scaling: {path}: no bench_clone milestone lines")
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", metavar="LABEL=RUN.jsonl")
    ap.add_argument("-o", "--out", default="scaling.png")
    a = ap.parse_args()
    fig, (ax_t, ax_e) = plt.subplots(1, 2, figsize=(10, 4.2))
    for spec in a.runs:
        label, sep, path = spec.partition("=")
        if not sep:
            sys.exit(f"plot_scaling: '{spec}': expected LABEL=RUN.jsonl")
        rows = milestones(path)
        cells = [r["cells"] for r in rows]
        ax_t.loglog(cells, [r["seconds"] for r in rows], "o-", label=label)
        ax_e.loglog(cells, [r["relax_iterations"] for r in rows], "o-", label=label)
    lo, hi = ax_t.get_xlim()
    x0, y0 = ax_t.get_lines()[0].get_xdata()[-1], ax_t.get_lines()[0].get_ydata()[-1]
    ax_t.loglog([lo, hi], [y0 * lo / x0, y0 * hi / x0], ":", color="grey", label="proportional to n")
    for ax, what in ((ax_t, "wall seconds, one cell to n cells"), (ax_e, "force evaluations, one cell to n cells")):
        ax.set_xlabel("cells n")
        ax.set_ylabel(what)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("one clone, kappa 2, 2 threads (bench/bench_clone)")
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    print(f"plot_scaling: wrote {a.out}")


if __name__ == "__main__":
    main()
