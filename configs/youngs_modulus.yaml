# Study 1 of the lab report: Young's modulus against bounce.
#   sweep run configs/youngs_modulus.yaml                 # full: 17 values of E, 1e3 .. 1e7 Pa
#   sweep run configs/youngs_modulus.yaml --profile quick # 5 values on a coarse grid (about a minute)
# Physics: contact time ~ 2 L / c, c = sqrt(E / rho), so contact_duration ~ E^-1/2 once the block is stiff
# enough not to flatten (rho g L / E and v_impact / c small); analysis/youngs_modulus.ipynb fits the slope.
name: youngs_modulus
description: "elastic block drop: E against contact time, bounce and compression"
scene: studies/block_drop.yaml
sweep:
  - alias: E
    path: objects.block.material.E
    logspace: {start: 1.0e3, stop: 1.0e7, num: 17}
# Below about 8e3 Pa the impact (2.4 m/s, faster than the block's own wave speed sqrt(E/rho)) crushes the
# fixed-corotated block: its pressure lambda J (J - 1) vanishes as J -> 0, particles are squashed to J < 0.05
# and the engine stops the run with check 'j_range' (material collapse, not a time-step failure). This is the
# report's "squashed flat and never recovers"; those points are declared expected here.
expect_diverged:
  - {E: {lt: 8.0e3}}
metrics:
  - {name: contact_start, params: {object: block}}
  - {name: contact_duration, params: {object: block}}
  - {name: bounce_height, params: {object: block}}
  - {name: restitution, params: {object: block}}
  - {name: max_compression, params: {object: block}}
  - {name: recovered, params: {object: block}}
  - {name: shape_error, params: {object: block}}
  - {name: max_cfl}
  - {name: energy_drift}
record: {fields: [position, velocity], every: 40}
profiles:
  quick:
    scene_profile: quick
    sweep:
      E: {values: [1.0e3, 1.0e4, 1.0e5, 1.0e6, 1.0e7]}
    record: {every: 20}
