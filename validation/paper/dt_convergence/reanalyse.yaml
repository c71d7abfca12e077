# The dt study's finished beds analysed again (validation/paper/dt_convergence/README.md):
# the same box as pipelines/dt_convergence.yaml's analyser, with the packing profile
# along x. One case per finished case of the study (the git-ignored run folder of this
# machine, relative to this file):
#   build/bin/powderbed run validation/paper/dt_convergence/reanalyse.yaml --out /tmp/dt_reanalyse
pipeline:
  name: dt_reanalyse
  seed: 1

nodes:
  bed:
    module: load_bed
    params:
      file: ../../../runs/dt_convergence/case_000/spread/bed_final.h5
  analyse:
    module: bed_analyser
    inputs:
      bed: bed.bed
    params:
      x_range: [1500 um, 4500 um]
      layer_thickness: 150 um
      voids: false

sweep:
  mode: grid
  parameters:
    bed.file:
      - ../../../runs/dt_convergence/case_000/spread/bed_final.h5
      - ../../../runs/dt_convergence/case_001/spread/bed_final.h5
      - ../../../runs/dt_convergence/case_002/spread/bed_final.h5
      - ../../../runs/dt_convergence/case_003/spread/bed_final.h5
      - ../../../runs/dt_convergence/case_004/spread/bed_final.h5
      - ../../../runs/dt_convergence/case_005/spread/bed_final.h5
      - ../../../runs/dt_convergence/case_006/spread/bed_final.h5
