#!/bin/sh
# `mpirun -n 2 powderbed run SWEEP` (and a calibration) gives the serial run's summary.csv and per-case bed
# files, byte for byte, with cases on both ranks (the order they are handed out in is
# PaperPipelines.SweepCasesAreHandedOutLongestFirst).
# usage: mpi_sweep.sh MPIRUN POWDERBED_BINARY SOURCE_DIR
set -eu
mpirun=$1
bin=$2
pipe=$3/tests/data/mpi_sweep.yaml
work=$(mktemp -d)
# KEEP=1 keeps the work folder for a look after a failure.
trap '[ -n "${KEEP:-}" ] || rm -rf "$work"' EXIT
# CI runs as root; Open MPI refuses that unless told.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# stop_and_resume PID RUN FIRST_LOG: SIGINT to mpirun PID (it passes it to the ranks),
# check that RUN says interrupted, resume it under mpirun and check that it ends ok.
stop_and_resume() {
  kill -INT "$1"
  wait "$1" || true
  # mpirun can return while a rank it aborted is still dying and holds the run folder's
  # lock (a clean-clone CI run on 2026-12-18 with two long runs beside it: "run folder
  # ... is in use by process N", rank 0 of the interrupted run). A user waits for it to
  # end, and so does this test (up to 10 s).
  n=0
  while ! flock -n "$2/resume/lock" true && [ $n -lt 100 ]; do sleep 0.1; n=$((n + 1)); done
  [ "$(cat "$2/resume/status")" = interrupted ] ||
    { echo "the MPI run in $2 was not interrupted"; cat "$3"; exit 1; }
  "$mpirun" -n 2 --oversubscribe "$bin" run --resume "$2" -j1 --log-level warn
  [ "$(cat "$2/resume/status")" = ok ] || { echo "the resumed MPI run in $2 did not end ok"; exit 1; }
}
"$bin" run "$pipe" --out "$work/serial" -j1 --log-level warn
"$mpirun" -n 2 --oversubscribe "$bin" run "$pipe" --out "$work/mpi" -j1 --log-level warn
# summary.csv, but for each case's wall time (its next-to-last column).
for run in serial mpi; do
  sed -E 's/,[0-9.]+,([^,]*)$/,\1/' "$work/$run/summary.csv" > "$work/$run.csv"
done
cmp "$work/serial.csv" "$work/mpi.csv"
for c in 000 001 002 003; do
  cmp "$work/serial/case_$c/drop/bed_final.h5" "$work/mpi/case_$c/drop/bed_final.h5"
  cmp "$work/serial/case_$c/drop/timeseries.csv" "$work/mpi/case_$c/drop/timeseries.csv"
done
[ "$(grep -c ',ok,' "$work/mpi/summary.csv")" = 4 ] || { echo "not every case ok"; exit 1; }
# Both ranks worked.
grep -q "on rank 1" "$work/mpi/run.log" || { echo "rank 1 ran no case"; exit 1; }
grep -q "sweep: 4 cases over 2 MPI ranks" "$work/mpi/run.log"
echo "mpirun -n 2: summary, beds and series as the serial run"

# A calibration: every rank runs the same search, each evaluation's runs go over the ranks,
# and calibration.csv (but for its wall time and commit columns) and the fitted value are
# the serial run's.
cal=$3/tests/data/mpi_calibration.yaml
"$bin" run "$cal" --out "$work/cal_serial" -j1 --log-level warn
"$mpirun" -n 2 --oversubscribe "$bin" run "$cal" --out "$work/cal_mpi" -j1 --log-level warn
for run in cal_serial cal_mpi; do
  sed -E 's/,[^,]*,[^,]*$//' "$work/$run/calibration.csv" > "$work/$run.csv"
  grep -o '"value": [^,]*' "$work/$run/metrics.json" > "$work/$run.fit"
done
cmp "$work/cal_serial.csv" "$work/cal_mpi.csv"
cmp "$work/cal_serial.fit" "$work/cal_mpi.fit"
grep -q '"within": true' "$work/cal_mpi/metrics.json" || { echo "calibration not within"; exit 1; }
grep -q "on rank 1" "$work/cal_mpi/run.log" || { echo "rank 1 ran no calibration case"; exit 1; }
echo "mpirun -n 2: the calibration as the serial run"

# Stopped under mpirun (SIGINT to mpirun, which passes it to the ranks) once the first case
# has finished, and resumed under mpirun: the serial run's summary, beds and series.
res=$3/tests/data/mpi_resume.yaml
"$bin" run "$res" --out "$work/res_serial" -j1 --log-level warn
"$mpirun" -n 2 --oversubscribe "$bin" run "$res" --out "$work/res_mpi" -j1 --log-level warn \
  > "$work/res_first.log" 2>&1 &
pid=$!
n=0
while [ ! -f "$work/res_mpi/summary.csv" ] && [ $n -lt 600 ]; do sleep 0.1; n=$((n + 1)); done
stop_and_resume $pid "$work/res_mpi" "$work/res_first.log"
for run in res_serial res_mpi; do
  sed -E 's/,[0-9.]+,([^,]*)$/,\1/' "$work/$run/summary.csv" > "$work/$run.csv"
done
if ! cmp -s "$work/res_serial.csv" "$work/res_mpi.csv"; then
  echo "summary.csv differs from the serial run's:"
  diff "$work/res_serial.csv" "$work/res_mpi.csv" | head -6
  grep -h "resum\|checkpoint\|interrupt" "$work"/res_mpi/case_*/run.log | head -20
  exit 1
fi
for c in 000 001 002 003; do
  cmp "$work/res_serial/case_$c/drop/bed_final.h5" "$work/res_mpi/case_$c/drop/bed_final.h5"
  cmp "$work/res_serial/case_$c/drop/timeseries.csv" "$work/res_mpi/case_$c/drop/timeseries.csv"
done
grep -q "going on from checkpoint" "$work"/res_mpi/case_*/run.log ||
  { echo "no case went on from a checkpoint"; exit 1; }
echo "mpirun -n 2, interrupted and resumed: as the serial run"

# A repeat of independent iterations (replicates: no output feeds an input) without a
# sweep: the iterations run over the ranks, and every iteration's bed and series, the
# iteration table, the bed handed on after the repeat and the metrics are the serial run's.
rep=$3/tests/data/mpi_repeat.yaml
"$bin" run "$rep" --out "$work/rep_serial" -j1 --log-level warn
"$mpirun" -n 2 --oversubscribe "$bin" run "$rep" --out "$work/rep_mpi" -j1 --log-level warn
same_repeat() {
  for k in 000 001 002 003; do
    cmp "$work/$1/replicates/$k/drop/bed_final.h5" "$work/$2/replicates/$k/drop/bed_final.h5"
    cmp "$work/$1/replicates/$k/drop/timeseries.csv" "$work/$2/replicates/$k/drop/timeseries.csv"
  done
  cmp "$work/$1/replicates/iterations.csv" "$work/$2/replicates/iterations.csv"
  cmp "$work/$1/after/bed_final.h5" "$work/$2/after/bed_final.h5"
  # metrics.json but for the commit and the wall times.
  for run in $1 $2; do
    sed -e '/"commit"/d' -e '/"wall_time_s"/,$d' "$work/$run/metrics.json" > "$work/$run.metrics"
  done
  cmp "$work/$1.metrics" "$work/$2.metrics"
}
same_repeat rep_serial rep_mpi
grep -q "replicates: iteration [0-9] on rank 1" "$work/rep_mpi/run.log" ||
  { echo "rank 1 ran no iteration"; exit 1; }
grep -q "replicates\[[0-3]\].drop: running dem" "$work/rep_mpi/run.rank1.log"
echo "mpirun -n 2, a repeat of replicates: as the serial run"

# The same, stopped once an iteration has finished and resumed under mpirun: the
# unfinished iterations go on from their checkpoints, on whichever rank takes them.
"$bin" run "$rep" --out "$work/rres_serial" -j1 --log-level warn --set drop.duration=8ms
"$mpirun" -n 2 --oversubscribe "$bin" run "$rep" --out "$work/rres_mpi" -j1 --log-level warn \
  --set drop.duration=8ms > "$work/rres_first.log" 2>&1 &
pid=$!
n=0
while ! grep -qs "drop: done" "$work/rres_mpi/run.log" "$work/rres_mpi/run.rank1.log" &&
  [ $n -lt 600 ]; do sleep 0.05; n=$((n + 1)); done
stop_and_resume $pid "$work/rres_mpi" "$work/rres_first.log"
same_repeat rres_serial rres_mpi
grep -q "drop: going on from checkpoint" "$work"/rres_mpi/run*.log ||
  { echo "no iteration went on from a checkpoint"; exit 1; }
echo "mpirun -n 2, a repeat of replicates interrupted and resumed: as the serial run"
