# A small drop of PA12 clumps and glass fibres onto a plate, for the post-processing test
# (tests/cli/read_bed_python.sh): docs/examples/read_bed.py reads its bed_final.h5 with
# h5py, and its counts, time and kinetic energy must be the run's own metrics; its
# export/bed.glb is checked by the Khronos glTF validator (tests/cli/gltf_validate.sh).
pipeline: {name: post_processing, seed: 5}
nodes:
  cloud:
    module: powder_generator
    params:
      polymer_count: 40
      size_distribution: fixed
      size: 50 um
      small_size_limit: 30 um
      fibre_weight_fraction: 10 %
      fibre_diameter: 11 um
      fibre_length_mean: 110 um
      fibre_length_sd: 10 um
      fibre_length_min: 90 um
      fibre_length_max: 130 um
      region_x: [0 um, 300 um]
      region_y: [0 um, 300 um]
      region_z_min: 20 um
      solid_fraction: 20 %
  drop:
    module: dem
    inputs: {particles: cloud.particles}
    params:
      duration: 1 ms
      output_interval: 0.5 ms
      periodic_x: true
      periodic_y: true
      domain_max: [300 um, 300 um, 0 um]
      snapshots: false
      walls:
        - {name: plate, shape: plane, position: [0 um, 0 um, 0 um]}
  export:
    module: export
    inputs: {bed: drop.bed}
    params: {vdb: false, hdf5: false, vti: false, vtp: false, liggghts: false}
