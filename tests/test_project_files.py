#!/usr/bin/env python3
"""The project's files agree with meson.build: LICENSE is the license meson.build names and
states what linking GSL means for the binaries; CITATION.cff cites this version and the
paper (doi 10.1039/c8sm02231c); CHANGELOG.md has a section for every version up to this
one; the README points to all three; doc/figures holds folia plot's figures as
SCENE/STEM.png, each shown, and the README's scene table names them; the README's figure
times and the scenes' "; Time:" lines are those of data/figure-times.json.

    test_project_files.py SOURCE_ROOT
"""
import re
import sys

import yaml

root = sys.argv[1]
failures = []


def check(ok, what):
    if not ok:
        failures.append(what)


def text(name):
    try:
        with open("%s/%s" % (root, name), encoding="utf-8") as f:
            return f.read()
    except OSError as e:
        failures.append("%s: %s" % (name, e))
        return ""


meson = text("meson.build")
version = re.search(r"version\s*:\s*'([0-9.]+)'", meson).group(1)
license_ = re.search(r"license\s*:\s*'([^']+)'", meson).group(1)

lic = text("LICENSE")
check(lic.startswith("%s License" % license_), "LICENSE is not the %s license meson.build names" % license_)
if re.search(r"dependency\('gsl'\)", meson):  # a GPL library linked: the binaries are GPL
    check("GSL" in lic and "GPL-3.0-or-later" in lic, "LICENSE does not say the binaries linking GSL are GPL-3.0-or-later")

cff = yaml.safe_load(text("CITATION.cff") or "{}")
check(str(cff.get("version")) == version, "CITATION.cff version %s, meson.build %s" % (cff.get("version"), version))
check(cff.get("license") == license_, "CITATION.cff license %s, meson.build %s" % (cff.get("license"), license_))
pref = cff.get("preferred-citation", {})
check(pref.get("doi") == "10.1039/c8sm02231c" and pref.get("year") == 2019 and "Lejeune" in str(pref.get("authors")),
      "CITATION.cff's preferred citation is not Lejeune et al., Soft Matter 2019 (doi 10.1039/c8sm02231c)")

log = text("CHANGELOG.md")
major, minor, _ = (int(x) for x in version.split("."))
for m in range(1, minor + 1):
    v = "%d.%d.0" % (major, m)
    section = re.search(r"^## %s\n(.*?)(?=^## |\Z)" % re.escape(v), log, re.S | re.M)
    check(section is not None, "CHANGELOG.md has no section '## %s'" % v)
    if section and m > 1:  # each later version says what changed in results and in formats
        body = section.group(1)
        check("Results:" in body and "Formats:" in body, "CHANGELOG.md's %s does not say Results: and Formats:" % v)

readme = text("README.md")
for name in ("LICENSE", "CITATION.cff", "CHANGELOG.md"):
    check(name in readme, "README.md does not mention %s" % name)

# doc/figures: folia plot's figures as SCENE/STEM.png (a scene of data/scenes, a name folia
# plot writes), each shown by the README or a doc, every image link there to a file
import glob
import os

stems = set(re.findall(r'w\.save\(fig, "(\w+)"\)', text("python/folia_plot.py")))
docs = readme + "".join(text(os.path.relpath(p, root)) for p in glob.glob("%s/doc/*.md" % root))
for path in sorted(glob.glob("%s/doc/figures/*/*" % root)):
    scene, name = path.split("/")[-2:]
    stem, ext = os.path.splitext(name)
    check(os.path.isfile("%s/data/scenes/%s.ini" % (root, scene)), "doc/figures/%s: no scene %s.ini" % (scene, scene))
    check(ext == ".png" and stem in stems, "doc/figures/%s/%s: not a name folia plot writes (%s)" % (scene, name, sorted(stems)))
    check("figures/%s/%s" % (scene, name) in docs, "doc/figures/%s/%s is shown nowhere" % (scene, name))
# beside them only the benchmarks' figures (python/plot_tradeoff.py, python/plot_scaling.py)
for name in glob.glob("%s/doc/figures/*.png" % root):
    check(os.path.basename(name) in ("tradeoff.png", "scaling.png"), "%s: folia plot's figures go in doc/figures/SCENE/" % name)
for link in re.findall(r"\]\((doc/figures/[^)]+)\)", readme):
    check(os.path.isfile("%s/%s" % (root, link)), "README.md shows %s, which does not exist" % link)
# the scene table's figure column names every figure the README shows from that scene
for scene, col in re.findall(r"^\| `data/scenes/([\w-]+)\.ini` \| ([^|]*) \|", readme, re.M):
    shown = {int(m) for m in re.findall(r"fig(\d+)", " ".join(glob.glob("%s/doc/figures/%s/*.png" % (root, scene))))}
    said = {int(m) for m in re.findall(r"\d+", col)}
    check(shown <= said, "README's scene table: %s.ini draws Figs %s, its row says '%s'" % (scene, sorted(shown), col.strip()))

# the figure times: the README's table and the scenes' "; Time:" lines are data/figure-times.json's
import subprocess
r = subprocess.run([sys.executable, "%s/scripts/figure-times.py" % root, "--check"], capture_output=True, text=True)
check(r.returncode == 0, "figure times: %s" % (r.stderr.strip() or r.stdout.strip()))

for f in failures:
    print("FAIL:", f)
sys.exit(1 if failures else 0)
