#!/bin/sh
# The seed-to-seed scatter of roller_spheres.yaml here (seeds 5-12, two at a time): the
# yardstick of Spread.RollerPassMatchesLiggghts, written to
# tests/data/roller_spheres_seed_scatter.csv. About 6 minutes on 2 cores.
# Usage: validation/liggghts/roller_spheres/seeds.sh [build dir]   (from the repository root)
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../../.." && pwd)
build=${1:-$root/build}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for s in 5 7 9 11; do
  for t in $s $((s + 1)); do
    "$build/bin/powderbed" run "$here/roller_spheres.yaml" --set pipeline.seed=$t \
      --out "$work/s$t" --log-level error &
  done
  wait
done
/usr/bin/python3 - "$work" "$root/tests/data/roller_spheres_seed_scatter.csv" \
  "$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo '?')" <<'PY'
import json, sys
work, path, commit = sys.argv[1:4]
keys = [('analyse', 'packing_density'), ('analyse', 'surface_roughness_um'), ('analyse', 'sq_um'),
        ('analyse', 'mean_height_um'), ('analyse', 'coordination_number'),
        ('spread', 'recoater_force_mean'), ('spread', 'recoater_force_peak'),
        ('spread', 'bodies_in_bed')]
with open(path, 'w') as out:
    out.write('# powderbed %s: validation/liggghts/roller_spheres/roller_spheres.yaml, one run '
              'per seed (seeds.sh)\n' % commit)
    out.write(','.join(['seed'] + [k for _, k in keys]) + '\n')
    for s in range(5, 13):
        m = json.load(open('%s/s%d/metrics.json' % (work, s)))['metrics']
        out.write(','.join([str(s)] + ['%.9g' % m[n][k]['value'] for n, k in keys]) + '\n')
print('wrote', path)
PY
