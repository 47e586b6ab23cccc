#!/usr/bin/env python3
"""The layering of src/ (doc/code.md, "The layers"), checked on the sources and the objects.

    tests/test_layers.py SOURCE_DIR BUILD_DIR

The layers are the folders of src/ in the order of `layers = [...]` in src/meson.build; a
public header include/folia/NAME.h belongs to the layer whose meson.build installs it
(folia_headers).  Fails, naming file and line or symbol, when
  1. a file of src/LAYER includes a header of a later layer, a header by a path that is not
     LAYER/NAME.h or folia/NAME.h from src/ or include/, or a header that does not exist;
  2. a public header includes anything but earlier or same-layer public headers;
  3. an object of the library uses a symbol defined in an object of a later layer, or the
     objects' use graph has a cycle (within a layer too);
  4. the command (src/cli) includes an internal header, or calls a library function that
     libfolia.so does not export;
  5. libfolia.so exports a function that no public header declares, or a public header
     declares a function (FOL_API) that libfolia.so does not export;
  6. a header in include/folia is installed by no layer, or by two.
Needs nm (binutils)."""
import glob
import os
import re
import subprocess
import sys

src_dir, build = sys.argv[1], sys.argv[2]
errors = []


def fail(msg):
    errors.append(msg)


def rel(path):
    return os.path.relpath(path, src_dir)


# ---- the layers and their public headers -------------------------------------------------
top = open(os.path.join(src_dir, 'src', 'meson.build')).read()
m = re.search(r"^layers = \[([^\]]*)\]", top, re.M)
if not m:
    sys.exit("test_layers: no `layers = [...]` in src/meson.build")
layers = re.findall(r"'([a-z_]+)'", m.group(1))
rank = {name: i for i, name in enumerate(layers)}
public = {}  # NAME.h -> layer
for layer in layers:
    text = open(os.path.join(src_dir, 'src', layer, 'meson.build')).read()
    for h in re.findall(r"include/folia/([a-z_0-9]+\.h)", text):
        if h in public:
            fail("include/folia/%s is installed by src/%s and src/%s" % (h, public[h], layer))
        public[h] = layer
for path in sorted(glob.glob(os.path.join(src_dir, 'include', 'folia', '*.h'))):
    if os.path.basename(path) not in public:
        fail("%s: installed by no layer (list it in folia_headers of its layer's meson.build)" % rel(path))
folders = sorted(d for d in os.listdir(os.path.join(src_dir, 'src'))
                 if os.path.isdir(os.path.join(src_dir, 'src', d)))
for d in folders:
    if d not in rank and d != 'cli':
        fail("src/%s: a folder that is not a layer of src/meson.build" % d)
if len(public) < 5 or len(layers) < 3:
    fail("found only %d layers and %d public headers: is the layout parsed?" % (len(layers), len(public)))

# ---- 1, 2, 4: include lines ---------------------------------------------------------------
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')


def includes(path):
    with open(path) as f:
        for no, line in enumerate(f, 1):
            m = INCLUDE.match(line)
            if m:
                yield no, m.group(1)


for layer in layers:
    for path in sorted(glob.glob(os.path.join(src_dir, 'src', layer, '*.[ch]'))):
        for no, inc in includes(path):
            where = "%s:%d" % (rel(path), no)
            parts = inc.split('/')
            if inc == 'folia_config.h':
                continue
            if len(parts) != 2:
                fail('%s: #include "%s": headers are LAYER/NAME.h or folia/NAME.h' % (where, inc))
                continue
            lay, name = parts
            if lay == 'folia':
                if name not in public:
                    fail('%s: #include "%s": no such public header' % (where, inc))
                elif rank[public[name]] > rank[layer]:
                    fail('%s: #include "%s": a header of the later layer %s' % (where, inc, public[name]))
            elif lay in rank:
                if not os.path.exists(os.path.join(src_dir, 'src', lay, name)):
                    fail('%s: #include "%s": no such file' % (where, inc))
                elif rank[lay] > rank[layer]:
                    fail('%s: #include "%s": a header of the later layer %s' % (where, inc, lay))
            else:
                fail('%s: #include "%s": %s is not a layer' % (where, inc, lay))
for name, layer in sorted(public.items()):
    path = os.path.join(src_dir, 'include', 'folia', name)
    for no, inc in includes(path):
        where = "%s:%d" % (rel(path), no)
        parts = inc.split('/')
        if len(parts) != 2 or parts[0] != 'folia' or parts[1] not in public:
            fail('%s: #include "%s": a public header includes public headers only' % (where, inc))
        elif rank[public[parts[1]]] > rank[layer]:
            fail('%s: #include "%s": a header of the later layer %s' % (where, inc, public[parts[1]]))
cli_files = sorted(glob.glob(os.path.join(src_dir, 'src', 'cli', '*.[ch]')))
for path in cli_files:
    for no, inc in includes(path):
        ok = inc in ('cli.h', 'folia_config.h') or (inc.startswith('folia/') and inc[6:] in public)
        if not ok:
            fail('%s:%d: #include "%s": the command uses the public API (folia/NAME.h) only'
                 % (rel(path), no, inc))


# ---- 3: symbols of the library's objects --------------------------------------------------
def nm(args):
    out = subprocess.run(['nm'] + args, capture_output=True, text=True)
    if out.returncode:
        sys.exit("test_layers: nm %s: %s" % (' '.join(args), out.stderr.strip()))
    return out.stdout


archive = os.path.join(build, 'src', 'libfolia.a')
defs, uses, member = {}, {}, None
for line in nm([archive]).splitlines():
    if line.endswith('.o:'):
        member = line[:-1]
        defs[member], uses[member] = set(), set()
        continue
    f = line.split()
    if member and len(f) == 3 and f[1] in 'TDBRCV':
        defs[member].add(f[2])
    elif member and len(f) == 2 and f[0] == 'U':
        uses[member].add(f[1])


def layer_of(obj):  # meson names the object of src/LAYER/NAME.c "LAYER_NAME.c.o"
    for lay in sorted(layers, key=len, reverse=True):
        if obj.startswith(lay + '_'):
            return lay
    return None


owner = {}
for obj, names in defs.items():
    if layer_of(obj) is None:
        fail("%s: an object of no layer in libfolia.a" % obj)
    for s in names:
        owner[s] = obj
if len(defs) < 10:
    fail("libfolia.a has only %d objects: is the build there?" % len(defs))
edges = {obj: set() for obj in defs}
for obj, names in uses.items():
    for s in sorted(names):
        d = owner.get(s)
        if d is None or d == obj:
            continue
        edges[obj].add(d)
        lo, ld = layer_of(obj), layer_of(d)
        if lo and ld and rank[ld] > rank[lo]:
            fail("%s (layer %s) uses %s of %s (the later layer %s)" % (obj, lo, s, d, ld))
# cycles: depth-first search over the use graph
state, stack = {}, []


def visit(v):
    state[v] = 1
    stack.append(v)
    for w in sorted(edges[v]):
        if state.get(w) == 1:
            fail("a cycle of uses: %s" % ' -> '.join(stack[stack.index(w):] + [w]))
        elif w not in state:
            visit(w)
    stack.pop()
    state[v] = 2


for v in sorted(edges):
    if v not in state:
        visit(v)

# ---- 4, 5: what the shared library exports and what the command calls ---------------------
shared = os.path.join(build, 'src', 'libfolia.so')
exported = set()
for line in nm(['-D', '--defined-only', shared]).splitlines():
    f = line.split()
    if len(f) == 3 and f[1] == 'T':
        exported.add(f[2])
declared = set()
for name in public:
    text = open(os.path.join(src_dir, 'include', 'folia', name)).read()
    declared |= set(re.findall(r"^FOL_API [^;{]*?\b(fol_[A-Za-z0-9_]+)\(", text, re.M))
for s in sorted(exported - declared):
    fail("libfolia.so exports %s, which no public header declares FOL_API" % s)
for s in sorted(declared - exported):
    fail("include/folia declares %s FOL_API, but libfolia.so does not export it" % s)
cli_objs = sorted(glob.glob(os.path.join(build, 'src', 'folia.p', '*.o')))
if not cli_objs:
    fail("no objects of the command under %s/src/folia.p" % build)
for obj in cli_objs:
    for line in nm([obj]).splitlines():
        f = line.split()
        if len(f) == 2 and f[0] == 'U' and f[1] in owner and f[1] not in exported:
            fail("%s calls %s of %s, which libfolia.so does not export"
                 % (os.path.basename(obj), f[1], owner[f[1]]))

if errors:
    print("test_layers: %d problem(s):" % len(errors))
    for e in errors:
        print("  " + e)
    sys.exit(1)
print("test_layers: %d layers (%s), %d public headers, %d objects, %d exported functions: ok"
      % (len(layers), ' < '.join(layers), len(public), len(defs), len(exported)))
