# The block drop of study 1 in a von Mises metal: yield stress against permanent flattening.
#   sweep run configs/yield_stress_metal.yaml --profile quick   # 3 values on a coarse grid
# Impact at 2.43 m/s loads the block to about rho c v ~ 1e5 Pa (c = sqrt(E/rho) ~ 30 m/s): a low yield
# stress flattens it for good, a high one leaves it elastic. Quick profile: yield 1e3 Pa -> shape_error 0.073,
# no bounce; 3e4 Pa -> 0.030, bounce 0.04 m; 1e6 Pa (elastic) -> 0.005, bounce 0.73 m.
name: yield_stress_metal
description: "metal block drop: von Mises yield stress against permanent deformation"
scene: studies/block_drop.yaml
scene_sets:
  objects.block.material: {type: von_mises, E: 1.0e6, nu: 0.3, density: 1000, yield_stress: 1.0e4,
                           hardening: 1.0e5}
  objects.block.color: "#9aa4b1"
  time.fps: 1000
sweep:
  - alias: yield_stress
    path: objects.block.material.yield_stress
    logspace: {start: 1.0e3, stop: 1.0e6, num: 7}
    units: Pa
metrics:
  - {name: max_compression, params: {object: block}}
  - {name: recovered, params: {object: block}}
  - {name: shape_error, params: {object: block}}
  - {name: bounce_height, params: {object: block}}
  - {name: max_cfl}
record: {fields: [position, velocity], every: 50}
profiles:
  quick:
    scene_profile: quick
    scene_sets: {time.fps: 500}
    sweep:
      yield_stress: {values: [1.0e3, 3.0e4, 1.0e6]}
    record: {every: 25}
