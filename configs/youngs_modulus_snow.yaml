# Study 1b: the same drop in snow (Stomakhin 2013 constants, rho = 400 kg/m^3). The report saw: small E
# flattens, larger E breaks into pieces, still larger E explodes. The explosion is a CFL violation of its
# fixed time step: the `dt` axis runs each E with the adaptive step (null) and with the fixed 1e-4 s of
# Taichi's examples; the fixed-step runs at high E are expected to diverge, the adaptive ones never.
name: youngs_modulus_snow
description: "snow block drop: E against fragmentation, with the fixed-dt explosion as a control"
scene: studies/block_drop.yaml
scene_sets:
  objects.block.material: {type: snow, E: 1.4e5, nu: 0.2, density: 400, theta_c: 2.5e-2, theta_s: 7.5e-3,
                           xi: 10, h_min: 0.1, h_max: 5.0}
  objects.block.color: "#eef2ff"
  time.fps: 1000
sweep:
  - alias: E
    path: objects.block.material.E
    logspace: {start: 1.0e4, stop: 1.0e7, num: 7}
  - alias: dt
    path: time.fixed_dt
    values: [null, 1.0e-4]
    units: s
expect_diverged:
  - {dt: {ne: null}}     # every fixed-step point may diverge
metrics:
  - {name: fragments, params: {object: block}}
  - {name: max_speed}
  - {name: bounced, params: {object: block}}
  - {name: exploded, params: {object: block}}
  - {name: max_compression, params: {object: block}}
  - {name: max_cfl}
record: {fields: [position, velocity], every: 10}
profiles:
  quick:
    scene_profile: quick
    scene_sets: {time.fps: 500}
    sweep:
      E: {values: [1.0e4, 1.0e5, 1.0e6, 1.0e7]}
      dt: {values: [null, 4.0e-4]}   # the coarse quick grid (dx = 12.5 mm) needs a larger step to break CFL
    record: {every: 10}
