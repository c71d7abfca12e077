# The spec's calibration (Section 3.1): the glass fibres' coefficient of restitution and
# coefficient of friction, which cannot be measured on the fibres themselves, are fitted
# so that the angle of repose of the composite powder matches the experiment at
# w = 10, 20 and 30 %. The set-up is figure5_aor.yaml's (the calibration fibres,
# 11 um x 122 um; PA12 from the log-normal through D10/D50/D90, times 1.27 at full
# scale; the tube lifted off a circular plate); --set reduced=1 takes its reduced
# variant.
#
# The spec gives its measured angles only as photographs (Figure 5), so the targets are
# required variables: give the angles you measured, in degrees, and their error:
#
#   powderbed run pipelines/paper/calibrate_glass_fibre.yaml --set reduced=1 \
#       --set aor_w10=.. --set aor_w20=.. --set aor_w30=.. --set aor_error=..
#
# Cost: one reduced run at w = 10 % is about 45 min of one core here, so an evaluation
# (3 fractions x 3 seeds) is about 7 core-hours and the calibration 70-100 core-hours:
# run it under mpirun on a cluster (docs/calibration.md, docs/cluster.md).
pipeline:
  name: calibrate_glass_fibre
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
  aor_w10: required                # measured angle of repose at w = 10 %, deg
  aor_w20: required                # at w = 20 %
  aor_w30: required                # at w = 30 %
  aor_error: required              # the measurement's error, deg (the tolerance)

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

calibrate:
  method: bobyqa
  parameters:
    # Table 1's values (0.65, 0.6) are the spec's result; the search starts elsewhere.
    materials.glass_fibre.restitution: {min: 0.3, max: 0.95, start: 0.5}
    materials.glass_fibre.friction: {min: 0.2, max: 0.9, start: 0.4}
  targets:
    - {metric: aor.angle_of_repose_deg, value: aor_w10, tolerance: aor_error, set: {w: 10 %}}
    - {metric: aor.angle_of_repose_deg, value: aor_w20, tolerance: aor_error, set: {w: 20 %}}
    - {metric: aor.angle_of_repose_deg, value: aor_w30, tolerance: aor_error, set: {w: 30 %}}
  replicates: 3
  grid: 0
  max_evaluations: 16
