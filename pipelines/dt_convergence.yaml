# Issue 15, item 5: does a larger time step change the spec's results? The Figure 7 case
# (pipelines/spread_single_layer.yaml) reduced to a 0.27 mm periodic width with the same
# powder per width (4,500 x 0.27 / 0.65 = 1,869 PA12 clumps, fibres at w = 20 %: the same
# pile height), at the spec's step (Eqs. 15-16: 5.07e-9 s), 2x and 3x it, 3 seeds each
# (the powder differs per seed; the pile cache cannot share piles across steps). The
# issue asked for 0.2 mm; the fibres do not allow it: a 120 um segment meets one image
# of a neighbour only while the box is over two segments and twice the reach (about 258
# um for two fibres, 120 um + 2 x (4 um + the sphere's radius + the skin) for a sphere;
# docs/dem-engine.md), and a periodic axis needs 2 neighbour cells of the largest contact
# sphere's diameter plus the skin. 0.27 mm with the size table cut at 125 um fits both
# (2 cells of 125 um + skin; 253 um + twice the skin for a sphere on a segment). Until
# 2026-12-17 (3 cells, cut at 105 um) it was 0.34 mm.
# Its clumps have the generator's default sizes: the study began before the Figure 7
# case scaled the size table by 1.27 (size_scale, 2026-12-17), and it keeps the powder it
# began with so that its cases compare (validation/paper/dt_convergence/README.md).
# Compare packing density, roughness, coordination number and the roller force's peak
# and mean against the seed-to-seed scatter (summary.csv). Started 2026-12-16 on this
# machine in the background (one thread, one case at a time; resume with --resume):
#   build/bin/powderbed run pipelines/dt_convergence.yaml --out runs/dt_convergence -j1 --threads 1
pipeline:
  name: dt_convergence
  seed: 1

variables:
  H: 150 um
  width: 270 um

sweep:
  mode: grid
  parameters:
    # Seed outermost, the largest step first (case_000: seed 1 at 3x). The cases start
    # longest first by their cost hints (bodies x steps), with -j as under mpirun: the
    # three 1x cases first. (Until 2026-12-17 a run with -j took them in index order.)
    pipeline.seed: [1, 2, 3]
    spread.dt: {values: [1.521e-8, 1.014e-8, 5.07e-9], unit: s}

nodes:
  cloud:
    module: powder_generator
    params:
      polymer_count: 1869
      size_max: 125 um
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
