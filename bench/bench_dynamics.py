#!/usr/bin/python3
"""Evidence for relax.dynamics (doc/validity.md, "One equilibrium per state"): the Fig 6 and
Fig 7 scenes under several relaxation settings, paired by seed, and the validity of each run.

  /usr/bin/python3 bench/bench_dynamics.py [--folia build/src/folia] [--out DIR] [--seeds 1,2]
         [--only independence|shift|validity] [--tight] [--setting NAME=KEY=V[;KEY=V...]]...

independence  Fig 6 scene at kappa 0, 2, 16, 300 clones: the default (overdamped, rkc,
              path_tol 1e-2, calm_steps 3) against the reference (path_tol 2.5e-3, calm_steps
              0: the motion integrated tightly, settled only below path_tol) and against the second
              integrator (euler), per seed: the largest |mean_a - mean_b| / sqrt(SE_a^2 + SE_b^2)
              over det F, F_11, F_22, F_33 and the three kappas, the largest paired shift and
              the smallest correlation of the paired clones.  --tight adds Euler at a quarter
              of its stability step (relax.path_tol 2.5e-3, about 4 minutes a seed) and
              compares every setting with it.  Each --setting adds a named setting (scene
              parameters separated by ';'), compared with the reference.
shift         adr against overdamped on the whole Fig 6 and Fig 7 scenes (seed 1): the table
              of the shifts of the means.
validity      Figs 6 and 7 at seeds 1-3 under the default: the largest nearest-neighbour gap
              in contact distances (final frames), capped relaxations and flagged clones.

Every run's wall time and force evaluations are printed too (one JSON object per line)."""
import argparse
import json
import os
import subprocess
import sys
import time

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "scripts"))
import importlib.util  # noqa: E402

_spec = importlib.util.spec_from_file_location("cmp", os.path.join(HERE, "..", "scripts", "compare-ensembles.py"))
cmp = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cmp)

SCENES = os.path.join(HERE, "..", "data", "scenes")


def run(folia, scene, out, sets):
    for stale in (out, out + ".ckpt"):
        if os.path.exists(stale):
            os.remove(stale)
    args = [folia, "run", os.path.join(SCENES, scene), "-o", out, "--quiet"]
    for s in sets:
        args += ["--set", s]
    t0 = time.time()
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
    wall = time.time() - t0
    with h5py.File(out, "r") as f:
        evals = sum(int(f[f"cells/{k}/relax_iterations_total"][:].sum()) for k in f["cells"] if k.startswith("kappa_"))
    return wall, evals


def worst_gap(path):
    """Largest (distance to the nearest cell) / (sum of the two radii (1+g) r) over the final frames."""
    worst = 0.0
    with h5py.File(path, "r") as f:
        for k in f["cells"]:
            if not k.startswith("kappa_") or "frames" not in f[f"cells/{k}"]:
                continue
            for fr in f[f"cells/{k}/frames"].values():
                x = fr["position"][:]
                a = (1 + fr["g"][:]) * fr["radius"][:]
                d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
                np.fill_diagonal(d, np.inf)
                j = d.argmin(axis=1)
                worst = max(worst, float((d[np.arange(len(x)), j] / (a + a[j])).max()))
    return worst


def flagged(path):
    out = {"clones": 0, "flagged": 0, "detached": 0, "capped": 0, "moved": 0}
    with h5py.File(path, "r") as f:
        for k in f["cells"]:
            if not k.startswith("kappa_"):
                continue
            q = f[f"cells/{k}/quality"]
            fl = q["flags"][:]
            out["clones"] += len(fl)
            out["flagged"] += int((fl != 0).sum())
            out["detached"] += int((q["detached"][:] != 0).sum())
            out["capped"] += int((q["capped"][:] != 0).sum())
            out["moved"] += int(((fl & 4) != 0).sum())
    return out


def summary(rows):
    return {"max_z": max(r["z"] for r in rows), "max_z_paired": max(abs(r["z_paired"]) for r in rows),
            "min_corr": min(r["corr"] for r in rows)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--folia", default=os.path.join(HERE, "..", "build", "src", "folia"))
    ap.add_argument("--out", default="dynamics-runs")
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--only", choices=["independence", "shift", "validity"])
    ap.add_argument("--tight", action="store_true")
    ap.add_argument("--setting", action="append", default=[], metavar="NAME=KEY=V[;KEY=V...]")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    seeds = [int(s) for s in a.seeds.split(",")]
    three = ["cells.kappa=0, 2, 16", "cells.clones=300"]
    if a.only in (None, "independence"):
        settings = {"default": [], "reference": ["relax.path_tol=2.5e-3", "relax.calm_steps=0"], "euler": ["relax.integrator=euler"]}
        if a.tight:
            settings["euler-tight"] = ["relax.integrator=euler", "relax.path_tol=2.5e-3"]
        extra = []
        for spec in a.setting:
            name, _, sets = spec.partition("=")
            settings[name] = [x for x in sets.split(";") if x]
            extra.append(name)
        for seed in seeds:
            files = {}
            for name, sets in settings.items():
                files[name] = os.path.join(a.out, f"fig6-three-{name}-seed{seed}.h5")
                wall, evals = run(a.folia, "fig6-growth-tensor.ini", files[name], three + sets + [f"scene.seed={seed}"])
                print(json.dumps({"bench": "run", "scene": "fig6 (kappa 0, 2, 16)", "setting": name, "seed": seed,
                                  "seconds": round(wall, 2), "force_evaluations": evals}), flush=True)
            pairs = [("default", "reference"), ("default", "euler")] + [(name, "reference") for name in extra]
            if a.tight:
                pairs += [(name, "euler-tight") for name in ("default", "reference", "euler")]
            for one, other in pairs:
                rows = cmp.compare(files[one], files[other])
                print(json.dumps({"bench": "independence", "seed": seed, "a": one, "b": other,
                                  **summary(rows), "rows": rows}), flush=True)
    if a.only in (None, "shift"):
        for scene in ("fig6-growth-tensor.ini", "fig7-anisotropy.ini"):
            files = {}
            for dyn in ("adr", "overdamped"):
                files[dyn] = os.path.join(a.out, f"{scene[:4]}-{dyn}-seed1.h5")
                wall, evals = run(a.folia, scene, files[dyn], [f"relax.dynamics={dyn}"])
                print(json.dumps({"bench": "run", "scene": scene, "setting": dyn, "seed": 1,
                                  "seconds": round(wall, 2), "force_evaluations": evals}), flush=True)
            rows = cmp.compare(files["adr"], files["overdamped"])
            print(json.dumps({"bench": "shift", "scene": scene, "a": "adr", "b": "overdamped", **summary(rows),
                              "rows": rows}), flush=True)
    if a.only in (None, "validity"):
        for scene in ("fig6-growth-tensor.ini", "fig7-anisotropy.ini"):
            for seed in (1, 2, 3):
                out = os.path.join(a.out, f"{scene[:4]}-valid-seed{seed}.h5")
                wall, evals = run(a.folia, scene, out, ["output.final_frame=true", f"scene.seed={seed}"])
                print(json.dumps({"bench": "validity", "scene": scene, "seed": seed, "seconds": round(wall, 2),
                                  "force_evaluations": evals, "worst_gap_contact": round(worst_gap(out), 3),
                                  **flagged(out)}), flush=True)


if __name__ == "__main__":
    main()
