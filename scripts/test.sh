#!/usr/bin/env bash
# Sets up a Debian 12 machine if needed, builds powderbed and runs the whole test suite.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${POWDERBED_BUILD_DIR:-$here/build}"
"$here/scripts/setup-debian.sh" --tests
jobs="$(nproc)"
cmake --build "$build" -j "$jobs"
ctest --test-dir "$build" --output-on-failure -j "$jobs"
