# Angle-of-repose calibration (spec Section 3.1, Figures 4-5): PA12 with glass fibres of
# the calibration case (11 um diameter, 122 um mean length) filled into a tube standing
# on a circular plate; the tube is lifted, the powder forms a pile, and the angle is
# fitted to the pile's surface in 8 sectors. One case per fibre weight fraction
# w = 0, 10, 20, 30 %; summary.csv gathers angle_of_repose_deg per case. Long runs
# (fibres need dt ~ 7e-9 s).
#
# The tube is filled to about its diameter: 8,500 clumps of the default table (2.55e-14
# m3 each) are 0.43 mm of solid over the 400 um tube's 0.50 mm2, some 0.8 mm of powder.
# Until 2026-12-18 it put 2,000 into a 1 mm tube: a slab under 0.1 mm thick that no lift
# could turn into a pile (docs/paper-reproduction.md, "The full AoR variant's tube"; the
# aor module warns of such a fill).
pipeline:
  name: aor
  seed: 1

variables:
  tube: 400 um

nodes:
  fill:
    module: powder_generator
    params:
      polymer_count: 8500
      fibre_weight_fraction: 20 %
      fibre_diameter: 11 um
      fibre_length_distribution: normal
      fibre_length_mean: 122 um
      fibre_length_sd: 15 um
      fibre_length_min: 80 um
      fibre_length_max: 160 um
      region_x: [-0.5 * tube, 0.5 * tube]   # corners (283 um) inside the tube with room for 190 um particles
      region_y: [-0.5 * tube, 0.5 * tube]
      region_z_min: 0 um
      solid_fraction: 40 %

  aor:
    module: aor
    inputs:
      powder: fill.particles
    params:
      tube_radius: tube
      plate_radius: 4 * tube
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
