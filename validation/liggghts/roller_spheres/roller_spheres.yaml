# One roller pass over non-cohesive spheres: the case run both here and in LIGGGHTS
# (validation/liggghts/roller_spheres/run.sh), the test Spread.RollerPassMatchesLiggghts.
# 1,625 spheres of d = 60 um with the spec's PA12 properties (Table 1: E = 3.9 MPa,
# nu = 0.39, e = 0.5, mu = 0.5) and rolling friction mu_r = 0.2 (LIGGGHTS' `rolling_friction
# cdt`), no cohesion; substrate, roller and back wall of 316L (Table 1: E = 386 MPa,
# nu = 0.30, e = 0.64, mu = 0.6) with the same mu_r. The cloud falls against a box back
# wall and settles for 25 ms; the spec's counter-rotating roller (R = 10 mm, v = 0.1 m/s,
# omega = -v / R) passes at H = 120 um from x = -3.1 mm over the 3 mm substrate, periodic
# over the spec's 0.65 mm; the layer settles for 25 ms. Fixed settle times and start, so
# that both codes run the same protocol step for step.
pipeline: {name: roller_spheres, seed: 5}
materials:
  beads: {preset: PA12, surface_energy: 0 mJ/m^2, rolling_friction: 0.2}
  steel: {preset: steel_316L, rolling_friction: 0.2}
variables:
  H: 120 um
  width: 650 um
nodes:
  fill:
    module: powder_generator
    params:
      material: beads
      polymer_count: 1625
      size_distribution: fixed
      size: 60 um
      small_size_limit: 100 um
      small_size_shapes: 1
      region_x: [20 um, 1000 um]
      region_y: [0 um, width]
      region_z_min: 0 um
      solid_fraction: 45 %
  fill_export:
    module: export
    inputs: {bed: fill.particles}
    params: {vdb: false, hdf5: false, vti: false, vtp: false, liggghts: false, prefix: fill}
  spread:
    module: spread
    inputs: {powder: fill.particles}
    params:
      recoater: roller
      roller_radius: 10 mm
      rotation: counter
      speed: 0.1 m/s
      layer_thickness: H
      domain_x: [0 um, 3000 um]
      width: width
      cohesion: false
      back_wall: box
      start_x: -3100 um            # behind either code's pile (auto: about -2.88 mm)
      recoater_material: steel
      substrate_material: steel
      back_wall_material: steel
      settle_min: 25 ms
      settle_max: 25 ms
      output_interval: 0.5 ms
  analyse:
    module: bed_analyser
    inputs: {bed: spread.bed}
    params:
      x_range: [1000 um, 2750 um]
      layer_thickness: H
      voxel_size: 1.5 um
      voids: false
