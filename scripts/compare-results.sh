#!/bin/sh
# compare-results.sh: run every scene in data/scenes with two folia binaries and check that
# the result files agree bit for bit, provenance attributes aside (date, command_line,
# wall_seconds, folia_version, git_revision, scene_path on the root group).  For refactors
# that must change no result.
#
#   scripts/compare-results.sh OLD_FOLIA NEW_FOLIA [WORKDIR]
#   scripts/compare-results.sh --files A.h5 B.h5     two result files (say one process's and
#                                                    an mpirun's): the same test, exit 0 if equal
#
# The provenance attributes are date, command_line, wall_seconds, folia_version,
# git_revision, scene_path (the scenes of another checkout), threads and mpi_ranks; every
# other attribute and every dataset must agree bit for bit.
#
# Big scenes are shortened with --set (the same overrides for both binaries); both runs use
# --threads 2 and the scene's seed.  With REUSE_OLD=1 the old results already in WORKDIR/old
# are kept (run the old binary once, compare several new ones).  Exit status 0 when every
# scene agrees, 1 otherwise.
set -eu

overrides() {
    case $1 in
    large-clone) echo "--set cells.stop_cells=2000 --set output.checkpoint_minutes=0" ;;
    fig6-growth-tensor | fig7-anisotropy) echo "--set cells.clones=20" ;;
    fig9-curved-3d) echo "--set cells.kappa=16 --set tissue.nx=6 --set tissue.ns=6" ;; # 23 min at 16/2/16; kappa = 0 ties on 6/2/6
    *) echo "" ;;
    esac
}

# Root attributes other than the invocation's, one h5dump block each, in a fixed order.
root_attrs() {
    for a in $(h5dump -A -H "$1" | sed -n 's/^   ATTRIBUTE "\(.*\)" {$/\1/p'); do
        case $a in
        date | command_line | wall_seconds | folia_version | git_revision | scene_path | threads | mpi_ranks) ;;
        *) h5dump -a "/$a" "$1" | tail -n +2 ;;
        esac
    done
}

# Two result files: "" when they agree, else what differs.
compare_files() {
    a=$1
    b=$2
    # /tissue/seconds: the wall time of each tissue point, as the root's wall_seconds
    if ! h5diff -q --exclude-attribute / --exclude-path /tissue/seconds "$a" "$b" >/dev/null 2>&1; then
        echo "DIFFERENT datasets or group attributes (h5diff -r --exclude-attribute / $a $b)"
    elif [ "$(root_attrs "$a")" != "$(root_attrs "$b")" ]; then
        echo "DIFFERENT root attributes"
    elif [ -f "${a%.h5}.xmf" ] &&
        ! sed "s|$(basename "$b")|$(basename "$a")|g" "${b%.h5}.xmf" | cmp -s "${a%.h5}.xmf" -; then
        echo "DIFFERENT XDMF sidecar"
    fi
}

if [ "$1" = --files ]; then
    d=$(compare_files "$2" "$3")
    [ -z "$d" ] && echo "identical: $2 $3" && exit 0
    echo "$2 $3: $d"
    exit 1
fi

old=$1
new=$2
work=${3:-/tmp/folia-compare}
scenes=$(cd "$(dirname "$0")/../data/scenes" && pwd)
mkdir -p "$work/old" "$work/new"
status=0
for f in "$scenes"/*.ini; do
    name=$(basename "$f" .ini)
    for side in old new; do
        bin=$old
        [ $side = new ] && bin=$new
        [ $side = old ] && [ "${REUSE_OLD:-0}" = 1 ] && [ -f "$work/old/$name.h5" ] && continue
        # shellcheck disable=SC2046
        (cd "$work/$side" && "$bin" run "$f" -o "$name.h5" --threads 2 --quiet $(overrides "$name") \
            >"$name.log" 2>&1) || { echo "$name: $side run failed (see $work/$side/$name.log)"; status=1; continue 2; }
    done
    a=$work/old/$name.h5
    b=$work/new/$name.h5
    d=$(compare_files "$a" "$b")
    if [ -n "$d" ]; then
        echo "$name: $d"
        status=1
    else
        echo "$name: identical (datasets, attributes$( [ -f "${a%.h5}.xmf" ] && echo ", XDMF"))"
    fi
done
exit $status
