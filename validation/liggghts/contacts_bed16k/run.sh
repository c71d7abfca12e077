#!/bin/sh
# The pair contacts of ../shared/data/bed16k.xyz (16,000 settled spheres, periodic in x
# and y over 1.2 mm) as LIGGGHTS 3.8 counts them (compute contact/atom, summed over the
# atoms: each contact twice), into tests/data/bed16k_liggghts_contacts.csv, where the
# tests read them: OverlapContacts.ASettledBedHasTheContactsLiggghtsCounts compares the
# analyser's contacts by overlap of the same list (load_particles -> bed_analyser), and
# DemEngine.ASettledBedHasTheContactsLiggghtsCounts the engine's before its first step.
# Needs `liggghts` (Debian, --no-install-recommends). From the repository root:
#   validation/liggghts/contacts_bed16k/run.sh
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../../.." && pwd)
bed=$root/../shared/data/bed16k.xyz
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
awk 'BEGIN { L = 0.0012; n = 0 }
  /^#/ || NF < 4 { next }
  { x[n] = $1; y[n] = $2; z[n] = $3; r[n] = $4; n++ }
  END {
    printf "bed16k\n\n%d atoms\n1 atom types\n\n", n
    printf "0 %.17g xlo xhi\n0 %.17g ylo yhi\n0 0.0036 zlo zhi\n\nAtoms\n\n", L, L
    for (i = 0; i < n; i++) printf "%d 1 %.17g 1020 %.17g %.17g %.17g\n", i + 1, 2 * r[i], x[i], y[i], z[i]
  }' "$bed" > "$work/bed.data"
stdbuf -o0 liggghts -in "$here/in.count" -var datafile "$work/bed.data" -log none > "$work/log"
version=$(dpkg-query -W -f '${Version}' liggghts 2>/dev/null || echo unknown)
awk -v v="$version" '
  $1 == "Step" { getline; atoms = $2; sum = $3 }
  END {
    printf "# LIGGGHTS %s: validation/liggghts/contacts_bed16k (run.sh): ../shared/data/bed16k.xyz read as it is, run 0, compute contact/atom summed over the atoms\n", v
    printf "name,value,unit\natoms,%d,1\ncontact_sum,%d,1\ncontacts,%d,1\n", atoms, sum, sum / 2
  }' "$work/log" > "$root/tests/data/bed16k_liggghts_contacts.csv"
cat "$root/tests/data/bed16k_liggghts_contacts.csv"
