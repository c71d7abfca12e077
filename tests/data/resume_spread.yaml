# 120 PA12 clumps dropped into a pile and spread by the spec's roller: all three phases
# (the pile settling, the pass, the layer settling) in about 10 s on one core. Used by
# tests/modules/resume_test.cpp and tests/cli/resume_after_kill.sh.
pipeline: {name: resume_spread, seed: 3}
nodes:
  pile:
    module: powder_generator
    params:
      polymer_count: 120
      size_distribution: fixed
      size: 60 um
      small_size_limit: 100 um
      region_x: [100 um, 300 um]
      region_y: [0 um, 300 um]
      region_z_min: 0 um
      solid_fraction: 45 %
  spread:
    module: spread
    inputs: {powder: pile.particles}
    params:
      layer_thickness: 120 um
      domain_x: [0 um, 450 um]
      width: 300 um
      settle_max: 2 ms
      settle_min: 1 ms
      settle_on: kinetic_energy
      settle_ke: 1e-12 J
      output_interval: 0.5 ms
