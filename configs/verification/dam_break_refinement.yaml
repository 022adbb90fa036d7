# The dam break of dam_break.yaml in a 2 m tank, refined to dx = 3.9 mm, for the front against Ritter's
# dry-bed bound Z = 1 + 2 T and Koshizuka & Oka's inviscid MPS solution of the same column (n^2 = 2).
# Z reaches the far wall at 9.5; T = 5.9 at 0.6 s. `sweep run ... --profile full` (about 10 min on 2 cores);
# docs/verification.md ("Dam break: the front under refinement") reads the runs with
# analysis/dam_break_front.py.
name: verification-dam_break_refinement
description: "dam break front under refinement in a 2 m tank: walls, ppc and the tension option"
scene:
  name: dam_break_tank
  domain: {dim: 2, size: [2.0, 0.5], n_grid: 128}
  gravity: [0.0, -9.81]
  walls: {default: {type: slip}}
  time: {duration: 0.6, fps: 200, cfl: 0.4}
  objects:
    water:
      shape: {type: box, size: [0.2, 0.4]}
      position: [0.1, 0.2]
      sampling: {ppc: 4, seed: 1}
      hydrostatic: true
      material: {type: water, bulk_modulus: 1.0e6, density: 1000, tension: false}
sweep:
  - {alias: n_grid, path: domain.n_grid, values: [128, 256, 512]}
  - {alias: ppc, path: objects.water.sampling.ppc, values: [4, 9]}
  - {alias: tension, path: objects.water.material.tension, values: [false, true]}
metrics:
  - {name: dam_break, as: dam}
record: {fields: [position], every: 1000}
profiles:
  full: {}
  quick:
    sweep:
      n_grid: {values: [128]}
      ppc: {values: [4]}
      tension: {values: [false]}
