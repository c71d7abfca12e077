variables: {mu: 0.2, measured: required}
materials:
  include: fitted_materials.yaml
  beads: {preset: PA12, rolling_friction: mu * 2}
nodes:
  r: {module: lattice, params: {radius: 25 um}}
calibrate:
  method: bobyqa
  parameters:
    materials.beads.friction: {min: 0.1, max: 0.9, start: 0.4}
    mu: [0.01, 0.5]
  targets:
    - {metric: r.count, value: measured, tolerance: 1, set: {r.radius: 20 um}}
  replicates: 2
  grid: 0
