#!/bin/sh
# The cells stage over MPI ranks against threads (issue 22): each scene on 1 rank x 1
# thread, 2 ranks x 1 thread and 1 rank x 2 threads, one JSON line per run (wall time from
# the result's wall_seconds, from MPI's start to the file; command_s the whole command with
# mpirun's launch; rank 0's time in MPI calls and waiting for the other ranks at
# the end, from the run's "ranks:" line), then the speedups; the three result files are
# compared bit for bit (scripts/compare-results.sh --files).  Asserts no time.
#
#   bench/bench_mpi.sh [fig6|big|all] [WORKDIR]      (default all, /tmp/folia-bench-mpi)
#
# fig6: data/scenes/fig6-growth-tensor.ini with cells.clones = FIG6_CLONES (default 300 per
# kappa as in the scene: 1 800 clones of 27 -> 54 cells).  big: 20 clones of a 3x3x3
# block grown to 2 000 cells at kappa = 4.  As root, OpenMPI needs OMPI_ALLOW_RUN_AS_ROOT=1
# and OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
folia=${FOLIA:-$root/build/src/folia}
which=${1:-all}
work=${2:-/tmp/folia-bench-mpi}
mkdir -p "$work"
cd "$work"
cat >big.ini <<'INI'
[scene]
name = big
stages = cells, fit
seed = 1
[cells]
initial = block
block_n = 3
kappa = 4
clones = 20
stop_cells = 2000
stop_factor = 0
[output]
final_frame = true
INI

# run NAME LAYOUT RANKS THREADS SCENE [--set ...]: one JSON line; the wall time in $wall
run() {
    name=$1 layout=$2 np=$3 nt=$4
    shift 4
    out=$name-$layout.h5
    t0=$(date +%s.%N)
    if [ "$np" = 1 ]; then
        "$folia" run "$@" -o "$out" --threads "$nt" >"$out.log" 2>&1
    else
        mpirun --oversubscribe -np "$np" -x OMP_NUM_THREADS="$nt" -x OMP_WAIT_POLICY=passive \
            "$folia" run "$@" -o "$out" >"$out.log" 2>&1
    fi
    cmd=$(echo "$(date +%s.%N) - $t0" | bc -l)
    wall=$(h5dump -a /wall_seconds "$out" | sed -n 's/^ *(0): *//p')
    line=$(grep '^ranks:' "$out.log" || true)
    mpi=$(echo "$line" | sed -n 's/.*rank 0: \([^ ]*\) s in MPI calls.*/\1/p')
    waited=$(echo "$line" | sed -n 's/.*), \([^ ]*\) s waiting.*/\1/p')
    peer=$(echo "$line" | sed -n 's/.*at most \([^ ]*\) s in MPI calls.*/\1/p')
    load=$(cut -d' ' -f1 /proc/loadavg)
    printf '{"bench": "mpi", "scene": "%s", "layout": "%s", "ranks": %s, "threads": %s, "wall_s": %s, "command_s": %.3f, "rank0_mpi_s": %s, "rank0_wait_s": %s, "others_mpi_s": %s, "load": %s}\n' \
        "$name" "$layout" "$np" "$nt" "$wall" "$cmd" "${mpi:-0}" "${waited:-0}" "${peer:-0}" "$load"
}

# bench NAME SCENE [--set ...]: the three layouts, the speedups, the files compared
bench() {
    name=$1
    shift
    OMP_WAIT_POLICY=passive run "$name" r1t1 1 1 "$@"
    w11=$wall
    run "$name" r2t1 2 1 "$@"
    w21=$wall
    OMP_WAIT_POLICY=passive run "$name" r1t2 1 2 "$@"
    w12=$wall
    same=true
    "$root/scripts/compare-results.sh" --files "$name-r1t1.h5" "$name-r2t1.h5" >/dev/null || same=false
    "$root/scripts/compare-results.sh" --files "$name-r1t1.h5" "$name-r1t2.h5" >/dev/null || same=false
    printf '{"bench": "mpi", "scene": "%s", "speedup_2_ranks": %.3f, "speedup_2_threads": %.3f, "identical": %s}\n' \
        "$name" "$(echo "$w11 / $w21" | bc -l)" "$(echo "$w11 / $w12" | bc -l)" "$same"
}

case $which in fig6 | all) bench fig6 "$root/data/scenes/fig6-growth-tensor.ini" --set cells.clones="${FIG6_CLONES:-300}" ;; esac
case $which in big | all) bench big big.ini ;; esac
