# powderbed quickstart: the spec's spreading process (Section 3.2) end to end on a small
# scale, with a layer that is steady over the part that is measured; about 80 s on one
# core of this 2-core machine (fewer than 2,048 bodies run on one thread).
#   1. pile:   480 PA12 multi-sphere particles (60 um, the spec's first five shapes) as a
#              cloud at solid fraction 0.45 over the first millimetre of substrate, held
#              at the rear by a back wall;
#   2. spread: the cloud falls into a pile (3 ms), the spec's counter-rotating roller
#              (R = 10 mm, v = 0.1 m/s, omega = v / R) starts where it first touches the
#              pile and spreads it at a gap of H = 120 um over 3 mm of substrate, periodic
#              over 0.2 mm in y; the layer settles. The first millimetre is the start-up
#              (where the pile stood); over the next 2 mm the roller lays a steady layer
#              while the rest of the powder goes before it and falls off the far end;
#   3. analyse: over x = 1000-2750 um, where the layer is steady: packing density (Eq.
#              17, exact and on the voxel grid), ray-traced height profile and roughness
#              (Eq. 18), coordination number (Eq. 19), porosity, voids, on OpenVDB grids;
#   4. export: the layer for ParaView (.vti, .vtp, .xdmf), OpenVDB (.vdb), glTF (.glb)
#              and melt-pool codes (LIGGGHTS dump, CSV particle list), docs/bed-export.md.
# Results: runs/quickstart-<time>/metrics.json (bodies in the bed and pushed off, roller
# force, packing density, roughness, ...), spread/timeseries.csv (roller force,
# coordination number, kinetic energy against roller travel), spread/bed_final.h5 (the
# layer, docs/bed-file.md), analyse/*.csv (height profile and map, porosity profile,
# voids) and export/bed*. The README says what the layer looks like.
# The spec's full case with glass fibres is pipelines/spread_single_layer.yaml (hours:
# fibres need dt = 5e-9 s); see docs/spreading.md.
pipeline:
  name: quickstart
  seed: 3

variables:
  H: 120 um        # layer thickness: the roller's gap above the substrate
  width: 200 um    # periodic width (the spec: 650 um; 2 neighbour cells at least)

nodes:
  pile:
    module: powder_generator
    params:
      material: PA12
      polymer_count: 480
      size_distribution: fixed
      size: 60 um
      small_size_limit: 100 um     # 60 um is below it: only the spec's first five shapes
      region_x: [20 um, 1000 um]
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
      domain_x: [0 um, 3000 um]
      width: width
      settle_max: 3 ms
      settle_min: 1 ms
      output_interval: 0.5 ms
      back_wall: box               # holds the pile's rear (x = 0) while it settles

  # 3. analyse: Eqs. (17)-(19) and the porosity on OpenVDB grids, over the substrate
  #    between x = 1000 and 2750 um: past the pile's start-up, clear of the far edge.
  analyse:
    module: bed_analyser
    inputs:
      bed: spread.bed
    params:
      x_range: [1000 um, 2750 um]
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
