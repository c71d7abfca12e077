# Four independent iterations of a repeat (no output feeds an input): each doses its own
# PA12 clumps (seeded by its node paths) over a cloud made once outside the repeat, and
# drops the lot onto a plate. For tests/cli/mpi_sweep.sh: under mpirun the iterations run
# over the ranks, and every iteration's files, the iteration table and the metrics must
# be the serial run's, byte for byte.
pipeline: {name: mpi_repeat, seed: 11}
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
  replicates:
    repeat: 4
    variables: {count_k: 30 + 10 * index}
    inputs: {base: cloud.particles}
    nodes:
      dose:
        module: powder_generator
        inputs: {base: replicates.base}
        params:
          polymer_count: count_k
          size_distribution: fixed
          size: 50 um
          small_size_limit: 100 um
          region_x: [0 um, 300 um]
          region_y: [0 um, 300 um]
          region_z_min: 200 um
          solid_fraction: 20 %
      drop:
        module: dem
        inputs: {particles: dose.particles}
        params:
          duration: 4 ms
          output_interval: 1 ms
          periodic_x: true
          periodic_y: true
          domain_max: [300 um, 300 um, 0 um]
          snapshots: false
          walls:
            - {name: plate, shape: plane, position: [0 um, 0 um, 0 um]}
    outputs: {bed: drop.bed}
  # The last iteration's bed, after the repeat, as a serial run hands it on.
  after:
    module: dem
    inputs: {particles: replicates.bed}
    params:
      duration: 0.3 ms
      output_interval: 0.1 ms
      periodic_x: true
      periodic_y: true
      domain_max: [300 um, 300 um, 0 um]
      snapshots: false
      walls:
        - {name: plate, shape: plane, position: [0 um, 0 um, 0 um]}
