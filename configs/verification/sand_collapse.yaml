# Granular column collapse (Lube et al. 2005, Lajeunesse et al. 2005; references.md s. 6): a sand column
# L0 = 0.2 m wide and H0 = 0.2 m tall (a = 1 < a0) against the wall x = 0 collapses on a rough floor
# (Coulomb friction tan 30 deg, the sand's friction angle). Runout (L_inf - L0) / L0 = l1 a with
# l1 = 1.2 (Lube) .. 1.8 (Lajeunesse). Two runouts: the 0.995 quantile of x (`sand.runout`) and the edge
# of the deposit thicker than 0.05 H0 (`deposit.runout`, docs/verification.md "Sand collapse runout").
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
  # the deposit's edge where it thins below 0.05 H0 (10 mm; bins of 20 mm): converges from n_grid 128 on,
  # while the 0.995 quantile above follows a sheet about 6 mm thick (at rest from 0.6 s) that lengthens
  # with every refinement (docs/verification.md, "Is the sheet a limit of the material model?")
  - {name: deposit_runout, as: deposit, params: {threshold: 0.05, bin: 0.02}}
  - {name: energy_drift}
record: {fields: [position], every: 1000}
profiles:
  full: {}
  fine:  # the full profile and n_grid 256
    sweep:
      n_grid: {values: [32, 64, 128, 256]}
  ppc_scaled:  # ppc raised with resolution (as for the sine bar): 4 / 9 / 16 / 36
    sweep:
      n_grid: {values: [32, 64, 128, 256], zip: refine}
      ppc: {path: objects.sand.sampling.ppc, values: [4, 9, 16, 36], zip: refine}
  quick:
    sweep:
      n_grid: {values: [32]}
