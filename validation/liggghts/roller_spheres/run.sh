#!/bin/sh
# The roller-pass reference run in LIGGGHTS (Debian package `liggghts`, install with
# --no-install-recommends): powderbed runs roller_spheres.yaml; the same 1,625 spheres,
# placed by its generator (seed 5), fall against the same back wall in LIGGGHTS 3.8, and
# the same roller passes at the same speed, spin and gap, from the same start, for the
# same number of steps of the same length. The spheres left on the substrate go to
# tests/data/roller_spheres_liggghts_bed.csv and the roller's load and the body counts to
# tests/data/roller_spheres_liggghts_metrics.csv, where the test
# Spread.RollerPassMatchesLiggghts measures the bed with powderbed's bed_analyser.
# Usage: validation/liggghts/roller_spheres/run.sh [build dir]   (from the repository root)
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../../.." && pwd)
build=${1:-$root/build}
work=$(mktemp -d)
# KEEP=1 keeps the work folder (both runs, the LIGGGHTS log, the force per step).
if [ "${KEEP:-0}" = 1 ]; then echo "work folder: $work"; else trap 'rm -rf "$work"' EXIT; fi
"$build/bin/powderbed" run "$here/roller_spheres.yaml" --out "$work/ours" --log-level warn
/usr/bin/python3 - "$work" <<'PY'
import json, math, re, sys
work = sys.argv[1]
ours = work + '/ours'
m = json.load(open(ours + '/metrics.json'))['metrics']['spread']
dt = float(re.search(r' dt ([0-9.eE+-]+) s', open(ours + '/run.log').read()).group(1))
# The case's geometry and protocol (roller_spheres.yaml); the back wall where powderbed
# placed it (auto: 1 um behind the powder).
H, R, v, x1, width, interval, settle = 120e-6, 10e-3, 0.1, 3e-3, 650e-6, 0.5e-3, 25e-3
start, back = m['recoater_start_x']['value'], m['back_wall_x']['value']
# The spread module settles in whole output intervals until the settle time is reached,
# and drives the roller ceil(travel / v / dt) steps.
per_output = round(interval / dt)
settle_steps = math.ceil(settle / (per_output * dt) - 1e-12) * per_output
travel_steps = math.ceil((x1 - start) / v / dt)
if 2 * settle_steps + travel_steps != round(m['steps']['value']):
    sys.exit('the step counts do not add up to powderbed\'s %d' % m['steps']['value'])
rows = [l.strip().split(',') for l in open(ours + '/fill_export/fill_particles.csv')
        if l.strip() and not l.startswith('#') and not l.startswith('x')]
p = [[float(c) for c in r] for r in rows]
# The arc of the roller that meets powder: from 20 deg behind its lowest point to 30 deg
# ahead (1.3 mm above it), all through the pass, in which it turns by (x1 - start) / R
# (35 deg: the arc starts that much further behind). Facets of 16 um, whose chords depart
# from the circle by 3 nm, a few per cent of the overlaps under the roller (about 100 nm).
turn = (x1 - start) / R
lo_a, hi_a = math.radians(-20) - turn, math.radians(30)
n = int(math.ceil(R * (hi_a - lo_a) / 16e-6))
cx, cz, park = start, H + R, 1.5e-3
# The box holds the arc along its whole path (parked, then driven and turned).
xlo = cx + R * math.sin(lo_a) - 0.5e-3
xhi = x1 + R * math.sin(hi_a + turn) + 0.5e-3
zhi = max(park + cz - R * math.cos(lo_a), cz - R * math.cos(hi_a + turn)) + 0.5e-3
with open(work + '/fill.data', 'w') as f:
    f.write('roller_spheres fill from powderbed\n\n%d atoms\n2 atom types\n\n' % len(p))
    f.write('%.17g %.17g xlo xhi\n0 %.17g ylo yhi\n-2.5e-3 %.17g zlo zhi\n\nAtoms\n\n'
            % (xlo, xhi, width, zhi))
    for i, (x, y, z, r) in enumerate(p):
        f.write('%d 1 %.17g 1020 %.17g %.17g %.17g\n' % (i + 1, 2 * r, x, y, z))
def quad(f, a, b, c, d, nrm):
    for tri in ((a, b, c), (a, c, d)):
        f.write(' facet normal %.9g %.9g %.9g\n  outer loop\n' % nrm)
        for q in tri:
            f.write('   vertex %.17g %.17g %.17g\n' % q)
        f.write('  endloop\n endfacet\n')
with open(work + '/roller.stl', 'w') as f:
    f.write('solid roller\n')
    for k in range(n):
        a0, a1 = lo_a + (hi_a - lo_a) * k / n, lo_a + (hi_a - lo_a) * (k + 1) / n
        # angle a from the lowest point towards +x: (cx + R sin a, cz - R cos a)
        p0 = (cx + R * math.sin(a0), cz - R * math.cos(a0))
        p1 = (cx + R * math.sin(a1), cz - R * math.cos(a1))
        am = 0.5 * (a0 + a1)
        quad(f, (p0[0], 0, p0[1]), (p1[0], 0, p1[1]), (p1[0], width, p1[1]), (p0[0], width, p0[1]),
             (-math.sin(am), 0, math.cos(am)))
    f.write('endsolid roller\n')
with open(work + '/substrate.stl', 'w') as f:
    f.write('solid substrate\n')
    for k in range(30):
        xa, xb = x1 * k / 30, x1 * (k + 1) / 30
        quad(f, (xa, 0, 0), (xb, 0, 0), (xb, width, 0), (xa, width, 0), (0, 0, 1))
    f.write('endsolid substrate\n')
with open(work + '/vars', 'w') as f:
    f.write('%.17g %d %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n' % (
        dt, settle_steps, travel_steps, start, cz, back, v, 2 * math.pi * R / v, H, park,
        -park / (100 * dt)))
PY
read dt settle_steps travel_steps start_x centre_z back_x v period H park lower_v < "$work/vars"
cp "$here/in.roller" "$work/"
(cd "$work" && stdbuf -o0 liggghts -in in.roller -var dt "$dt" -var settle_steps "$settle_steps" \
  -var travel_steps "$travel_steps" -var start_x "$start_x" -var centre_z "$centre_z" \
  -var back_x "$back_x" -var v "$v" -var period "$period" -var H "$H" -var park "$park" \
  -var lower_v "$lower_v" -log log.liggghts) |
  grep -E "^ +[0-9]+ |ERROR|WARN" | tail -8
/usr/bin/python3 - "$work" "$root" "$(dpkg-query -W -f='${Version}' liggghts 2>/dev/null || echo '?')" <<'PY'
import math, sys
work, root, version = sys.argv[1:4]
x0, x1 = 0.0, 3e-3
atoms = []
on = False
for line in open(work + '/bed.dump'):
    if line.startswith('ITEM: ATOMS'):
        on = True
        continue
    if on and line.strip():
        i, x, y, z, r = line.split()
        atoms.append((float(x), float(y), float(z), float(r)))
# On the substrate: centre over it and above its top (powderbed takes out, as it sees
# them, the bodies past x1, behind x0 or below the substrate).
bed = [a for a in atoms if x0 <= a[0] <= x1 and a[2] > 0.0]
# The roller's load at every step of the pass (the file's first line is the run's setup,
# before the first step).
f = []
for line in open(work + '/force.txt'):
    if line.startswith('#') or not line.strip():
        continue
    _, fx, fy, fz = line.split()
    f.append(math.sqrt(float(fx) ** 2 + float(fy) ** 2 + float(fz) ** 2))
f = f[1:]
head = '# LIGGGHTS %s: validation/liggghts/roller_spheres (run.sh)' % version
with open(root + '/tests/data/roller_spheres_liggghts_bed.csv', 'w') as out:
    out.write(head + ': the spheres left on the substrate; x,y,z,r in m\n')
    for a in bed:
        out.write('%.17g,%.17g,%.17g,%.17g\n' % a)
with open(root + '/tests/data/roller_spheres_liggghts_metrics.csv', 'w') as out:
    out.write(head + ': the roller\'s load over every step of the pass, and the bodies\n')
    out.write('name,value,unit\n')
    out.write('recoater_force_mean,%.9g,N\n' % (sum(f) / len(f)))
    out.write('recoater_force_peak,%.9g,N\n' % max(f))
    out.write('bodies_in,%d,1\n' % len(atoms))
    out.write('bodies_in_bed,%d,1\n' % len(bed))
    out.write('bodies_lost_behind,%d,1\n' % sum(1 for a in atoms if a[0] < x0))
    out.write('pass_steps,%d,1\n' % len(f))
print('LIGGGHTS: %d of %d spheres on the substrate, roller force mean %.4g N, peak %.4g N'
      % (len(bed), len(atoms), sum(f) / len(f), max(f)))
PY
echo "powderbed: $(grep -A1 '"bodies_in_bed"' "$work/ours/metrics.json" | grep value) bodies in the bed"
