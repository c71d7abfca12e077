#!/bin/sh
# A disk that fills up during a run (a 2 MB tmpfs; the quickstart's export does not fit):
# the run stops with exit 1 and a sentence that names the file and the full disk; no file
# is left truncated under its real name (0 bytes) or half-written (.part); metrics.json,
# where it could be written, is whole. Skipped (77) where no tmpfs can be mounted.
# usage: disk_full.sh POWDERBED_BINARY SOURCE_DIR
set -eu
bin=$1
src=$2
work=$(mktemp -d)
disk=$work/disk
mkdir "$disk"
trap 'umount "$disk" 2>/dev/null || true; rm -rf "$work"' EXIT
mount -t tmpfs -o size=2m tmpfs "$disk" 2>/dev/null || {
  echo "cannot mount a tmpfs here: skipped"
  exit 77
}
rc=0
"$bin" run "$src/pipelines/quickstart.yaml" --out "$disk/run" -j1 --log-level warn \
  >"$work/out" 2>&1 || rc=$?
cat "$work/out"
[ $rc -eq 1 ] || { echo "exit status $rc, expected 1"; exit 1; }
grep -q "full disk\|No space left on device" "$work/out" || { echo "no word of the full disk"; exit 1; }
if find "$disk/run" -type f -size 0 | grep .; then echo "files left empty"; exit 1; fi
if find "$disk/run" -name '*.part' | grep .; then echo "temporary files left"; exit 1; fi
if [ -f "$disk/run/metrics.json" ]; then
  tail -c 2 "$disk/run/metrics.json" | grep -q '}' || { echo "metrics.json is cut short"; exit 1; }
  grep -q '"status": "failed"' "$disk/run/metrics.json" || { echo "metrics.json does not say failed"; exit 1; }
fi
echo "disk full: handled"
