#!/usr/bin/python3
"""Paired comparison of two ensemble result files of the same scene and seed (a model change
against the code before it): per kappa, the mean final det F and F_11, F_22, F_33 of each, their
difference, and that difference in units of the first file's standard error of the mean and
of the paired differences' standard error.

  /usr/bin/python3 scripts/compare-ensembles.py OLD.h5 NEW.h5

Clones are paired by index (the same seed gives each clone the same random streams); clones
flagged in either file's quality record are left out of both.  Exit status 1 when a mean moves
by more than one standard error of OLD's mean."""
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


def main(old_path, new_path):
    worst = 0.0
    with h5py.File(old_path, "r") as fo, h5py.File(new_path, "r") as fn:
        kappas = sorted(int(k.split("_")[1]) for k in fo["cells"] if k.startswith("kappa_"))
        print(f"{'kappa':>6} {'quantity':>8} {'old mean':>10} {'new mean':>10} {'diff':>10} {'/ sem old':>9} {'/ sem diff':>10}")
        for ki in kappas:
            Fo, qo = finals(fo, ki)
            Fn, qn = finals(fn, ki)
            keep = (qo == 0) & (qn == 0)
            kval = fo[f"cells/kappa_{ki}"].attrs.get("kappa", ki)
            for name, fun in (("detF", np.linalg.det), ("F11", lambda a: a[:, 0, 0]),
                              ("F22", lambda a: a[:, 1, 1]), ("F33", lambda a: a[:, 2, 2])):
                a, b = fun(Fo[keep]), fun(Fn[keep])
                sem = a.std(ddof=1) / np.sqrt(len(a))
                d = b - a
                sem_d = d.std(ddof=1) / np.sqrt(len(d))
                z = (b.mean() - a.mean()) / sem
                zd = d.mean() / sem_d if sem_d > 0 else 0.0
                worst = max(worst, abs(z))
                print(f"{float(np.ravel(kval)[0]):6g} {name:>8} {a.mean():10.5f} {b.mean():10.5f} {d.mean():+10.2e} {z:+9.2f} {zd:+10.2f}")
            print(f"{'':6} {'clones':>8} {keep.sum():10d} (of {len(keep)}; flagged: old {int((qo != 0).sum())}, new {int((qn != 0).sum())})")
    print(f"largest |diff| / sem(old): {worst:.2f}")
    return 0 if worst <= 1.0 else 1


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2]))
