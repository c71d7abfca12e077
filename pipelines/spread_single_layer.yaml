# The spec's Figure 7 case (Section 3.2): 4,500 PA12 particles with glass fibres at
# w = 20 % (the spec's 4,561; 4,448 here) as a cloud at solid fraction 0.45, dropped
# onto a steel substrate into a pile, spread by a counter-rotating roller (R = 10 mm,
# v = 0.1 m/s, omega = v / R) at a gap of H = 150 um, periodic in y over the spec's
# 0.65 mm width. A long run: see the estimate in docs/paper-reproduction.md (12-20 h on
# one thread of this machine with the spec's powder).
pipeline:
  name: spread_single_layer
  seed: 1

variables:
  H: 150 um
  width: 650 um

nodes:
  cloud:
    module: powder_generator
    params:
      polymer_count: 4500
      # The spec's mass per PA12 particle (docs/paper-reproduction.md, "The dose"): the
      # table's sizes times 1.27, so that 4,500 particles hold the spec's powder and
      # w = 20 % makes about its 4,561 fibres (4,448).
      size_scale: 1.27
      fibre_weight_fraction: 20 %
      fibre_diameter: 8 um
      fibre_length_min: 80 um
      fibre_length_max: 120 um
      region_x: [500 um, 1500 um]
      region_y: [0 um, width]
      region_z_min: 0 um
      solid_fraction: 45 %

  spread:
    module: spread
    inputs:
      powder: cloud.particles
    params:
      recoater: roller
      roller_radius: 10 mm
      rotation: counter
      speed: 0.1 m/s
      layer_thickness: H
      domain_x: [0 um, 5000 um]
      width: width
      settle_max: 30 ms
      output_interval: 0.1 ms
      # Figure 7 is the process mid-pass: bed files with the roller at about 0.2, 1.7
      # and 3.2 mm of the substrate (the pass starts after the pile's 30 ms settle, from
      # x = -1.3 mm at 0.1 m/s); render with `powderbed view` (docs/spreading.md).
      snapshot_times: [45 ms, 60 ms, 75 ms]

  # The bed behind the pile's start, as the spec measures it (Eqs. 17-19, Figure 11),
  # exported for melt-pool codes, and drawn as Figures 7 and 10; slab y0-y1 as Fig. 7(c).
  analyse:
    module: bed_analyser
    inputs:
      bed: spread.bed
    params:
      x_range: [1500 um, 4500 um]
      layer_thickness: H
      profile_y: [325 um, 500 um]
  export:
    module: export
    inputs:
      bed: spread.bed
      grids: analyse.grids
  render:
    module: render
    inputs:
      bed: spread.bed
      grids: analyse.grids
      timeseries: spread.timeseries
      profile: analyse.profile
    params:
      slab_y: [325 um, 500 um]
