#!/bin/sh
# The installed library as a user sees it: `meson install` into a scratch DESTDIR, then a
# program of its own (tests/install/client.c) compiled with that prefix's pkg-config file
# against libfolia.so, and run.  Fails when a header it includes is not installed, when a
# function it calls is not exported (the library is built -fvisibility=hidden), or when
# the program's own checks fail.
#
#   tests/test_install.sh BUILD_DIR SOURCE_DIR
set -eu
build=$1
src=$2
dest=$(mktemp -d "${TMPDIR:-/tmp}/folia-install.XXXXXX")
trap 'rm -rf "$dest"' EXIT
meson install -C "$build" --no-rebuild --quiet --destdir "$dest" >"$dest/install.log" 2>&1 ||
    { cat "$dest/install.log" >&2; exit 1; }
pc=$(find "$dest" -name folia.pc | head -n 1)
[ -n "$pc" ] || { echo "test_install: no folia.pc under $dest" >&2; exit 1; }
libdir=$(dirname "$(dirname "$pc")")
export PKG_CONFIG_PATH="$(dirname "$pc")"
export PKG_CONFIG_SYSROOT_DIR="$dest"
# a library built with sanitizers (scripts/sanitize.sh) needs their runtime in the client too
san=$(meson introspect --buildoptions "$build" |
    python3 -c 'import json, sys; print({o["name"]: o["value"] for o in json.load(sys.stdin)}["b_sanitize"])')
sanflags=""
[ "$san" = none ] || sanflags="-fsanitize=$san"
# shellcheck disable=SC2046,SC2086
${CC:-cc} -std=c17 -Wall -Werror $sanflags -o "$dest/client" "$src/tests/install/client.c" \
    $(pkg-config --cflags folia) $(pkg-config --libs folia) -lm
# the installed library, not the build tree's (the build tree has no rpath into DESTDIR)
LD_LIBRARY_PATH="$libdir" "$dest/client"
# and it really came from there
LD_LIBRARY_PATH="$libdir" ldd "$dest/client" | grep -q "$libdir/libfolia.so" ||
    { echo "test_install: the client did not load $libdir/libfolia.so" >&2; exit 1; }
