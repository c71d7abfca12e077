# Angle of repose of monodisperse spheres: the case run both here and in LIGGGHTS
# (validation/liggghts/aor_spheres/run.sh), the test Aor.MonodisperseSpheres*.
# 1,200 non-cohesive spheres of d = 60 um with the spec's PA12 properties (Table 1:
# E = 3.9 MPa, nu = 0.39, e = 0.5, mu = 0.5) and rolling friction mu_r = 0.2 (constant
# directional torque, LIGGGHTS' `rolling_friction cdt`), tube and plate of the same
# material; the tube (R = 400 um) is lifted at 20 mm/s.
pipeline: {name: aor_spheres, seed: 11}
materials:
  beads: {preset: PA12, surface_energy: 0 mJ/m^2, rolling_friction: 0.2}
nodes:
  fill:
    module: powder_generator
    params:
      material: beads
      polymer_count: 1200
      size_distribution: fixed
      size: 60 um
      small_size_limit: 100 um
      small_size_shapes: 1
      region_x: [-255 um, 255 um]
      region_y: [-255 um, 255 um]
      region_z_min: 0 um
      solid_fraction: 45 %
  fill_export:
    module: export
    inputs: {bed: fill.particles}
    params: {vdb: false, hdf5: false, vti: false, vtp: false, liggghts: false, prefix: fill}
  aor:
    module: aor
    inputs: {powder: fill.particles}
    params:
      material: beads
      cohesion: false
      tube_radius: 400 um
      plate_radius: 2 mm
      lift_speed: 20 mm/s
      settle_min: 5 ms
      settle_max: 40 ms
      settle_on: kinetic_energy     # as the LIGGGHTS side ends its settle
      settle_ke: 1e-13 J
