#!/usr/bin/python3
"""The dt convergence study's comparison (issue 15, item 5): for each metric the issue
names, its value per seed and step, and for each larger step the change from the spec's
step (5.07e-9 s) against the seed-to-seed scatter.

    validation/paper/dt_convergence/verdict.py [SUMMARY_CSV]

SUMMARY_CSV is a sweep summary of pipelines/dt_convergence.yaml (default: summary.csv
beside this script, else summary_partial.csv). Only rows with status ok are used. The
roller force's median and 90th percentile over the pass are the spread module's metrics;
rows from before them take them from series/CASE.csv beside the summary (collect.py
writes it). With packing_profiles.csv beside it (collect.py --profiles), the packing
density over each case's full windows along x is compared as well.

For a larger step k and a metric m, the change is the mean over seeds of the paired
difference m(k, seed) - m(spec, seed): each seed is one powder, run at every step. The
scatter is the sample standard deviation of m over the seeds at the spec's step. A step
"changes" a metric when |change| exceeds the scatter, and "does not" otherwise; with
fewer than two seeds at the spec's step there is no scatter and no verdict. Beside it,
the change is set against the scatter pooled over every step's seeds (pooled_scatter). Standard
library only: Debian's python3 runs it as it is.
"""
import csv
import math
import os
import statistics
import sys

SPEC_STEP = 5.07e-9  # Eqs. 15-16 for the Figure 7 powder (pipelines/dt_convergence.yaml)
METRICS = [
    ('analyse.packing_density [1]', 'packing density', 1.0, '{:.4f}'),
    ('analyse.surface_roughness_um [um]', 'roughness (um)', 1.0, '{:.2f}'),
    ('analyse.sq_um [um]', 'Sq (um)', 1.0, '{:.2f}'),
    ('analyse.coordination_number [1]', 'coordination number (box)', 1.0, '{:.3f}'),
    ('spread.recoater_force_peak [N]', 'roller force peak (uN)', 1e6, '{:.3f}'),
    ('spread.recoater_force_mean [N]', 'roller force mean (uN)', 1e6, '{:.4f}'),
    ('spread.recoater_force_median [N]', 'roller force median of the pass samples (uN)', 1e6,
     '{:.4f}'),
    ('spread.recoater_force_p90 [N]', 'roller force 90th percentile of the pass samples (uN)',
     1e6, '{:.4f}'),
]
SERIES_FORCE = 'force [N]'


def add_series(row, folder):
    """The pass's median and 90th percentile of the load's means over each output interval
    (0.1 ms), which one jam of a few milliseconds does not move as it moves the peak and
    the mean: the spread module's own metrics since 2026-12-18; for rows without them
    (the cases started before), from series/CASE.csv (written by collect.py), computed as
    the module does (linear between the closest ranks)."""
    keys = ('spread.recoater_force_median [N]', 'spread.recoater_force_p90 [N]')
    if all(row.get(k) not in (None, '') for k in keys):
        return
    path = os.path.join(folder, 'series', row['case'] + '.csv')
    if not os.path.exists(path):
        return
    with open(path, newline='') as f:
        values = sorted(float(r[SERIES_FORCE])
                        for r in csv.DictReader(line for line in f if not line.startswith('#')))
    if len(values) < 2:
        return
    row[keys[0]] = str(statistics.median(values))
    row[keys[1]] = str(statistics.quantiles(values, n=10, method='inclusive')[-1])


FULL_KEY = 'profile.packing_density_full_windows [1]'
FULL_METRIC = (FULL_KEY, "packing density over the case's full windows", 1.0, '{:.4f}')


def add_profiles(rows, folder):
    """packing_profiles.csv (collect.py --profiles) beside the summary, when there: each
    case's mean packing density over its own full windows along x (those holding at least
    half its median window, bed_analyser's warning rule), so that where its powder ran
    out, or a jam left a streak, does not count: the bed the roller made where it made
    one. (The same windows for every step of a seed were tried first: seed 2 jammed at
    the spec's step and not at 2x, so its windows compared a full bed with a spent one.)
    Returns whether any row got it."""
    path = os.path.join(folder, 'packing_profiles.csv')
    if not os.path.exists(path):
        return False
    windows = {}  # case -> [packing, ...] in x order
    with open(path, newline='') as f:
        for r in csv.DictReader(line for line in f if not line.startswith('#')):
            case = next((p for p in r['bed'].split('/') if p.startswith('case_')), None)
            if case:
                windows.setdefault(case, []).append(float(r['packing_density [1]']))
    got = False
    for r in rows:
        w = windows.get(r['case'])
        if not w:
            continue
        median = statistics.median(w)
        r[FULL_KEY] = str(statistics.mean(p for p in w if p >= 0.5 * median))
        got = True
    return got


def pooled_scatter(groups):
    """The seed-to-seed standard deviation pooled over the steps: each step's seeds about
    their own mean, sum (n_k - 1) s_k^2 / sum (n_k - 1). It takes the scatter not to depend
    on the step, and so uses every finished case, where the spec's step alone may have only
    two seeds (an sd from two values is uncertain by a factor of several: the true sd lies
    between 0.45 and 32 times it, at 95 %). Returns (sd, degrees of freedom); (nan, 0) with none."""
    ss, dof = 0.0, 0
    for g in groups:
        if len(g) > 1:
            ss += statistics.variance(g) * (len(g) - 1)
            dof += len(g) - 1
    return (math.sqrt(ss / dof), dof) if dof else (math.nan, 0)


def step_of(text):
    """'(5.07e-9) * 1 s' or '5.07e-09 s' -> 5.07e-9."""
    t = text.replace('*', ' ').replace('(', ' ').replace(')', ' ').split()
    return float(t[0]) * (float(t[1]) if len(t) > 2 else 1.0)


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    if len(sys.argv) > 1:
        path = sys.argv[1]
    else:
        path = os.path.join(here, 'summary.csv')
        if not os.path.exists(path):
            path = os.path.join(here, 'summary_partial.csv')
    with open(path, newline='') as f:
        rows = [r for r in csv.DictReader(f) if r.get('status') == 'ok']
    if not rows:
        print(f'{path}: no finished case')
        return 1
    for r in rows:
        add_series(r, os.path.dirname(os.path.abspath(path)))
    missing = [k for k, *_ in METRICS if k not in rows[0]]
    if missing:
        print(f'{path}: no column {", ".join(missing)}')
        return 2
    data = {}  # (step, seed) -> row
    for r in rows:
        step = step_of(r['spread.dt'])
        if abs(step - SPEC_STEP) < 1e-3 * SPEC_STEP:
            step = SPEC_STEP
        data[(step, int(float(r['pipeline.seed'])))] = r
    spec = SPEC_STEP
    metrics = list(METRICS)
    if add_profiles(rows, os.path.dirname(os.path.abspath(path))):
        metrics.append(FULL_METRIC)
    steps = sorted({s for s, _ in data} | {spec})
    seeds = sorted({k for _, k in data})
    print(f'{path}: {len(rows)} finished cases; steps (x the spec\'s {spec:.4g} s): '
          + ', '.join(f'{s / spec:.2f}' for s in steps) + '; seeds: '
          + ', '.join(map(str, seeds)))
    print()
    for key, name, scale, fmt in metrics:
        print(f'{name}:')
        for s in steps:
            vals = [fmt.format(float(data[(s, k)][key]) * scale)
                    if (s, k) in data and key in data[(s, k)] else '-' for k in seeds]
            print(f'  {s / spec:.2f}x: ' + '  '.join(f'seed {k} {v}' for k, v in zip(seeds, vals)))
        def has(s, k):
            return (s, k) in data and key in data[(s, k)]

        at_spec = [float(data[(spec, k)][key]) * scale for k in seeds if has(spec, k)]
        scatter = statistics.stdev(at_spec) if len(at_spec) > 1 else math.nan
        print(f'  seed-to-seed scatter at the spec\'s step (sd of {len(at_spec)} seeds): '
              + (fmt.format(scatter) if len(at_spec) > 1 else 'none yet'))
        pooled, dof = pooled_scatter(
            [[float(data[(s, k)][key]) * scale for k in seeds if has(s, k)] for s in steps])
        print(f'  pooled over every step ({dof} degrees of freedom): '
              + (fmt.format(pooled) if dof > 0 else 'none yet'))
        for s in steps[1:]:
            diffs = [float(data[(s, k)][key]) * scale - float(data[(spec, k)][key]) * scale
                     for k in seeds if has(s, k) and has(spec, k)]
            if not diffs:
                print(f'  {s / spec:.2f}x: no seed run at both steps yet')
                continue
            change = statistics.mean(diffs)
            base = [float(data[(spec, k)][key]) * scale for k in seeds
                    if has(s, k) and has(spec, k)]
            rel = change / statistics.mean(base) * 100  # of the same seeds at the spec's step
            verdict = ('no verdict (no scatter yet)' if math.isnan(scatter) else
                       'changes it (more than the scatter)' if abs(change) > scatter else
                       'does not change it beyond the scatter')
            against_pooled = ('' if dof == 0 else
                              '; beyond the pooled scatter' if abs(change) > pooled else
                              '; within the pooled scatter')
            print(f'  {s / spec:.2f}x: change {fmt.format(change)} ({rel:+.1f} %) over '
                  f'{len(diffs)} seed(s): {verdict}{against_pooled}')
        print()
    return 0


if __name__ == '__main__':
    sys.exit(main())
