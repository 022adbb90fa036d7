# The refinement series of study 2: grid and particle count refined together at a fixed four particles
# per cell (consistent mass). The penetration depth should converge as dx -> 0.
name: particle_count_refinement
description: "ball into an elastic target: grid refined with N at 4 particles per cell"
scene: studies/ball_into_target.yaml
scene_sets:
  objects.target.sampling: {ppc: 4, method: jitter, seed: 0}
sweep:
  - alias: n_grid
    path: domain.n_grid
    values: [32, 64, 128, 256]
metrics:
  - {name: penetration_depth, params: {ball: ball, target: target}}
  - {name: penetration_time, params: {ball: ball, target: target}}
  - {name: ball_rebound_speed, params: {ball: ball}}
  - {name: ball_energy_absorbed, params: {ball: ball}}
  - {name: target_intact, params: {target: target}}
record: {fields: [position], every: 20}
profiles:
  quick:
    sweep:
      n_grid: {values: [32, 48, 64]}
    scene_sets: {time.duration: 0.3}
