# The angle-of-repose sweep of pipelines/aor.yaml (w = 0, 10, 20, 30 % of the calibration
# fibres, 11 um x 122 um) at a scale this 2-core machine runs in about 20 minutes: 750
# PA12 clumps in a tube of 250 um radius, lifted at 50 mm/s. The size distribution is the
# log-normal through the default table's D10/D50/D90 (35.2/56/89 um) capped at 100 um,
# so that every clump fits the narrow tube. The piles are small (about 10 D50 across):
# read the angles with their standard errors.
pipeline:
  name: aor_reduced
  seed: 1

variables:
  tube: 250 um

nodes:
  fill:
    module: powder_generator
    params:
      polymer_count: 750
      size_distribution: lognormal
      d10: 35.2 um
      d50: 56 um
      d90: 89 um
      size_max: 100 um
      fibre_weight_fraction: 20 %
      fibre_diameter: 11 um
      fibre_length_distribution: normal
      fibre_length_mean: 122 um
      fibre_length_sd: 15 um
      fibre_length_min: 80 um
      fibre_length_max: 160 um
      region_x: [-0.5 * tube, 0.5 * tube]   # corners plus a 100 um clump inside the tube
      region_y: [-0.5 * tube, 0.5 * tube]
      region_z_min: 0 um
      solid_fraction: 40 %

  aor:
    module: aor
    inputs:
      powder: fill.particles
    params:
      tube_radius: tube
      plate_radius: 2 mm
      lift_speed: 50 mm/s
      settle_max: 40 ms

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
