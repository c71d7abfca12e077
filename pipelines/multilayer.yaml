# Layer-by-layer recoating, dosed as PBF machines dose: a first pile is spread; then,
# three times, a dose is placed on top of the bed ahead of the roller, the roller (raised
# by H per layer) spreads it, and the layers below 2 H under the surface are frozen. Each
# dose, the first pile's too, is dose_factor x the layer's volume over the substrate
# (layer_length x width x H) of powder at the cloud's solid fraction (bulk powder, 45 %);
# PBF machines dose 1.2-2 times the layer. Every layer's bed is saved
# (layers/00k/spread/bed_final.h5), measured (layers/00k/analyse: packing density,
# roughness, mean height, porosity per layer, voids), exported for melt-pool codes
# (layers/00k/export); layers/iterations.csv and the report's "Per iteration" table give
# every layer's numbers side by side (bodies kept and lost: spread.bodies_in_bed,
# spread.bodies_left_domain, spread.bodies_lost_behind). After the last layer the whole
# stack is measured (stack: porosity of every layer, stack_export/bed_grids.* the porosity
# field over all of it). PA12 with 20 wt% glass fibres, a 2 mm substrate: hours (fibres
# need dt = 5e-9 s); --set "w=0 %" --set "width=300 um" runs without fibres.
pipeline:
  name: multilayer
  seed: 1

variables:
  H: 150 um
  width: 650 um
  w: 20 %               # fibre weight fraction
  dose_factor: 1.5      # powder per dose, in layer volumes
  layer_length: 2 mm    # the substrate (domain_x)
  dose: dose_factor * layer_length * width * H

nodes:
  first:
    module: powder_generator
    params:
      powder_volume: dose
      fibre_weight_fraction: w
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
          domain_x: [0 um, layer_length]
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
          powder_volume: dose
          fibre_weight_fraction: w
          region_x: [200 um, 900 um]
          region_y: [0 um, width]
          solid_fraction: 45 %
    outputs:
      powder: dose.particles
      bed: spread.bed

  # The whole stack after the last layer: the box from the substrate to the last layer's
  # top (layer_thickness H and the bed's layer), a porosity per layer (porosity_layer_k),
  # and the porosity field over all of it for fusion models (stack_export/bed_grids.*).
  stack:
    module: bed_analyser
    inputs:
      bed: layers.bed
    params:
      x_range: [1000 um, 1900 um]
      layer_thickness: H
  stack_export:
    module: export
    inputs:
      bed: layers.bed
      grids: stack.grids
