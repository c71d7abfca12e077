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
trap 'rm -rf "$work"' EXIT
# CI runs as root; Open MPI refuses that unless told.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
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
