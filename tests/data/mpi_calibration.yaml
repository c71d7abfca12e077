# A small calibration for the MPI test (tests/cli/mpi_sweep.sh): the generator's solid
# fraction fitted to a region height (which it sets as the volume of the clumps over the
# fraction and the footprint), two seeds per evaluation. Under mpirun the evaluations'
# runs are spread over the ranks; calibration.csv must be the serial run's.
pipeline: {name: mpi_calibration, seed: 3}
nodes:
  cloud:
    module: powder_generator
    params:
      polymer_count: 60
      size_distribution: fixed
      size: 50 um
      small_size_limit: 100 um
      region_x: [0 um, 300 um]
      region_y: [0 um, 300 um]
      region_z_min: 20 um
      solid_fraction: 30 %
calibrate:
  parameters:
    cloud.solid_fraction: [15 %, 35 %]
  targets:
    - {metric: cloud.region_height, value: 0.00012, tolerance: 0.000001}
  replicates: 2
  grid: 3
  max_evaluations: 20
