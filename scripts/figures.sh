#!/bin/sh
# figures.sh: regenerates the README's figures (doc/figures/SCENE/STEM.png: the scene behind
# it and the name `folia plot` writes) from the current code:
# runs each scene behind a figure with ./build/src/folia (build it first: scripts/build.sh)
# and plots it with `folia plot`, so the figures never go stale.  About two minutes on
# 2 cores (fig9-curved's tissue stage is most of it).
#
#   scripts/figures.sh [WORKDIR]      (default /tmp/folia-figures; results kept there)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
folia=$root/build/src/folia
work=${1:-/tmp/folia-figures}
out=$root/doc/figures
[ -x "$folia" ] || { echo "figures.sh: $folia not built (run scripts/build.sh)" >&2; exit 1; }
mkdir -p "$work" "$out"

# scene -> the plot stems the README shows
figures() {
    case $1 in
    default) echo "fig6_growth_tensor fig8_onset fig3_synchrony relaxation" ;;
    fig4-division-planes) echo "fig4_division_planes" ;;
    fig5-clones) echo "fig5_clones" ;;
    fig8-onset | fig8-cases) echo "fig8_onset" ;;
    fig9-curved) echo "fig9d_postbuckling" ;;
    esac
}

for scene in default fig4-division-planes fig5-clones fig8-onset fig8-cases fig9-curved; do
    "$folia" run "$root/data/scenes/$scene.ini" -o "$work/$scene.h5" --threads 2 --quiet >/dev/null
    rm -rf "$work/$scene-figures"
    "$folia" plot "$work/$scene.h5" -o "$work/$scene-figures" --formats png >/dev/null
    mkdir -p "$out/$scene"
    for stem in $(figures "$scene"); do
        cp "$work/$scene-figures/$stem.png" "$out/$scene/$stem.png"
        echo "doc/figures/$scene/$stem.png  (data/scenes/$scene.ini)"
    done
done
