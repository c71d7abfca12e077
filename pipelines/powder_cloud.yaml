# The spec's Figure 7 powder (Section 3.2): 4,500 PA12 multi-sphere particles from the
# default size distribution times 1.27 (the spec's powder) and the nine shipped shapes, plus glass fibres (d = 8 um,
# 80-120 um long) at w = 20 wt%, as a cloud at solid fraction 0.45 in a box 1 mm long
# and 0.65 mm wide (the spec's periodic width). See docs/powder-generator.md.
pipeline:
  name: powder_cloud
  seed: 1

nodes:
  cloud:
    module: powder_generator
    params:
      material: PA12
      polymer_count: 4500
      size_distribution: table
      size_file: psd/pa12_default.csv
      size_basis: volume
      # The spec's mass per PA12 particle (docs/paper-reproduction.md, "The dose").
      size_scale: 1.27
      fibre_weight_fraction: 20 %
      fibre_material: glass_fibre
      fibre_diameter: 8 um
      fibre_length_min: 80 um
      fibre_length_max: 120 um
      region_x: [0 um, 1000 um]
      region_y: [0 um, 650 um]
      solid_fraction: 45 %
