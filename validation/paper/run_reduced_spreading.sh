#!/bin/sh
# The reduced spreading studies of issue 17 (docs/paper-reproduction.md) as they run on
# the project's 2-core machine, one study per command, one thread per case:
#
#   nohup validation/paper/run_reduced_spreading.sh figure11 >> runs/figure11_reduced.out 2>&1 &
#   nohup validation/paper/run_reduced_spreading.sh figure13 >> runs/figure13_reduced.out 2>&1 &
#   nohup validation/paper/run_reduced_spreading.sh figure15 >> runs/figure15_reduced.out 2>&1 &
#
# Each starts its study in runs/<study>_reduced, or resumes it where that folder exists
# (a stop, Ctrl-C or SIGINT leaves checkpoints); `build/bin/powderbed status
# runs/<study>_reduced` says where it stands. What differs from the pipelines as shipped:
# - twice the spec's step (1.014e-8 s): the dt study (docs/dem-engine.md, "The time
#   step") finds it within the seed-to-seed scatter where the bed is full, and it halves
#   the cost; the check of the step is the Rayleigh rule's, as in that study;
# - the layer-thickness and roller-speed studies share their settled piles
#   (--cache runs/paper_reduced_cache): their pipelines differ only in the swept key;
# - the roller-speed study leaves out v = 0.1 m/s, whose cases are the layer-thickness
#   study's H = 150 um ones, and takes its seeds in the order 2, 3, 1, so that it settles
#   the piles of seeds 2 and 3 while the layer-thickness study settles seed 1's.
set -e
cd "$(dirname "$0")/../.."
B=${POWDERBED:-build/bin/powderbed}
study=$1
case "$study" in
  figure11) file=pipelines/paper/figure11_layer_thickness.yaml ;;
  figure13) file=pipelines/paper/figure13_roller_speed.yaml ;;
  figure15) file=pipelines/paper/figure15_fibre_fraction.yaml ;;
  *) echo "usage: $0 figure11|figure13|figure15" >&2; exit 2 ;;
esac
dir=runs/${study}_reduced
if [ -f "$dir/resume/invocation.txt" ]; then
  exec "$B" run --resume "$dir" --threads 1
fi
set -- --set reduced=1 --set spread.dt_rule=rayleigh --set "spread.dt=1.014e-8 s"
case "$study" in
  figure11) exec "$B" run "$file" "$@" --cache runs/paper_reduced_cache --out "$dir" --threads 1 ;;
  figure13)
    exec "$B" run "$file" "$@" --set "sweep.v=[0.05 m/s, 0.15 m/s, 0.3 m/s]" \
      --set "sweep.pipeline.seed=[2, 3, 1]" --cache runs/paper_reduced_cache --out "$dir" \
      --threads 1 ;;
  figure15) exec "$B" run "$file" "$@" --out "$dir" --threads 1 ;;
esac
