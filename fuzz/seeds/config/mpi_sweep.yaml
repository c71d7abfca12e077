# Four small dem cases (a cloud of PA12 clumps falling onto a plate in a periodic box),
# unequal in cost, for the MPI sweep test (tests/cli/mpi_sweep.sh): the ranks must give
# the serial run's summary.csv and bed files, byte for byte.
pipeline: {name: mpi_sweep, seed: 7}
nodes:
  cloud:
    module: powder_generator
    params:
      polymer_count: 40
      size_distribution: fixed
      size: 50 um
      small_size_limit: 100 um
      region_x: [0 um, 300 um]
      region_y: [0 um, 300 um]
      region_z_min: 20 um
      solid_fraction: 30 %
  drop:
    module: dem
    inputs: {particles: cloud.particles}
    params:
      duration: 1.5 ms
      output_interval: 0.5 ms
      periodic_x: true
      periodic_y: true
      domain_max: [300 um, 300 um, 0 um]
      snapshots: false
      walls:
        - {name: plate, shape: plane, position: [0 um, 0 um, 0 um]}
sweep:
  parameters:
    cloud.polymer_count: [40, 100, 70, 55]
