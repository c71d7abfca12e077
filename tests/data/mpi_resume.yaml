# Four dem cases of a few seconds each for the MPI resume test (tests/cli/mpi_sweep.sh):
# stopped with SIGINT to mpirun while cases are running, then `mpirun -n 2 powderbed run
# --resume`, the run must end as the serial run does, byte for byte. Each case runs about
# 2 s here, so that the cases after the first are still running when mpirun has passed
# the signal on (it takes some 0.5 s).
pipeline: {name: mpi_resume, seed: 7}
nodes:
  cloud:
    module: powder_generator
    params:
      polymer_count: 100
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
      duration: 12 ms
      output_interval: 0.5 ms
      periodic_x: true
      periodic_y: true
      domain_max: [300 um, 300 um, 0 um]
      snapshots: false
      walls:
        - {name: plate, shape: plane, position: [0 um, 0 um, 0 um]}
sweep:
  parameters:
    cloud.polymer_count: [100, 80, 90, 70]
