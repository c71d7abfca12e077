# Calibrating a powder's rolling friction to a measured angle of repose (docs/calibration.md).
# 500 non-cohesive spheres of d = 60 um with PA12's elastic properties (Table 1) and
# sliding friction 0.5, filled into a tube of 220 um radius on a 1.2 mm plate, the tube
# lifted at 50 mm/s. The rolling friction mu_r is fitted so that the pile's angle matches a
# measured 15.0 +- 0.5 deg: a coarse grid of 3 values, then Brent's method, each value run
# with 3 seeds. One run takes about 5 s of one core; the calibration about 2 minutes on 2.
# The fitted material is written to <run>/fitted_materials.yaml, which later pipelines read
# with `materials: {include: <run>/fitted_materials.yaml}`.
pipeline: {name: calibrate_rolling_friction, seed: 1}
variables:
  mu_r: 0.15
materials:
  beads: {preset: PA12, surface_energy: 0 mJ/m^2, rolling_friction: mu_r}
nodes:
  fill:
    module: powder_generator
    params:
      material: beads
      polymer_count: 500
      size_distribution: fixed
      size: 60 um
      small_size_limit: 100 um
      small_size_shapes: 1
      region_x: [-154 um, 154 um]
      region_y: [-154 um, 154 um]
      region_z_min: 0 um
      solid_fraction: 45 %
  aor:
    module: aor
    inputs: {powder: fill.particles}
    params:
      material: beads
      cohesion: false
      tube_radius: 220 um
      plate_radius: 1.2 mm
      lift_speed: 50 mm/s
      settle_min: 2 ms
      settle_max: 15 ms
      dt_rule: rayleigh
      settle_on: kinetic_energy
      settle_ke: 1e-13 J

calibrate:
  parameters:
    mu_r: [0.02, 0.4]             # the variable the material reads
  targets:
    - {metric: aor.angle_of_repose_deg, value: 15.0, tolerance: 0.5}
  replicates: 3
  grid: 3
  max_evaluations: 15
