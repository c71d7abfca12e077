#!/usr/bin/env bash
# Builds powderbed with AddressSanitizer and UndefinedBehaviorSanitizer into its own build
# folder (build-sanitize/, or $POWDERBED_SANITIZE_DIR) and runs the suite's fast tests
# there: every test but the long pipelines, the renderer (Mesa under ASan is slow and
# leaks by design) and the shell-script tests. Any report fails the run.
#   scripts/sanitize.sh            # build and test
#   scripts/sanitize.sh -R Config  # only the tests matching a ctest regex
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${POWDERBED_SANITIZE_DIR:-$here/build-sanitize}"
jobs="$(nproc)"
flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined"
fi
cmake --build "$build" -j "$jobs"
# Leaks: the libraries' own one-off allocations (OpenMP's thread pool, OpenVDB's and
# HDF5's registries) are not ours; leak checking stays on for everything else.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1"
export LSAN_OPTIONS="suppressions=$here/scripts/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
exclude='Render|Report|Viewer|Quickstart|Paper|paper_|resume_after_kill|disk_full|mpi_sweep|Figure|Aor\.Monodisperse|Spread\.Sweep|Multilayer'
if [ $# -gt 0 ]; then
  ctest --test-dir "$build" --output-on-failure -j "$jobs" "$@"
else
  ctest --test-dir "$build" --output-on-failure -j "$jobs" -E "$exclude"
fi
