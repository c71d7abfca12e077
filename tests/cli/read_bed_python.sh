#!/bin/sh
# docs/examples/read_bed.py, the h5py reader of docs/post-processing.md, on the bed of a
# small run: its body count, time and kinetic energy (computed from the stored velocities,
# orientations and principal inertias) must be the run's own metrics. Skipped (77) where
# Debian's python3 has no h5py (apt-get install python3-h5py; scripts/test.sh does).
# usage: read_bed_python.sh POWDERBED_BINARY SOURCE_DIR
set -eu
bin=$1
src=$2
py=/usr/bin/python3
if ! "$py" -c "import h5py" 2>/dev/null; then
  echo "SKIP: $py has no h5py (apt-get install python3-h5py)"
  exit 77
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$bin" run "$src/tests/data/post_processing.yaml" --out "$work/run" --log-level warn
"$py" "$src/docs/examples/read_bed.py" "$work/run/drop/bed_final.h5" > "$work/summary.json"
"$py" - "$work/summary.json" "$work/run/metrics.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
m = json.load(open(sys.argv[2]))["metrics"]
checks = [
    ("bodies", s["bodies"], m["cloud"]["body_count"]["value"], 0.0),
    ("fibres", s["fibres"], m["cloud"]["fibre_count"]["value"], 0.0),
    ("time", s["time_s"], m["drop"]["simulated_time"]["value"], 0.0),
    ("kinetic energy", s["kinetic_energy_j"], m["drop"]["kinetic_energy"]["value"], 1e-9),
]
bad = 0
for name, got, want, rel in checks:
    ok = abs(got - want) <= rel * abs(want)
    print(("ok  " if ok else "FAIL") + f" {name}: read_bed.py {got!r}, metrics.json {want!r}")
    bad += not ok
if s["fibres"] == 0 or s["clumps"] == 0 or s["kinetic_energy_j"] <= 0:
    print("FAIL: the bed should hold clumps and fibres in motion")
    bad += 1
sys.exit(1 if bad else 0)
PY
