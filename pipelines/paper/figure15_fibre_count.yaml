# The fibre-fraction study with the spec's fibre counts (issue 17, item 6): the spec's
# 4,500 PA12 particles and 4,561 fibres at w = 20 % put n(w) = 4,561 x 4 w / (1 - w)
# fibres beside the PA12: 0, 960, 2,027, 4,561, 12,163 for w = 0, 5, 10, 20, 40 %. The
# generator's w, as it comes out, is the metric cloud.fibre_weight_fraction. (Even
# counts, 2,028 and 4,562 and 12,164, so that the reduced variant's half is whole.)
# With the dose (size_scale 1.27) these counts and figure15_fibre_fraction.yaml's w give
# the same powder to within the seed-to-seed scatter, so that file is the one run as the
# study; this one checks the count against w (docs/paper-reproduction.md, "The fibre
# count").
#
# The reduced variant: --set reduced=1 halves the periodic width (650 -> 325 um, still
# 2.7 of the longest fibres) and the particle count with it, so the pile keeps its
# height and length and the substrate its 5 mm; what changes is the statistics across
# the width (half the particles in every cross-section: larger seed-to-seed scatter)
# and the fibres' room to lie across y. Every case of the study shares every parameter
# but the swept one; the seed is a sweep axis (3 seeds). Cost on this project's 2-core
# machine, one thread per case: docs/paper-reproduction.md.
pipeline:
  name: figure15_fibre_count
  seed: 1

variables:
  reduced: 0              # 1: the reduced variant (half the width and the particles)
  H: 150 um
  v: 0.1 m/s
  width: 650 um - 325 um * reduced
  polymers: 4500 - 2250 * reduced
  # The dose (docs/paper-reproduction.md, "The dose"; chosen 2026-12-18): 1.27 gives
  # the spec's mass per PA12 particle, so its count holds the spec's powder and, at a
  # weight fraction, about its fibre count (4,448 of the spec's 4,561 at w = 20 %). The
  # table read as laser diffraction's volume-equivalent sizes instead (size_measure:
  # equivalent, each shape given its sphere's volume) gives the same mass per particle.
  # 1 (the table as it is) gives half the spec's powder, spent by x = 3.5 mm.
  size_scale: 1.27
  fibres: 4561            # at full scale; the reduced variant has half

nodes:
  cloud:
    module: powder_generator
    params:
      polymer_count: polymers
      # Reduced: the size table cut at 150 um, so that every contact sphere fits 2
      # neighbour cells across 325 um and a 120 um fibre segment meets one image of
      # it only (uncut, the table's 190.55 um needs 382 um); full: 200 um, above the
      # table (no cut). (Cut at 105 um until 2026-12-17, when the search needed 3 cells.)
      # With size_scale, the full variant's bound scales with the table (still no cut);
      # the reduced one keeps its 150 um, which the neighbour cells need (at 1.27 it
      # leaves out the scaled table's top 2.0 % by volume).
      size_max: (1 - reduced) * 200 um * size_scale + reduced * 150 um
      size_scale: size_scale
      fibre_count: fibres * (1 - 0.5 * reduced)
      fibre_diameter: 8 um
      fibre_length_min: 80 um
      fibre_length_max: 120 um
      region_x: [500 um, 1500 um]
      region_y: [0 um, width]
      region_z_min: 0 um
      # 30 %, not the 45 % of the other studies: a cloud with many fibres cannot be
      # packed that densely (at 45 % the w = 40 % clouds of seeds 1 and 2 jammed in the
      # generator's compression, reduced variant; at 35 % the spec's 12,164 fibres,
      # reduced to 6,082, did too; 30 % holds both; 2026-12-17). The same for every w,
      # so that only w changes: the cloud starts taller and falls further into its pile.
      solid_fraction: 30 %

  spread:
    module: spread
    inputs:
      powder: cloud.particles
    params:
      recoater: roller
      roller_radius: 10 mm
      rotation: counter
      speed: v
      layer_thickness: H
      domain_x: [0 um, 5000 um]
      width: width
      settle_max: 30 ms
      output_interval: 0.1 ms

  # The bed behind the pile's start, as the spec measures it (Eqs. 17-19).
  analyse:
    module: bed_analyser
    inputs:
      bed: spread.bed
    params:
      x_range: [1500 um, 4500 um]
      layer_thickness: H
      profile_y: [0.5 * width, 0.77 * width]
  render:
    module: render
    inputs:
      bed: spread.bed
      grids: analyse.grids
      timeseries: spread.timeseries
      profile: analyse.profile
    params:
      slab_y: [0.5 * width, 0.77 * width]

sweep:
  mode: grid
  parameters:
    fibres: [0, 960, 2028, 4562, 12164]
    pipeline.seed: [1, 2, 3]
