#!/usr/bin/env bash
# Installs the Debian 12 packages powderbed builds with, if any are missing, and
# configures the build folder. Safe to call again: it installs nothing twice and keeps
# the existing build folder (the build is incremental).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${POWDERBED_BUILD_DIR:-$here/build}"

# Everything the current modules build with. Modules whose optional dependency is
# missing are switched off by CMake with a message, never silently.
packages=(
  cmake ninja-build g++ pkg-config
  libyaml-cpp-dev libboost-program-options-dev libeigen3-dev
  libgtest-dev libhdf5-dev
  libopenvdb-dev libtbb-dev libboost-iostreams-dev
  libvtk9-dev libxdmf-dev xvfb
  libopenmpi-dev openmpi-bin
  libnlopt-cxx-dev
)
# --tests: what only the test suite and the developers' checks need (headless Chromium
# opens the reports; h5py runs docs/examples/read_bed.py; hdf5-tools' h5diff compares bed
# files by content in scripts/compare-runs.py).
if [ "${1:-}" = "--tests" ]; then
  packages+=(chromium python3-h5py hdf5-tools)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "powderbed: installing missing Debian packages: ${missing[*]}"
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "powderbed: need root (or sudo) to install ${missing[*]}" >&2; exit 1; }
    sudo="sudo"
  fi
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release
fi
