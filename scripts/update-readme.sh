#!/bin/sh
# Regenerates the scene reference in README.md from the parameter table (folia help scene).
set -eu
cd "$(dirname "$0")/.."
ref=$(./build/src/folia help scene)
awk -v ref="$ref" '
  /<!-- scene-reference:begin -->/ { print; print ref; skip = 1; next }
  /<!-- scene-reference:end -->/ { skip = 0 }
  !skip { print }' README.md > README.md.new
mv README.md.new README.md
