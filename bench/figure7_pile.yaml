# The pile `dem_bench --figure7` starts from (bench/data/figure7_pile.h5): the spec's
# Figure 7 powder (pipelines/spread_single_layer.yaml's generator: 4,500 PA12 clumps and
# glass fibres at w = 20 %, seed 1) dropped as a cloud onto the steel substrate of that
# pipeline (x 0-5 mm, periodic over 0.65 mm in y) until its largest particle speed is
# below 5 mm/s. It settles at dt_rule rayleigh (3.6x the spec's step): only the starting
# pile is made that way, the benchmark steps at the spec's dt. About an hour on one thread:
#   build/bin/powderbed run bench/figure7_pile.yaml --threads 1 --out /tmp/figure7_pile
#   cp /tmp/figure7_pile/settle/bed_final.h5 bench/data/figure7_pile.h5
pipeline:
  name: figure7_pile
  seed: 1

variables:
  width: 650 um

nodes:
  cloud:
    module: powder_generator
    params:
      polymer_count: 4500
      fibre_weight_fraction: 20 %
      fibre_diameter: 8 um
      fibre_length_min: 80 um
      fibre_length_max: 120 um
      region_x: [500 um, 1500 um]
      region_y: [0 um, width]
      region_z_min: 0 um
      solid_fraction: 45 %

  settle:
    module: dem
    inputs:
      particles: cloud.particles
    params:
      dt_rule: rayleigh
      duration: 40 ms
      min_duration: 12 ms
      speed_threshold: 5 mm/s
      output_interval: 0.5 ms
      snapshots: false
      periodic_y: true
      domain_max: [0 um, width, 0 um]
      walls:
        - {name: substrate, shape: box, position: [2500 um, 325 um, -50 um],
           half_extent: [2500 um, 7500 um, 50 um], material: steel_316L}
        - {name: catch, shape: plane, position: [0 um, 0 um, -2 mm], direction: [0, 0, 1]}
