#!/usr/bin/python3
"""folia_results: a folia result file read by kappa value (layout: doc/results.md).

Needs h5py and numpy (Debian: python3-h5py, python3-numpy; /usr/bin/python3 has them).
A result's groups are numbered by kappa index (/cells/kappa_0, /fit/kappa_1, ...); this
module finds them by the kappa value the scene listed:

    import sys; sys.path.insert(0, "python")        # or the installed share/folia
    from folia_results import Result

    with Result("default.h5") as r:
        print(r.kappas)                             # [3.0]
        k = r.kappa(3)                              # the groups of kappa = 3
        print(k.final_F_mean)                       # 3 x 3, the fit's mean final F
        print(k.eps_ratio)                          # eps_yy/eps_xx, the options' convention
        F = k.series("F")                           # n x 9, every step of every clone
        F0 = k.series("F", clone=0)                 # clone 0's steps only
        print(k.planes_fractions)                   # 3 cuts x (horizontal, oblique, vertical)
        print(r.scene_text)                         # the scene file as read

`python3 python/folia_results.py OUT.h5` prints the kappa values and, per value, the
groups it has and the mean final F.
"""
import sys

import h5py
import numpy as np


class Kappa:
    """The groups of one kappa value: cells, fit and planes (each None when the file's
    stages did not write it)."""

    def __init__(self, f, index, value):
        self.index, self.value = index, value

        def group(stage):
            name = "%s/kappa_%d" % (stage, index)
            return f[name] if name in f else None

        self.cells, self.fit, self.planes = group("cells"), group("fit"), group("planes")

    def _fit(self, name):
        if self.fit is None:
            raise KeyError("kappa %g: no fit stage in this file" % self.value)
        return self.fit[name]

    @property
    def final_F_mean(self):
        """The mean final F over the clones in the fit's statistics, 3 x 3."""
        return np.asarray(self._fit("final_F_mean")[()], dtype=float).reshape(3, 3)

    @property
    def final_F_sem(self):
        return np.asarray(self._fit("final_F_sem")[()], dtype=float).reshape(3, 3)

    @property
    def eps_ratio(self):
        """eps_yy/eps_xx of the mean final F (files of folia <= 0.7: 1/strain_ratio)."""
        a = self._fit(".").attrs if self.fit is not None else {}
        return float(a["eps_ratio"]) if "eps_ratio" in a else 1.0 / float(a["strain_ratio"])

    def series(self, name, clone=None):
        """A per-step column of /cells/kappa_<i>/series (all clones in order, or one)."""
        if self.cells is None or "series" not in self.cells:
            raise KeyError("kappa %g: no per-step series in this file (output.series)" % self.value)
        s = self.cells["series"]
        v = s[name][()]
        if clone is None:
            return v
        off = s["offsets"][()]
        return v[int(off[clone]):int(off[clone + 1])]

    @property
    def planes_fractions(self):
        if self.planes is None:
            raise KeyError("kappa %g: no planes stage in this file" % self.value)
        return np.asarray(self.planes["fractions"][()], dtype=float).reshape(3, 3)

    @property
    def planes_histogram(self):
        """Fig 4's counts: 3 cuts (sagittal, transverse, coronal) x bins over [0, 90] degrees."""
        if self.planes is None:
            raise KeyError("kappa %g: no planes stage in this file" % self.value)
        return np.asarray(self.planes["histogram"][()]).reshape(3, -1)


class Result:
    """A folia result file (not a checkpoint: resume the run first)."""

    def __init__(self, path):
        self.path = path
        self.f = h5py.File(path, "r")
        kind = self.f.attrs.get("kind", "")
        kind = kind.decode() if isinstance(kind, bytes) else kind
        if "folia_version" not in self.f.attrs:
            self.f.close()
            raise ValueError("%s: not a folia result (no folia_version attribute)" % path)
        if kind == "checkpoint":
            self.f.close()
            raise ValueError("%s: a checkpoint, not a result: finish the run with folia run --resume" % path)
        self._kappas = {}
        for stage in ("cells", "fit", "planes"):
            for name, g in (self.f[stage].items() if stage in self.f else []):
                if name.startswith("kappa_") and "kappa" in g.attrs:
                    self._kappas.setdefault(int(name[6:]), float(g.attrs["kappa"]))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self.f.close()

    @property
    def kappas(self):
        """The kappa values, in the scene's order."""
        return [self._kappas[i] for i in sorted(self._kappas)]

    def kappa(self, value, rtol=1e-9):
        """The groups of kappa = value (matched to rtol: the scene's numbers as written)."""
        for i in sorted(self._kappas):
            v = self._kappas[i]
            if v == value or abs(v - value) <= rtol * max(abs(v), abs(value)):
                return Kappa(self.f, i, v)
        raise KeyError("%s: no kappa = %g; the file has kappa = %s" % (self.path, value,
                       ", ".join("%g" % v for v in self.kappas) or "none (no cells, fit or planes stage)"))

    @property
    def scene_text(self):
        return self.f["scene/text"].asstr()[()]

    @property
    def version(self):
        return str(self.f.attrs["folia_version"])


def main(argv):
    if len(argv) != 2:
        print("usage: folia_results.py OUT.h5", file=sys.stderr)
        return 2
    try:
        r = Result(argv[1])
    except (OSError, ValueError) as e:
        print("folia_results: %s" % e, file=sys.stderr)
        return 2
    with r:
        print("%s (folia %s): kappa = %s" % (r.path, r.version, ", ".join("%g" % k for k in r.kappas)))
        for v in r.kappas:
            k = r.kappa(v)
            have = [n for n, g in (("cells", k.cells), ("fit", k.fit), ("planes", k.planes)) if g is not None]
            line = "  kappa %g: %s" % (v, ", ".join(have))
            if k.fit is not None and "final_F_mean" in k.fit:
                line += "; mean final F diagonal %s, eps_yy/eps_xx %.5g" % (
                    np.array2string(np.diag(k.final_F_mean), precision=4), k.eps_ratio)
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
