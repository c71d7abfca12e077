# The spec's angle-of-repose study (Section 3.1, Figures 4-5): the AoR against the
# fibre fraction w = 0, 10, 20, 30 % for the calibration fibres (11 um x 122 um mean),
# PA12 filled into a tube on a circular plate, the tube lifted, the angle fitted in 8
# sectors. The size distribution is the log-normal through the default table's
# D10/D50/D90 (35.2/56/89 um), times 1.27 at full scale (the spreading studies' dose),
# capped at size_max.
#
# The reduced variant: --set reduced=1 narrows the tube (radius 500 -> 250 um) and the
# plate (3 -> 2 mm), fills it with 750 PA12 particles instead of 8,500 (0.7 of its radius
# high instead of about its diameter),
# keeps the table's sizes (not times 1.27) and caps them at 100 um instead of 242 um so
# that every clump fits the narrow tube,
# and lifts at 50 mm/s instead of 10 mm/s: pipelines/aor_reduced.yaml's scale. The piles
# are then about 10 D50 across: read the angles with their errors. Every case shares
# every parameter but w; the seed is a sweep axis (3 seeds).
pipeline:
  name: figure5_aor
  seed: 1

variables:
  reduced: 0                       # 1: the reduced variant
  # The full variant fills a 0.5 mm radius tube to about its diameter: 8,500 PA12
  # particles of 5.07e-14 m3 (the dose below) are 0.55 mm of solid over the tube's
  # 0.785 mm2, about 1 mm of powder at 0.55. Until 2026-12-18 it put 2,000 into a 1 mm
  # radius tube: a slab 0.25 mm thick in the middle that never reached the tube's wall
  # (59 um if spread over the tube). It settled to a plateau 0.2 mm high, and lifting the
  # tube changed nothing: the slab's slumped rim (pile radius 961 um) read 19.05 +- 0.52
  # deg at w = 0, an angle set by the slab, not by the powder (the aor module now warns
  # of a fill under half the tube's radius and of a pile under 1.25 of it). The reduced
  # variant is unchanged (174 um in its 250 um tube), so that its finished study stays
  # what this pipeline makes.
  tube: 500 um - 250 um * reduced
  plate: 3 mm - 1 mm * reduced
  polymers: 8500 - 7750 * reduced
  # The cloud's square inside the tube: 0.7 of its radius at full scale, 0.5 reduced.
  half: 0.5 * tube + 0.2 * tube * (1 - reduced)
  # The spec's mass per PA12 particle (the dose, docs/paper-reproduction.md): the
  # log-normal through the default table's d10/d50/d90 times 1.27 at full scale, as the
  # spreading studies' table. The reduced variant keeps the table's sizes (its tube caps
  # them at 100 um), so that its finished study (validation/paper/figure5_aor_reduced)
  # stays what this pipeline makes.
  size_scale: 1.27 - 0.27 * reduced
  cap: (1 - reduced) * 190 um * size_scale + reduced * 100 um
  lift: 10 mm/s + 40 mm/s * reduced
  w: 20 %

nodes:
  fill:
    module: powder_generator
    params:
      polymer_count: polymers
      size_distribution: lognormal
      d10: 35.2 um * size_scale
      d50: 56 um * size_scale
      d90: 89 um * size_scale
      size_max: cap
      fibre_weight_fraction: w
      fibre_diameter: 11 um
      fibre_length_distribution: normal
      fibre_length_mean: 122 um
      fibre_length_sd: 15 um
      fibre_length_min: 80 um
      fibre_length_max: 160 um
      region_x: [-half, half]
      region_y: [-half, half]
      region_z_min: 0 um
      solid_fraction: 40 %

  aor:
    module: aor
    inputs:
      powder: fill.particles
    params:
      tube_radius: tube
      plate_radius: plate
      lift_speed: lift
      settle_max: 50 ms

  render:
    module: render
    inputs:
      bed: aor.bed
    params:
      views: 3d, side, top

sweep:
  mode: grid
  parameters:
    w: [0 %, 10 %, 20 %, 30 %]
    pipeline.seed: [1, 2, 3]
