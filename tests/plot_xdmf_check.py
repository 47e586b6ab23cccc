#!/usr/bin/python3
"""Read a folia XDMF sidecar with meshio (an independent XDMF reader) and check that every
frame's positions and cell attributes equal the HDF5 frames exactly (compared with h5py).

usage: plot_xdmf_check.py OUT.xmf OUT.h5 [--strict]

meshio's TimeSeriesReader reads one temporal collection per file (the last one in the
Domain), takes the mesh (Topology with a DataItem, and Geometry) from the first grid of
the collection, and per step returns only the Attributes.  So:
  * every temporal collection (one per kappa and clone) is checked on its own: the
    collection is copied verbatim into a one-collection XDMF next to OUT.h5;
  * the per-step positions must be readable as a point attribute named "position"
    (a Vector Attribute pointing at the frame's position dataset), and the Topology
    needs a connectivity DataItem.
If the sidecar lacks those, the copy is patched (reported on stderr as "patched: ...")
unless --strict, which fails instead.  Prints "frames N hdf5_frames M" and exits 0 when
every value matched, 1 on any mismatch or read error.
"""
import copy
import os
import sys
import tempfile
import xml.etree.ElementTree as ET

import h5py
import meshio
import numpy as np


def frame_paths(grid):
    """h5 dataset path of the Geometry of a step grid."""
    geo = grid.find("Geometry")
    item = geo.find("DataItem")
    return item.text.strip().split(":", 1)


def patch_step(grid, notes):
    topo = grid.find("Topology")
    n = int(topo.get("NumberOfElements"))
    if topo.find("DataItem") is None:
        di = ET.SubElement(topo, "DataItem", Dimensions="%d 1" % n, NumberType="Int", Precision="8",
                           Format="XML")
        di.text = " ".join(str(i) for i in range(n))
        notes.add("Topology without a connectivity DataItem (added 0..N-1 inline)")
    names = [a.get("Name") for a in grid.findall("Attribute")]
    if "position" not in names:
        h5file, h5path = frame_paths(grid)
        at = ET.SubElement(grid, "Attribute", Name="position", AttributeType="Vector", Center="Node")
        di = ET.SubElement(at, "DataItem", Dimensions="%d 3" % n, NumberType="Float", Precision="8",
                           Format="HDF")
        di.text = "%s:%s" % (h5file, h5path)
        notes.add("no per-step 'position' Vector Attribute (added, pointing at the Geometry dataset)")


def main(argv):
    strict = "--strict" in argv
    args = [a for a in argv if a != "--strict"]
    if len(args) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    xmf, h5 = args
    tree = ET.parse(xmf)
    root = tree.getroot()
    domain = root.find("Domain")
    collections = [g for g in domain.findall("Grid") if g.get("GridType") == "Collection"]
    if not collections:
        print("no temporal collection in %s" % xmf, file=sys.stderr)
        return 1
    f = h5py.File(h5, "r")
    hdf5_frames = []
    f.visititems(lambda name, obj: hdf5_frames.append(name)
                 if isinstance(obj, h5py.Group) and "/frames/clone_" in "/" + name else None)
    notes = set()
    checked = 0
    errors = []
    tmpdir = os.path.dirname(os.path.abspath(h5))  # relative HDF paths resolve against the XDMF's dir
    for coll in collections:
        c = copy.deepcopy(coll)
        steps = [g for g in c.findall("Grid")]
        missing = any(s.find("Topology").find("DataItem") is None for s in steps) or \
            any("position" not in [a.get("Name") for a in s.findall("Attribute")] for s in steps)
        if missing:
            if strict:
                print("strict: %s: collection %s needs patching" % (xmf, coll.get("Name")), file=sys.stderr)
                return 1
            for s in steps:
                patch_step(s, notes)
        doc = ET.Element("Xdmf", Version=root.get("Version", "3.0"))
        dom = ET.SubElement(doc, "Domain")
        dom.append(c)
        fd, one = tempfile.mkstemp(suffix=".xmf", dir=tmpdir)
        os.close(fd)
        try:
            ET.ElementTree(doc).write(one)
            with meshio.xdmf.TimeSeriesReader(one) as r:
                points, cells = r.read_points_cells()
                first = frame_paths(steps[0])[1]
                if not (points.dtype == f[first].dtype and np.array_equal(points, f[first][()])):
                    errors.append("%s: mesh points differ from %s" % (coll.get("Name"), first))
                for k in range(r.num_steps):
                    t, pd, _ = r.read_data(k)
                    grp = f[frame_paths(steps[k])[1].rsplit("/", 1)[0]]
                    if t != float(grp.attrs["step"]):
                        errors.append("%s: time %g != step %d" % (grp.name, t, grp.attrs["step"]))
                    for name in ("position", "radius", "g", "label", "fiducial", "id"):
                        if name not in pd:
                            errors.append("%s: meshio returned no %s" % (grp.name, name))
                            continue
                        a, b = pd[name], grp[name][()]
                        if a.dtype != b.dtype or a.shape != b.shape or not np.array_equal(a, b):
                            errors.append("%s/%s: meshio %s%s != hdf5 %s%s" % (grp.name, name, a.dtype, a.shape,
                                                                              b.dtype, b.shape))
                    checked += 1
        except Exception as e:  # meshio.ReadError and friends: report, fail
            errors.append("%s: meshio cannot read collection %s: %s: %s" % (xmf, coll.get("Name"),
                                                                          type(e).__name__, e))
        finally:
            os.unlink(one)
    for n in sorted(notes):
        print("patched: %s" % n, file=sys.stderr)
    for e in errors[:20]:
        print("mismatch: %s" % e, file=sys.stderr)
    print("frames %d hdf5_frames %d collections %d" % (checked, len(hdf5_frames), len(collections)))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
