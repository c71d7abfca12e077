# powderbed quickstart: the spec's spreading process (Section 3.2) end to end on a small
# scale, in about half a minute on this 2-core machine.
#   1. pile:   250 PA12 multi-sphere particles (60 um, the spec's first five shapes) as a
#              cloud at solid fraction 0.45 over the substrate;
#   2. spread: the cloud falls into a pile, the spec's counter-rotating roller (R = 10 mm,
#              v = 0.1 m/s, omega = v / R) spreads it at a gap of H = 120 um over 0.6 mm
#              of substrate, periodic over 0.3 mm in y; the layer settles.
#   3. analyse: packing density (Eq. 17, exact and on the voxel grid), ray-traced height
#              profile and roughness (Eq. 18), coordination number (Eq. 19), porosity,
#              voids, on OpenVDB grids;
#   4. export: the layer for ParaView (.vti, .vtp, .xdmf), OpenVDB (.vdb) and melt-pool
#              codes (LIGGGHTS dump, CSV particle list), docs/bed-export.md.
# Results: runs/quickstart-<time>/metrics.json (bodies in the bed and pushed off, roller
# force, packing density, roughness, ...), spread/timeseries.csv (roller force,
# coordination number, kinetic energy against roller travel), spread/bed_final.h5 (the
# layer, docs/bed-file.md), analyse/*.csv (height profile and map, porosity profile,
# voids) and export/bed*.
# The spec's full case with glass fibres is pipelines/spread_single_layer.yaml (hours:
# fibres need dt = 5e-9 s); see docs/spreading.md.
pipeline:
  name: quickstart
  seed: 3

variables:
  H: 120 um        # layer thickness: the roller's gap above the substrate
  width: 300 um    # periodic width (the spec: 650 um)

nodes:
  pile:
    module: powder_generator
    params:
      material: PA12
      polymer_count: 250
      size_distribution: fixed
      size: 60 um
      small_size_limit: 100 um     # 60 um is below it: only the spec's first five shapes
      region_x: [100 um, 450 um]
      region_y: [0 um, width]
      region_z_min: 0 um
      solid_fraction: 45 %

  spread:
    module: spread
    inputs:
      powder: pile.particles
    params:
      recoater: roller
      roller_radius: 10 mm
      rotation: counter
      speed: 0.1 m/s
      layer_thickness: H
      domain_x: [0 um, 600 um]
      width: width
      settle_max: 3 ms
      settle_min: 1 ms
      output_interval: 0.5 ms

  # 3. analyse: Eqs. (17)-(19) and the porosity on OpenVDB grids, over the substrate
  #    between x = 100 and 500 um (clear of the roller's start and the far edge).
  analyse:
    module: bed_analyser
    inputs:
      bed: spread.bed
    params:
      x_range: [100 um, 500 um]
      layer_thickness: H
      voxel_size: 1.5 um

  export:
    module: export
    inputs:
      bed: spread.bed
      grids: analyse.grids

  # 5. render: off-screen views of the layer and charts (Xvfb is started if there is no
  #    display); with the metrics they go into report.html.
  render:
    module: render
    inputs:
      bed: spread.bed
      grids: analyse.grids
      timeseries: spread.timeseries
      profile: analyse.profile
