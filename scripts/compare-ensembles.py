#!/usr/bin/python3
"""Paired comparison of two ensemble result files of the same scene and seed (two settings, or a
model change against the code before it): per kappa, the mean final det F and F_11, F_22, F_33 of
each, their difference, that difference in combined standard errors
|mean_a - mean_b| / sqrt(SE_a^2 + SE_b^2), the paired shift (the mean paired difference over its
standard error) and the paired clones' correlation.

  /usr/bin/python3 scripts/compare-ensembles.py A.h5 B.h5 [--json]

Clones are paired by index (the same seed gives each clone the same random streams); clones
flagged in either file's quality record are left out of both.  Exit status 1 when a mean moves
by more than one combined standard error.  Independent seeds of one setting reach about 3 on
the largest of the 12 numbers of a three-kappa scene: a single seed proves little."""
import json
import sys

import h5py
import numpy as np


def finals(f, ki):
    g = f[f"cells/kappa_{ki}"]
    off = g["series/offsets"][:]
    F = g["series/F"][:]
    last = F[off[1:] - 1].reshape(-1, 3, 3)
    flags = g["quality/flags"][:]
    return last, flags


QUANTITIES = (("detF", np.linalg.det), ("F11", lambda a: a[:, 0, 0]),
              ("F22", lambda a: a[:, 1, 1]), ("F33", lambda a: a[:, 2, 2]))


def compare(path_a, path_b):
    """Rows {kappa, quantity, mean_a, mean_b, z, z_paired, corr, clones, flagged_a, flagged_b}."""
    rows = []
    with h5py.File(path_a, "r") as fa, h5py.File(path_b, "r") as fb:
        kappas = sorted(int(k.split("_")[1]) for k in fa["cells"] if k.startswith("kappa_"))
        for ki in kappas:
            Fa, qa = finals(fa, ki)
            Fb, qb = finals(fb, ki)
            keep = (qa == 0) & (qb == 0)
            kval = float(np.ravel(fa[f"cells/kappa_{ki}"].attrs.get("kappa", ki))[0])
            for name, fun in QUANTITIES:
                a, b = fun(Fa[keep]), fun(Fb[keep])
                se_a = a.std(ddof=1) / np.sqrt(len(a))
                se_b = b.std(ddof=1) / np.sqrt(len(b))
                d = b - a
                se_d = d.std(ddof=1) / np.sqrt(len(d))
                rows.append({"kappa": kval, "quantity": name, "mean_a": a.mean(), "mean_b": b.mean(),
                             "z": abs(b.mean() - a.mean()) / np.hypot(se_a, se_b),
                             "z_paired": d.mean() / se_d if se_d > 0 else 0.0,
                             "corr": float(np.corrcoef(a, b)[0, 1]) if se_d > 0 else 1.0,
                             "clones": int(keep.sum()), "of": len(keep),
                             "flagged_a": int((qa != 0).sum()), "flagged_b": int((qb != 0).sum())})
    return rows


def main(argv):
    if len(argv) not in (3, 4) or (len(argv) == 4 and argv[3] != "--json"):
        sys.exit(__doc__)
    rows = compare(argv[1], argv[2])
    worst = max(r["z"] for r in rows)
    if len(argv) == 4:
        print(json.dumps({"rows": rows, "max_z": worst,
                          "max_z_paired": max(abs(r["z_paired"]) for r in rows),
                          "min_corr": min(r["corr"] for r in rows)}))
    else:
        print(f"{'kappa':>6} {'quantity':>8} {'mean A':>10} {'mean B':>10} {'B - A':>10} "
              f"{'/ comb SE':>9} {'paired':>8} {'corr':>6}")
        for r in rows:
            print(f"{r['kappa']:6g} {r['quantity']:>8} {r['mean_a']:10.5f} {r['mean_b']:10.5f} "
                  f"{r['mean_b'] - r['mean_a']:+10.2e} {r['z']:9.2f} {r['z_paired']:+8.2f} {r['corr']:6.3f}")
            if r["quantity"] == "F33":
                print(f"{'':6} {'clones':>8} {r['clones']:10d} (of {r['of']}; flagged: A {r['flagged_a']}, "
                      f"B {r['flagged_b']})")
        print(f"largest |mean_b - mean_a| / sqrt(SE_a^2 + SE_b^2): {worst:.2f}")
    return 0 if worst <= 1.0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
