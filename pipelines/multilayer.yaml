# Layer-by-layer recoating: a first pile is spread; then, three times, a dose is placed
# on top of the bed ahead of the roller, the roller (raised by H per layer) spreads it,
# and the layers below 2 H under the surface are frozen. Every layer's bed is saved
# (layers/00k/spread/bed_final.h5), measured (layers/00k/analyse: packing density,
# roughness, porosity per layer, voids) and exported for melt-pool codes
# (layers/00k/export). PA12 with 20 wt% glass fibres, a 2 mm substrate.
pipeline:
  name: multilayer
  seed: 1

variables:
  H: 150 um
  width: 650 um

nodes:
  first:
    module: powder_generator
    params:
      polymer_count: 1500
      fibre_weight_fraction: 20 %
      region_x: [200 um, 900 um]
      region_y: [0 um, width]
      region_z_min: 0 um
      solid_fraction: 45 %

  layers:
    repeat: 3
    inputs:
      powder: first.particles
    nodes:
      spread:
        module: spread
        inputs:
          powder: layers.powder
        params:
          layer_thickness: H
          layer_index: index
          domain_x: [0 um, 2000 um]
          width: width
          freeze_depth: 2 * H
          settle_max: 20 ms
      analyse:
        module: bed_analyser
        inputs:
          bed: spread.bed
        params:
          x_range: [1000 um, 1900 um]   # behind the dose region, clear of the far edge
          layer_thickness: H            # box top: (layer + 1) H
      export:
        module: export
        inputs:
          bed: spread.bed
          grids: analyse.grids
      render:
        module: render
        inputs:
          bed: spread.bed
          grids: analyse.grids
          timeseries: spread.timeseries
          profile: analyse.profile
        params:
          views: 3d, top, slab, fibres
      dose:
        module: powder_generator
        inputs:
          base: spread.bed
        params:
          polymer_count: 1500
          fibre_weight_fraction: 20 %
          region_x: [200 um, 900 um]
          region_y: [0 um, width]
          solid_fraction: 45 %
    outputs:
      powder: dose.particles
