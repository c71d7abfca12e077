#!/bin/sh
# A run killed outright (SIGKILL: no chance to save anything) goes on with --resume from
# its last wall-time checkpoint and ends as a run that was never stopped: the same
# time series and the same metrics, digit for digit.
# usage: resume_after_kill.sh POWDERBED_BINARY SOURCE_DIR
set -eu
bin=$1
pipe=$2/tests/data/resume_spread.yaml
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$bin" run "$pipe" --out "$work/straight" -j1 --log-level warn
"$bin" run "$pipe" --out "$work/killed" -j1 --log-level warn \
  --set 'spread.checkpoint_interval=300 ms' &
pid=$!
ck=$work/killed/spread/checkpoint.h5
n=0
while [ ! -f "$ck" ]; do
  sleep 0.1
  n=$((n + 1))
  [ $n -lt 600 ] || { echo "no checkpoint after 60 s"; kill -9 $pid; exit 1; }
done
sleep 2
kill -9 $pid
wait $pid 2>/dev/null && { echo "the run had finished before the kill"; exit 1; }
[ -f "$ck" ] || { echo "the checkpoint is gone"; exit 1; }
"$bin" run --resume "$work/killed" -j2 --log-level warn
grep -q "going on from checkpoint" "$work/killed/run.log"
cmp "$work/straight/spread/timeseries.csv" "$work/killed/spread/timeseries.csv"
sed '/wall_time_s/,$d' "$work/straight/metrics.json" > "$work/a.json"
sed '/wall_time_s/,$d' "$work/killed/metrics.json" > "$work/b.json"
cmp "$work/a.json" "$work/b.json"
echo "resumed after SIGKILL: series and metrics as a run never stopped"
