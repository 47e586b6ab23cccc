#!/bin/sh
# README command 1: install what is missing, build, run the default scene end to end.
set -eu
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/build.sh
./build/src/folia run data/scenes/default.ini -o default.h5 "$@"
