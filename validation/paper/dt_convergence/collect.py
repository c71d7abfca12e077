#!/usr/bin/python3
"""Copies the finished cases of a dt convergence run into this folder (issue 15, item 5).

    validation/paper/dt_convergence/collect.py RUN_DIR
    validation/paper/dt_convergence/collect.py RUN_DIR --as case_000=case_003,case_001=case_006
    validation/paper/dt_convergence/collect.py --profiles REANALYSE_DIR

RUN_DIR is the run folder of `powderbed run pipelines/dt_convergence.yaml` (on this
machine: runs/dt_convergence). For every case whose row in RUN_DIR/summary.csv has
status ok:
- the row goes into summary_partial.csv beside this script (replacing a row of the same
  case; the header must be the same as the file's, or nothing is written);
- the pass of its recoater series (RUN_DIR/CASE/spread/timeseries.csv, phase 1 rows,
  the columns that verdict.py reads) goes into series/CASE.csv, so that the force
  statistics beyond the summary's peak and mean can be recomputed from the repository.
With --profiles, REANALYSE_DIR is a run of reanalyse.yaml (the finished beds analysed
again), and each bed's packing density in windows along x goes into packing_profiles.csv
(replacing that bed's rows, keeping the other beds').
With --as, RUN_DIR is a run of some of the study's cases alone (a sweep of its own, its
cases numbered from case_000), and its cases are collected under the study's names.
Standard library only.
"""
import csv
import os
import sys

SERIES_COLUMNS = ['time [s]', 'recoater_x [m]', 'force_x [N]', 'force_z [N]', 'force [N]',
                  'left_domain [1]']


def read_rows(path):
    with open(path, newline='') as f:
        reader = csv.reader(f)
        header = next(reader)
        return header, [r for r in reader if r]


def copy_series(source, target, label):
    with open(source, newline='') as f:
        lines = [line for line in f if not line.startswith('#')]
    reader = csv.DictReader(lines)
    missing = [c for c in SERIES_COLUMNS + ['phase [1]'] if c not in reader.fieldnames]
    if missing:
        raise SystemExit(f'{source}: no column {", ".join(missing)}')
    rows = [r for r in reader if float(r['phase [1]']) == 1]
    with open(target, 'w', newline='') as f:
        f.write(f'# the pass (phase 1) of {label}\n')
        w = csv.writer(f, lineterminator='\n')
        w.writerow(SERIES_COLUMNS)
        for r in rows:
            w.writerow([r[c] for c in SERIES_COLUMNS])
    return len(rows)


def collect_profiles(folder, here):
    """packing_profiles.csv from a run of reanalyse.yaml: each case's bed file and its
    packing density in windows along x (bed_analyser's packing_profile.csv)."""
    rows = []
    for case in sorted(os.listdir(folder)):
        profile = os.path.join(folder, case, 'analyse', 'packing_profile.csv')
        config = os.path.join(folder, case, 'config.resolved.yaml')
        if not (os.path.exists(profile) and os.path.exists(config)):
            continue
        with open(config) as f:
            bed = next((line.split(':', 1)[1].strip() for line in f
                        if line.strip().startswith('file:')), '')
        with open(profile, newline='') as f:
            for r in csv.DictReader(line for line in f if not line.startswith('#')):
                rows.append([bed, r['x_from [um]'], r['x_to [um]'], r['packing_density [1]']])
    target = os.path.join(here, 'packing_profiles.csv')
    # The beds analysed again replace their own rows; the others' rows are kept (their run
    # folders may be gone: a later checkout need not have them).
    if os.path.exists(target):
        new_beds = {r[0] for r in rows}
        with open(target, newline='') as f:
            kept = [r for r in csv.reader(line for line in f if not line.startswith('#'))][1:]
        rows = [r for r in kept if r and r[0] not in new_beds] + rows
        rows.sort(key=lambda r: (r[0], float(r[1])))
    with open(target, 'w', newline='') as f:
        f.write('# validation/paper/dt_convergence/reanalyse.yaml: Eq. (17) in 250 um windows '
                'along x\n')
        w = csv.writer(f, lineterminator='\n')
        w.writerow(['bed', 'x_from [um]', 'x_to [um]', 'packing_density [1]'])
        w.writerows(rows)
    print(f'{target}: {len(rows)} windows')
    return 0


def parse_names(text):
    """'case_000=case_003,case_001=case_006' -> {'case_000': 'case_003', ...}"""
    names = {}
    for pair in text.split(','):
        old, sep, new = pair.partition('=')
        if not sep or not old or not new:
            raise SystemExit(f'--as: "{pair}" is not OLD=NEW (case_000=case_003)')
        names[old] = new
    return names


def main():
    if len(sys.argv) == 3 and sys.argv[1] == '--profiles':
        return collect_profiles(sys.argv[2], os.path.dirname(os.path.abspath(__file__)))
    names = {}
    if len(sys.argv) == 4 and sys.argv[2] == '--as':
        names = parse_names(sys.argv[3])
    elif len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[2].strip())
        print(__doc__.strip().splitlines()[3].strip())
        print(__doc__.strip().splitlines()[4].strip())
        return 2
    run = sys.argv[1]
    here = os.path.dirname(os.path.abspath(__file__))
    header, rows = read_rows(os.path.join(run, 'summary.csv'))
    # A run of some of the study's cases (a sweep of its own, cases numbered from 0) is
    # collected under the study's case names.
    folders = {names.get(r[0], r[0]): r[0] for r in rows}
    rows = [[names.get(r[0], r[0])] + r[1:] for r in rows]
    target = os.path.join(here, 'summary_partial.csv')
    kept_header, kept = read_rows(target) if os.path.exists(target) else (header, [])
    if kept_header != header and set(kept_header) <= set(header):
        # A case analysed by a later build, whose analyser has more metrics: the study's
        # columns are kept, the new ones left out (the windows along x are collected with
        # --profiles for every case alike).
        extra = [c for c in header if c not in kept_header]
        print(f'{run}/summary.csv: columns the study does not have, left out: {", ".join(extra)}')
        rows = [[r[header.index(c)] for c in kept_header] for r in rows]
        header = kept_header
    if kept_header != header:
        print(f'{target}: its header differs from {run}/summary.csv; nothing written')
        return 2
    done = [r for r in rows if r[1] == 'ok']
    by_case = {r[0]: r for r in kept}
    os.makedirs(os.path.join(here, 'series'), exist_ok=True)
    for r in done:
        by_case[r[0]] = r
    for case in sorted(by_case):
        if case not in folders:  # kept from the file, not a case of this run
            continue
        series = os.path.join(run, folders[case], 'spread', 'timeseries.csv')
        if os.path.exists(series):
            label = '/'.join([os.path.basename(os.path.normpath(run)), folders[case], 'spread',
                              'timeseries.csv'])
            n = copy_series(series, os.path.join(here, 'series', case + '.csv'), label)
            print(f'{case}: series of the pass, {n} rows')
    with open(target, 'w', newline='') as f:
        w = csv.writer(f, lineterminator='\n')
        w.writerow(header)
        for case in sorted(by_case):
            w.writerow(by_case[case])
    print(f'{target}: {len(by_case)} finished cases')
    return 0


if __name__ == '__main__':
    sys.exit(main())
