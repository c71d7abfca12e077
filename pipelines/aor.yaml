# Angle-of-repose calibration (spec Section 3.1, Figures 4-5): PA12 with glass fibres of
# the calibration case (11 um diameter, 122 um mean length) filled into a tube standing
# on a circular plate; the tube is lifted, the powder forms a pile, and the angle is
# fitted to the pile's surface in 8 sectors. One case per fibre weight fraction
# w = 0, 10, 20, 30 %; summary.csv gathers angle_of_repose_deg per case. Long runs
# (fibres need dt ~ 7e-9 s).
pipeline:
  name: aor
  seed: 1

variables:
  tube: 1 mm

nodes:
  fill:
    module: powder_generator
    params:
      polymer_count: 2000
      fibre_weight_fraction: 20 %
      fibre_diameter: 11 um
      fibre_length_distribution: normal
      fibre_length_mean: 122 um
      fibre_length_sd: 15 um
      fibre_length_min: 80 um
      fibre_length_max: 160 um
      region_x: [-0.6 * tube, 0.6 * tube]   # corners inside the tube with room for 190 um particles
      region_y: [-0.6 * tube, 0.6 * tube]
      region_z_min: 0 um
      solid_fraction: 40 %

  aor:
    module: aor
    inputs:
      powder: fill.particles
    params:
      tube_radius: tube
      plate_radius: 3 * tube
      lift_speed: 10 mm/s
      settle_max: 50 ms

  # The pile from the side and above (Figure 5); the sweep's report.html charts
  # angle_of_repose_deg against the fibre fraction.
  render:
    module: render
    inputs:
      bed: aor.bed
    params:
      views: 3d, side, top

sweep:
  mode: grid
  parameters:
    fill.fibre_weight_fraction: [0 %, 10 %, 20 %, 30 %]
