#!/usr/bin/python3
"""Compares two run folders of the same pipeline, for a change that must not change
behaviour (a refactoring): every metrics.json's values (the version, commit and wall
times left out), every bed and grid file (HDF5, by content with h5diff from Debian's
hdf5-tools: the files hold write times) and every CSV (a sweep's summary.csv without
its wall_time and commit columns). `scripts/setup-debian.sh --tests` installs hdf5-tools.

    scripts/compare-runs.py BEFORE_RUN AFTER_RUN

Prints what differs and a count line; exit 0 when nothing differs, 1 otherwise.
"""
import glob
import hashlib
import json
import os
import shutil
import subprocess
import sys

SKIP = ('wall', 'version', 'commit', 'time_s', 'elapsed', 'started', 'finished', 'host',
        'path', 'dir')


def numbers(d):
    if isinstance(d, dict):
        return {k: numbers(v) for k, v in d.items() if not any(s in k for s in SKIP)}
    if isinstance(d, list):
        return [numbers(x) for x in d]
    return d


def files(root, pattern):
    return sorted(os.path.relpath(f, root)
                  for f in glob.glob(os.path.join(root, '**', pattern), recursive=True))


def digest(f):
    return hashlib.sha256(open(f, 'rb').read()).hexdigest()


def same_h5(a, b):
    if digest(a) == digest(b):
        return True
    return subprocess.run(['h5diff', '-q', a, b], stdout=subprocess.DEVNULL,
                          stderr=subprocess.DEVNULL).returncode == 0


def csv_rows(f, summary):
    rows = open(f).read().splitlines()
    if not summary:
        return rows
    header = rows[0].split(',')
    keep = [i for i, h in enumerate(header) if not h.startswith(('wall_time', 'commit'))]
    return [','.join(r.split(',')[i] for i in keep if i < len(r.split(','))) for r in rows]


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    a, b = sys.argv[1], sys.argv[2]
    if shutil.which('h5diff') is None:
        print('compare-runs: h5diff not found (apt-get install hdf5-tools)')
        return 2
    bad = 0
    counts = {}
    for kind, pattern in (('metrics', 'metrics.json'), ('hdf5', '*.h5'), ('csv', '*.csv')):
        names = files(a, pattern)
        same = 0
        for r in names:
            fa, fb = os.path.join(a, r), os.path.join(b, r)
            if not os.path.exists(fb):
                print(f'only in {a}: {r}')
                continue
            if kind == 'metrics':
                ok = numbers(json.load(open(fa))) == numbers(json.load(open(fb)))
            elif kind == 'hdf5':
                ok = same_h5(fa, fb)
            else:
                summary = os.path.basename(r) == 'summary.csv'
                ok = csv_rows(fa, summary) == csv_rows(fb, summary)
            same += ok
            if not ok:
                print(f'differs: {r}')
        counts[kind] = (same, len(names))
        bad += len(names) - same
    print(', '.join(f'{k} {s}/{n} identical' for k, (s, n) in counts.items()))
    return 0 if bad == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
