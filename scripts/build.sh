#!/bin/sh
# Configures (once) and builds folia in ./build.  FOLIA_WERROR=1 turns warnings into errors.
set -eu
cd "$(dirname "$0")/.."
werror=false
[ "${FOLIA_WERROR:-0}" = 1 ] && werror=true
if [ -f build/build.ninja ]; then
    meson configure build -Dwerror=$werror >/dev/null
else
    meson setup build --buildtype=release -Dwerror=$werror >/dev/null
fi
ninja -C build >build/ninja.log 2>&1 || { cat build/ninja.log >&2; exit 1; } # quiet unless it fails
