#!/bin/sh
# Fuzzes every input folia reads, with libFuzzer (clang) under ASan + UBSan.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]     (default: 60 s each, all targets)
#
# Targets (fuzz/README.md): scene (scene parser + --set overrides), h5 (result and
# checkpoint files: folia info, --resume), sim (the clone state blob of a checkpoint).
# Builds into build-fuzz/ (FOLIA_FUZZ_BUILD to change), replays fuzz/regressions/, then
# runs each target for SECONDS on fuzz/corpus/ plus freshly generated binary seeds.
# Fails (exit 1) on any crash, hang (> 10 s per input), leak, out-of-memory or sanitizer
# report; the reproducer is left in build-fuzz/artifacts/.  One line per target reports
# the executions.  FOLIA_FUZZ_FLAGS adds libFuzzer flags (e.g. -detect_leaks=0 to look past
# a known leak).  Needs clang and libclang-rt-14-dev (scripts/install-deps.sh).  Built without
# the tissue stage and MPI (PETSc and OpenMPI under libFuzzer are out of scope: the inputs are
# scenes and files; the fuzzers link libfolia.a without MPI's libraries).
set -eu
cd "$(dirname "$0")/.."
SECS=${1:-60}
[ $# -gt 0 ] && shift
TARGETS=${*:-scene h5 sim}   # h5raw: opt-in, see fuzz/README.md
B=${FOLIA_FUZZ_BUILD:-build-fuzz}
CC=${FOLIA_FUZZ_CC:-clang}
SAN="-fsanitize=address,undefined -fno-sanitize-recover=all"

if ! command -v "$CC" >/dev/null 2>&1; then
    echo "fuzz.sh: $CC not found (Debian: apt-get install clang libclang-rt-14-dev)" >&2
    exit 1
fi
if [ ! -f "$B/build.ninja" ]; then
    CC="$CC" meson setup "$B" --buildtype=debugoptimized -Ddefault_library=static \
        -Db_sanitize=address,undefined -Db_lundef=false -Dtissue=disabled -Dmpi=disabled \
        -Dc_args="-fsanitize=fuzzer-no-link -fno-sanitize-recover=all" >"$B.setup.log" 2>&1 ||
        { cat "$B.setup.log" >&2; exit 1; }
fi
nice -n 10 ninja -C "$B" src/libfolia.a >"$B.ninja.log" 2>&1 || { tail -30 "$B.ninja.log" >&2; exit 1; }
LIBS="$(pkg-config --libs hdf5 lapacke openblas inih) -lgsl -lm"
H5INC=$(pkg-config --cflags hdf5)
for t in mkseeds fuzz_scene fuzz_h5 fuzz_sim fuzz_h5raw; do
    case $t in mkseeds) FZ="" ;; *) FZ="-fsanitize=fuzzer" ;; esac
    src=fuzz/$t.c exe=$B/$t
    if [ ! -x "$exe" ] || [ "$src" -nt "$exe" ] || [ "$B/src/libfolia.a" -nt "$exe" ]; then
        # shellcheck disable=SC2086
        nice -n 10 "$CC" -std=c17 -D_DEFAULT_SOURCE -g -O1 -fopenmp $FZ $SAN -Iinclude -I"$B" $H5INC \
            "$src" "$B/src/libfolia.a" $LIBS -o "$exe"
    fi
done

export ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:detect_leaks=1:allocator_may_return_null=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=$PWD/fuzz/lsan.supp:print_suppressions=0"
# scratch files of fuzz_h5 (and the fsync of the XDMF sidecar) on tmpfs when there is one
SCRATCH_ROOT=/tmp
[ -d /dev/shm ] && [ -w /dev/shm ] && SCRATCH_ROOT=/dev/shm
TMPDIR=$(mktemp -d "$SCRATCH_ROOT/folia-fuzz.XXXXXX")
export TMPDIR
trap 'rm -rf "$TMPDIR"' EXIT INT TERM
export OMP_NUM_THREADS=1
SEEDS=$B/seeds
rm -rf "$SEEDS" && mkdir -p "$SEEDS/scene" "$SEEDS/h5" "$SEEDS/sim" "$SEEDS/h5raw"
( cd "$SEEDS" && "$OLDPWD/$B/mkseeds" . ) >/dev/null
mkdir -p "$B/artifacts"
status=0
for t in $TARGETS; do
    exe=$B/fuzz_$t
    [ -x "$exe" ] || { echo "fuzz.sh: unknown target '$t'" >&2; exit 2; }
    dict=""
    [ -f "fuzz/$t.dict" ] && dict="-dict=fuzz/$t.dict"
    log=$B/fuzz_$t.log
    # 1. replay the regression inputs (each once)
    regs=$(find "fuzz/regressions/$t" -type f ! -name '*.md' 2>/dev/null | sort)
    if [ -n "$regs" ]; then
        # shellcheck disable=SC2086
        if ! "$exe" $regs >"$B/fuzz_$t.regressions.log" 2>&1; then
            echo "FAIL $t: a regression input fails (see $B/fuzz_$t.regressions.log)"
            status=1
        fi
    fi
    # 2. fuzz for SECS seconds; new inputs go to $B/corpus/$t, the seeds are read only
    mkdir -p "$B/corpus/$t"
    # shellcheck disable=SC2086
    if nice -n 10 "$exe" -max_total_time="$SECS" -timeout=10 -rss_limit_mb=2048 -max_len=200000 \
        -print_final_stats=1 -artifact_prefix="$B/artifacts/$t-" $dict ${FOLIA_FUZZ_FLAGS:-} \
        "$B/corpus/$t" "fuzz/corpus/$t" "$SEEDS/$t" >"$log" 2>&1; then
        res=ok
    else
        res=FAIL
        status=1
    fi
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
    cov=""
    if [ -z "$runs" ]; then # -fork=N mode: the last status line "#RUNS: cov: ... crash: a/b/c time: Ts"
        runs=$(grep -o '^#[0-9]*: cov' "$log" | tail -1 | tr -dc '0-9')
        rate=$(grep -o 'exec/s: [0-9]*' "$log" | tail -1 | tr -dc '0-9')
        crashes=$(grep -o 'oom/timeout/crash: [0-9/]*' "$log" | tail -1)
        [ -n "$crashes" ] && cov="${crashes}, "
    fi
    cov="${cov:-}$(grep -o 'cov: [0-9]*' "$log" | tail -1)"
    echo "$res $t: ${runs:-?} executions (${rate:-?}/s, limit $SECS s, $cov); log $log"
    [ $res = ok ] || grep -m1 -A3 -E 'ERROR|SUMMARY|fuzz_[a-z]*:' "$log" | sed 's/^/    /'
done
exit $status
