#!/bin/sh
# Builds folia with AddressSanitizer + UndefinedBehaviorSanitizer into build-asan/ (or
# FOLIA_ASAN_BUILD) and runs the test suite under them with OMP_NUM_THREADS=2.  Any
# sanitizer report aborts the test that triggered it (halt_on_error), so the run fails.
#
#   scripts/sanitize.sh [meson test args...]     e.g. scripts/sanitize.sh --suite faults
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

if [ -n "${FOLIA_ASAN_SKIP:-}" ] && [ $# -eq 0 ]; then
    for t in $(meson test -C "$B" --list 2>/dev/null | grep -E '^[A-Za-z0-9_:.-]+$'); do
        case " $FOLIA_ASAN_SKIP " in *" $t "*) ;; *) set -- "$@" "$t" ;; esac
    done
fi
exec meson test -C "$B" --print-errorlogs --timeout-multiplier 3 "$@"
