# Study 2 of the lab report: the target's particle count against the ball's penetration.
# Taichi's examples tie the particle volume to the grid (p_vol = (dx/2)^2, mass_model: legacy), so adding
# particles to the same target makes it denser and stiffer by k = N p_vol / V; with the consistent mass
# model (p_vol = V / N) the answer converges with N instead. Both are run for elastic, snow and water.
name: particle_count
description: "ball into target: target particle count x material x mass model"
scene: studies/ball_into_target.yaml
sweep:
  - alias: N
    path: objects.target.sampling.count
    values: [500, 5000, 50000, 500000]
  - alias: material                       # the material's name, paired with its parameters below
    path: objects.target.material.type
    values: [elastic, snow, water]
    zip: target
  - alias: target_material
    path: objects.target.material
    zip: target
    values:
      - {type: elastic, E: 2.0e5, nu: 0.3, density: 1000}
      - {type: snow, E: 1.4e5, nu: 0.2, density: 400}
      - {type: water, bulk_modulus: 1.0e6, density: 1000}
  - alias: mass_model
    path: numerics.mass_model
    values: [consistent, legacy]
# Far below one particle per cell (N = 500 is 0.03-0.12 per cell) the target is no continuum: it falls apart
# (numerical fracture) and its particles can be crushed below J = 0.05, which the engine reports as
# divergence (check j_range). Those points may diverge.
expect_diverged:
  - {N: 500}
metrics:
  - {name: penetration_depth, params: {ball: ball, target: target}}
  - {name: penetration_time, params: {ball: ball, target: target}}
  - {name: ball_rebound_speed, params: {ball: ball}}
  - {name: ball_energy_absorbed, params: {ball: ball}}
  - {name: target_intact, params: {target: target}}
  - {name: mass_factor, params: {target: target}}
record: {fields: [position], every: 4}   # 8 ms apart (the penetration lasts ~10-50 ms)
profiles:
  quick:
    scene_profile: quick
    sweep:
      N: {values: [500, 5000, 50000]}
    record: {every: 2}
