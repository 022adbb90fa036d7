# Granular column collapse (Lube et al. 2005, Lajeunesse et al. 2005; references.md s. 6): a sand column
# L0 = 0.2 m wide and H0 = 0.2 m tall (a = 1 < a0) against the wall x = 0 collapses on a rough floor
# (Coulomb friction tan 30 deg, the sand's friction angle). Runout (L_inf - L0) / L0 = l1 a with
# l1 = 1.2 (Lube) .. 1.8 (Lajeunesse).
name: verification-sand_collapse
description: "sand column collapse: runout against the Lube / Lajeunesse scaling"
scene:
  name: sand_collapse
  domain: {dim: 2, size: [1.0, 0.5], n_grid: 64}
  gravity: [0.0, -9.81]
  walls: {default: {type: slip}, bottom: {type: separate, friction: 0.577}, top: {type: separate}}
  time: {duration: 1.0, fps: 20, cfl: 0.4}
  objects:
    sand:
      shape: {type: box, size: [0.2, 0.2]}
      position: [0.1, 0.1]
      sampling: {ppc: 4, seed: 1}
      material: {type: sand, friction_angle: 30.0}
sweep:
  - {alias: n_grid, path: domain.n_grid, values: [32, 64, 128]}
metrics:
  - {name: granular_runout, as: sand}
  - {name: energy_drift}
record: {fields: [position], every: 1000}
profiles:
  full: {}
  quick:
    sweep:
      n_grid: {values: [32]}
