# Issue 15, item 5: does a larger time step change the spec's results? The Figure 7 case
# (pipelines/spread_single_layer.yaml) reduced to a 0.34 mm periodic width with the same
# powder per width (4,500 x 0.34 / 0.65 = 2,354 PA12 clumps, fibres at w = 20 %: the same
# pile height), at the spec's step (Eqs. 15-16: 5.07e-9 s), 2x and 3x it, 3 seeds each
# (the powder differs per seed; the pile cache cannot share piles across steps). The
# issue asked for 0.2 mm: a periodic axis needs 3 neighbour cells of the largest contact
# sphere's diameter plus the skin, and seed 3's cloud has a 111.5 um sphere (cell 112 um,
# 0.337 mm); 0.2 mm failed at the spread's start. Uncut, seed 2's cloud has a 149 um
# sphere and needs 0.449 mm, so the size table is cut at 105 um here, as in the reduced
# studies (every contact sphere then fits 3 cells across 0.317 mm;
# docs/paper-reproduction.md).
# Compare packing density, roughness, coordination number and the roller force's peak
# and mean against the seed-to-seed scatter (summary.csv). Started 2026-12-16 on this
# machine in the background (one thread, one case at a time; resume with --resume):
#   build/bin/powderbed run pipelines/dt_convergence.yaml --out runs/dt_convergence -j1 --threads 1
pipeline:
  name: dt_convergence
  seed: 1

variables:
  H: 150 um
  width: 340 um

sweep:
  mode: grid
  parameters:
    # Seed outermost, the largest step first: each seed's three steps finish together
    # (a whole comparison per seed), the cheap ones first.
    pipeline.seed: [1, 2, 3]
    spread.dt: {values: [1.521e-8, 1.014e-8, 5.07e-9], unit: s}

nodes:
  cloud:
    module: powder_generator
    params:
      polymer_count: 2354
      size_max: 105 um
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
      # The explicit steps are checked against 0.2 x the Rayleigh time (1.81e-8 s here);
      # the spec's rule would refuse 2x and 3x its own estimate.
      dt_rule: rayleigh
      settle_max: 30 ms
      output_interval: 0.1 ms

  analyse:
    module: bed_analyser
    inputs:
      bed: spread.bed
    params:
      x_range: [1500 um, 4500 um]
      layer_thickness: H
