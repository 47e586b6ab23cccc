#!/usr/bin/python3
"""The one source of the times the README and the scene files state: how long each
figure's scene takes to run and to plot, measured here and kept in data/figure-times.json.

  /usr/bin/python3 scripts/figure-times.py --run [SCENE ...]   time scenes (all quick ones
                                                                 by default), then write
  /usr/bin/python3 scripts/figure-times.py                      write the README's table and
                                                                 the scenes' "; Time:" lines
  /usr/bin/python3 scripts/figure-times.py --check              exit 1 if they differ from
                                                                 the JSON (tests/test_project_files.py)
  --keep DIR   keep the results, figures and each run's progress lines (DIR/SCENE.log, with
               the ETA every 5 %) instead of a temporary directory

A run is `folia run SCENE -o OUT.h5 --threads 2 --quiet` then `folia plot OUT.h5`, timed by
the wall clock, with the machine's load average at its start recorded beside it (a loaded
machine's times are longer).  The long scenes (the 3-D cylinder, the 10^5-cell clone) run
only when named."""
import argparse
import datetime
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
JSON = os.path.join(ROOT, "data", "figure-times.json")
README = os.path.join(ROOT, "README.md")
BEGIN = "<!-- figure-times:begin (scripts/figure-times.py writes this table from data/figure-times.json) -->"
END = "<!-- figure-times:end -->"

# scene -> (what it reproduces, long: run only when named)
SCENES = [
    ("fig3-synchrony", "Fig 3: asynchronous growth (Delta CN)", False),
    ("fig4-division-planes", "Fig 4: division planes of the vMF directions", False),
    ("fig5-clones", "Fig 5: clones grown at kappa 0, 2, 16", False),
    ("fig6-growth-tensor", "Fig 6: F against det F, 300 clones per kappa", False),
    ("fig7-anisotropy", "Fig 7: final F and eps_yy/eps_xx against 1/sqrt(kappa)", False),
    ("fig8-onset", "Fig 8: the wrinkling onset curve", False),
    ("fig8-cases", "Fig 8: growth cases 1-4 and compression, numerical points", False),
    ("fig9-curved", "Fig 9d: the curved film grown by F, post-buckling", False),
    ("default", "Figs 3, 6, 8: cells -> F -> onset in one scene (the Fig 9 pipeline)", False),
    ("fig9-curved-3d", "Fig 9d in 3-D: the cylindrical segment", True),
    ("large-clone", "one cell to 10^5 cells (no figure; relaxation panel)", True),
]


def load():
    try:
        with open(JSON) as f:
            return json.load(f)
    except FileNotFoundError:
        return {}


def seconds_text(t):
    if t is None:
        return None
    if t < 10:
        return "%.1f s" % t
    if t < 120:
        return "%.0f s" % t
    return "%.0f min" % (t / 60.0)


def about(entry):
    """'about 12 s (run 11 s, plot 1.0 s)' or None when not timed."""
    if not entry:
        return None
    total = entry["run_seconds"] + entry["plot_seconds"]
    return "about %s (run %s, plot %s)" % (seconds_text(total), seconds_text(entry["run_seconds"]),
                                           seconds_text(entry["plot_seconds"]))


def table(times):
    rows = [BEGIN, "| to reproduce | command, then plot | time on 2 threads |", "|---|---|---|"]
    for scene, what, long in SCENES:
        cmd = ("`folia run data/scenes/%s.ini -o %s.h5`, then `folia plot %s.h5`" % (scene, scene, scene))
        t = about(times.get(scene))
        when = t if t else "not timed yet (`scripts/figure-times.py --run %s`)" % scene
        rows.append("| %s | %s | %s |" % (what, cmd, when))
    day = max((e["date"] for e in times.values()), default="-")
    rows.append("")
    rows.append("Measured by `/usr/bin/python3 scripts/figure-times.py --run` (folia %s, last on %s; the load "
                "average at each start is in data/figure-times.json)." %
                (max((e["folia"] for e in times.values()), default="-"), day))
    rows.append(END)
    return "\n".join(rows)


def readme_with(text, times):
    if BEGIN not in text or END not in text:
        sys.exit("figure-times.py: README.md has no figure-times markers")
    a, rest = text.split(BEGIN, 1)
    _, b = rest.split(END, 1)
    return a + table(times) + b


def scene_with(text, entry):
    """The scene file with its '; Time:' line (after the header comment) set from entry."""
    lines = [line for line in text.split("\n") if not line.startswith("; Time:")]
    t = about(entry)
    line = "; Time: %s on 2 threads (data/figure-times.json)." % t if t else \
        "; Time: not timed yet (scripts/figure-times.py --run)."
    i = 0
    while i < len(lines) and lines[i].startswith(";"):
        i += 1
    return "\n".join(lines[:i] + [line] + lines[i:])


def outputs(times):
    out = {README: readme_with(open(README).read(), times)}
    for scene, _, _ in SCENES:
        path = os.path.join(ROOT, "data", "scenes", scene + ".ini")
        out[path] = scene_with(open(path).read(), times.get(scene))
    return out


def run(scenes, times, keep):
    folia = os.path.join(ROOT, "build", "src", "folia")
    if not os.access(folia, os.X_OK):
        sys.exit("figure-times.py: %s not built (scripts/build.sh)" % folia)
    out = subprocess.run([folia, "--version"], capture_output=True, text=True).stdout
    version = next((w for w in out.split() if w[:1].isdigit() and w.count(".") == 2), "?")
    with tempfile.TemporaryDirectory(prefix="folia-times-") as tmp:
        work = keep or tmp
        os.makedirs(work, exist_ok=True)
        for scene in scenes:
            out = os.path.join(work, scene + ".h5")
            load = os.getloadavg()[0]
            t0 = time.time()
            with open(os.path.join(work, scene + ".log"), "w") as log:
                subprocess.run([folia, "run", os.path.join(ROOT, "data", "scenes", scene + ".ini"), "-o", out,
                                "--threads", "2"] + ([] if keep else ["--quiet"]), check=True,
                               stdout=subprocess.DEVNULL, stderr=log)
            t1 = time.time()
            subprocess.run([folia, "plot", out, "-o", os.path.join(work, scene + "-figures"), "--formats", "png"],
                           check=True, stdout=subprocess.DEVNULL)
            t2 = time.time()
            times[scene] = {"run_seconds": round(t1 - t0, 2), "plot_seconds": round(t2 - t1, 2),
                            "load_at_start": round(load, 2), "folia": version,
                            "date": datetime.date.today().isoformat()}
            print("figure-times.py: %s: run %.1f s, plot %.1f s (load %.1f)" % (scene, t1 - t0, t2 - t1, load))
            with open(JSON, "w") as f:
                json.dump(times, f, indent=1, sort_keys=True)
                f.write("\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", nargs="*", metavar="SCENE")
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--keep", metavar="DIR")
    a = ap.parse_args()
    times = load()
    known = [s for s, _, _ in SCENES]
    if a.run is not None:
        for s in a.run:
            if s not in known:
                sys.exit("figure-times.py: unknown scene '%s' (one of %s)" % (s, ", ".join(known)))
        run(a.run or [s for s, _, long in SCENES if not long], times, a.keep)
    stale = []
    for path, text in outputs(times).items():
        if open(path).read() != text:
            if a.check:
                stale.append(os.path.relpath(path, ROOT))
            else:
                with open(path, "w") as f:
                    f.write(text)
    if stale:
        sys.exit("figure-times.py: stale against data/figure-times.json (run scripts/figure-times.py): " +
                 ", ".join(stale))


if __name__ == "__main__":
    main()
