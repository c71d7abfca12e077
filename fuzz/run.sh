#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (AddressSanitizer and UBSan on every library)
# into build-fuzz/ and runs one of them for SECONDS (default 1800), from the seeds in
# fuzz/seeds/<target>/ and the corpus it grows in build-fuzz/corpus/<target>/. Crashing
# inputs land in build-fuzz/crashes/<target>/; copy each one that was a bug into
# tests/data/fuzz/ once it is fixed (the suite reads them back: FuzzFindings.*).
#   fuzz/run.sh config 1800
#   fuzz/run.sh bed 1800 -fork=1 -ignore_crashes=1   # go on past HDF5's own crashes
# (libFuzzer options after SECONDS are passed on.)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
target="${1:?usage: fuzz/run.sh config|bed [SECONDS]}"
seconds="${2:-1800}"
shift $(( $# > 1 ? 2 : 1 ))
build="${POWDERBED_FUZZ_DIR:-$here/build-fuzz}"
flags="-fsanitize=address,undefined,fuzzer-no-link -fno-omit-frame-pointer -g -O1"
if [ ! -f "$build/build.ninja" ]; then
  CC=clang CXX=clang++ cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DPOWDERBED_FUZZ=ON -DPOWDERBED_BUILD_TESTS=OFF -DPOWDERBED_WITH_MPI=OFF \
    -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined"
fi
cmake --build "$build" --target "${target}_fuzz" -j "$(nproc)"
mkdir -p "$build/corpus/$target" "$build/crashes/$target"
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
"$build/bin/${target}_fuzz" "$build/corpus/$target" "$here/fuzz/seeds/$target" \
  -max_total_time="$seconds" -max_len=131072 -timeout=10 -rss_limit_mb=4096 \
  -artifact_prefix="$build/crashes/$target/" -print_final_stats=1 "$@"
