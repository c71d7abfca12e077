#!/usr/bin/python3
"""Copies a finished run of the spec's Figure 7 case into this folder (issue 15, item 6).

    validation/paper/figure7/collect.py RUN_DIR LABEL

RUN_DIR is the run folder of `powderbed run pipelines/spread_single_layer.yaml` (with
whatever --set the run used: they are in RUN_DIR/config.resolved.yaml). LABEL names the
run here (for example `dt_2x`). Written beside this script:
- summary.csv: one row per LABEL (a row of the same LABEL is replaced), every metric of
  metrics.json as `node.metric [unit]`, each node's wall time, the commit and the step;
- LABEL/timeseries.csv: the spread node's recoater series, every phase (about 100 kB);
- LABEL/*.png: the render node's views and charts.
Standard library only.
"""
import csv
import json
import os
import re
import shutil
import sys


def flatten(metrics):
    row = {'status': metrics.get('status', ''), 'commit': metrics.get('commit', ''),
           'seed': metrics.get('seed', '')}
    for node, values in metrics.get('metrics', {}).items():
        for key, v in values.items():
            row[f'{node}.{key} [{v.get("unit", "1")}]'] = v.get('value')
    for node, seconds in metrics.get('wall_time_s', {}).items():
        row[f'wall_time.{node} [s]'] = seconds
    return row


def resolved_dt(run_dir):
    """The spread node's dt as the run resolved it (its line in config.resolved.yaml)."""
    path = os.path.join(run_dir, 'config.resolved.yaml')
    if not os.path.exists(path):
        return ''
    with open(path) as f:
        text = f.read()
    m = re.search(r'^\s+dt:\s*(.+)$', text, re.MULTILINE)
    return m.group(1).strip() if m else ''


def main(argv):
    if len(argv) != 3:
        raise SystemExit(__doc__)
    run_dir, label = argv[1], argv[2]
    here = os.path.dirname(os.path.abspath(__file__))
    for needed in ('metrics.json', os.path.join('spread', 'timeseries.csv'), 'render'):
        if not os.path.exists(os.path.join(run_dir, needed)):
            print(f'{run_dir}: no {needed} (not a finished run of '
                  'pipelines/spread_single_layer.yaml)', file=sys.stderr)
            sys.exit(2)
    with open(os.path.join(run_dir, 'metrics.json')) as f:
        metrics = json.load(f)
    if metrics.get('status') != 'ok':
        raise SystemExit(f'{run_dir}: status {metrics.get("status")!r}, not ok')
    row = {'label': label, 'spread.dt': resolved_dt(run_dir)}
    row.update(flatten(metrics))

    summary = os.path.join(here, 'summary.csv')
    rows = []
    if os.path.exists(summary):
        with open(summary, newline='') as f:
            rows = [r for r in csv.DictReader(f) if r['label'] != label]
    rows.append(row)
    header = []
    for r in rows:
        header += [k for k in r if k not in header]
    with open(summary, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=header, lineterminator='\n')
        w.writeheader()
        w.writerows(rows)

    target = os.path.join(here, label)
    os.makedirs(target, exist_ok=True)
    shutil.copy(os.path.join(run_dir, 'spread', 'timeseries.csv'), target)
    images = 0
    render = os.path.join(run_dir, 'render')
    for name in sorted(os.listdir(render)):
        if name.endswith('.png'):
            shutil.copy(os.path.join(render, name), target)
            images += 1
    print(f'{label}: summary row, timeseries.csv and {images} images in {target}')


if __name__ == '__main__':
    main(sys.argv)
