#!/bin/sh
# Builds folia with AddressSanitizer + UndefinedBehaviorSanitizer into build-asan/ (or
# FOLIA_ASAN_BUILD) and runs the test suite under them with OMP_NUM_THREADS=2.  Any
# sanitizer report aborts the test that triggered it (halt_on_error), so the run fails.
#
#   scripts/sanitize.sh [SUITE...]     e.g. scripts/sanitize.sh faults validity
#
# About 6-7 minutes on 2 loaded cores; the slow suites under ASan are relax, sim and
# ensemble.  FOLIA_ASAN_SKIP="relax ensemble" skips suites by name to save time.
set -eu
cd "$(dirname "$0")/.."
B=${FOLIA_ASAN_BUILD:-build-asan}
if [ ! -f "$B/build.ninja" ]; then
    meson setup "$B" --buildtype=debugoptimized -Db_sanitize=address,undefined -Db_lundef=false \
        -Dc_args=-fno-sanitize-recover=all >"$B.setup.log" 2>&1 || { cat "$B.setup.log" >&2; exit 1; }
fi
ninja -C "$B" >/dev/null || ninja -C "$B"
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=$PWD/fuzz/lsan.supp:print_suppressions=0"
export OMP_NUM_THREADS=2

# OpenMPI (under PETSc) leaves allocations at exit that LeakSanitizer cannot attribute:
# they come from its plugins, unloaded before the check ("<unknown module>"), so no
# suppression can name them.  The tissue suite therefore runs with leak detection off
# (address and undefined-behaviour errors still abort it), and so do the tissue stage's,
# the curved domain's and the MPI ranks' (distribute: folia under mpirun, MPI_Init
# directly); every other suite with it on.
NOLEAK="tissue tissue_stage tissue_curved distribute"
if [ $# -eq 0 ]; then
    for t in $(meson test -C "$B" --list 2>/dev/null | grep -E '^[A-Za-z0-9_:.-]+$'); do
        case " ${FOLIA_ASAN_SKIP:-} " in *" $t "*) ;; *) set -- "$@" "$t" ;; esac
    done
fi
leak="" noleak=""
for t in "$@"; do
    case " $NOLEAK " in *" $t "*) noleak="$noleak $t" ;; *) leak="$leak $t" ;; esac
done
rc=0
# shellcheck disable=SC2086
[ -z "$leak" ] || meson test -C "$B" --print-errorlogs --timeout-multiplier 3 $leak || rc=1
# shellcheck disable=SC2086
[ -z "$noleak" ] || ASAN_OPTIONS="$ASAN_OPTIONS:detect_leaks=0" \
    meson test -C "$B" --print-errorlogs --timeout-multiplier 3 $noleak || rc=1
exit $rc
