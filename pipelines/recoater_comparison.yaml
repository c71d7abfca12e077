# The layer each recoater leaves in the steady state (docs/spreading.md, "The layer it
# leaves"): 900 cohesive PA12 spheres of d = 50 um (Table 1) spread at H = 150 um = 3 d
# (the spec's 150 um over its D50 of 56 um) at 0.1 m/s over 3 mm of substrate, 0.2 mm
# periodic width; the bed is measured over x = 1.0-2.5 mm, after 3 mm or more of roller
# travel (the spec: stable after about 2 mm). Four cases: the spec's counter-rotating
# roller (R = 10 mm, omega = v / R), a forward-rolling one, one that does not turn, and a
# blade with a 50 um edge radius. About 4 minutes on 2 cores; summary.csv and the sweep's
# report.html compare packing density, mean height and roughness.
pipeline:
  name: recoater_comparison
  seed: 7

variables:
  H: 150 um

nodes:
  pile:
    module: powder_generator
    params:
      polymer_count: 900
      size_distribution: fixed
      size: 50 um
      small_size_limit: 100 um
      small_size_shapes: 1          # spheres only
      region_x: [200 um, 1200 um]
      region_y: [0 um, 200 um]
      region_z_min: 0 um
      solid_fraction: 45 %

  spread:
    module: spread
    inputs:
      powder: pile.particles
    params:
      recoater: roller
      rotation: counter
      blade_edge_radius: 50 um
      layer_thickness: H
      domain_x: [0 um, 3000 um]
      width: 200 um
      end_x: 3000 um
      settle_max: 8 ms
      settle_min: 1 ms
      output_interval: 0.5 ms

  analyse:
    module: bed_analyser
    inputs:
      bed: spread.bed
    params:
      x_range: [1000 um, 2500 um]
      layer_thickness: H

  render:
    module: render
    inputs:
      bed: spread.bed
      grids: analyse.grids
      timeseries: spread.timeseries
      profile: analyse.profile

sweep:
  mode: zip
  parameters:
    spread.recoater: [roller, roller, roller, blade]
    spread.rotation: [counter, forward, none, counter]
