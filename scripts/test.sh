#!/bin/sh
# README command 2: install what is missing, build, run the whole test suite on 2 threads.
set -eu
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/build.sh
OMP_NUM_THREADS=2 meson test -C build --print-errorlogs "$@"
