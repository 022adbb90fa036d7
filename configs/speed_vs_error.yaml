# Speed against error (project issue 7): the fixed-end bar (error: RMS of the centre-of-mass velocity against
# the 1D wave solution, / v0) and the dam break (error: RMS of Z against Martin & Moyce 1952) over
# resolution x kernel x transfer x CFL number. The summary carries step_time (s, the wall time spent stepping,
# without start-up, compilation or output), substeps and `error` per point; analysis/speed_vs_error.ipynb
# draws the Pareto front of error against step_time and lists the particle-substeps. Run with --jobs 1
# --threads 1 for comparable step times. The `mpm128` profile gives the reference row with
# Taichi's mpm128 example setting: n_grid 128, fixed dt 1e-4 s, quadratic B-splines, APIC (MLS-MPM).
#
# A `case` axis zips the scene description, gravity, walls, time and objects of the two cases (scenes as in
# configs/verification/fixed_end_bar.yaml and dam_break.yaml: the dam break with free-slip walls, a
# hydrostatic start and water without tension); `cfl` then sets time.cfl inside the case's time.
name: speed_vs_error
description: "speed against error: bar and dam break over n_grid x kernel x transfer x cfl"
scene:
  name: speed_vs_error
  domain: {dim: 2, size: [1.0, 0.5], n_grid: 32}
  gravity: [0.0, 0.0]
  walls: {default: {type: separate}, left: {type: sticky}}
  time: {duration: 1.45, fps: 100, cfl: 0.4}
  objects:
    bar:
      shape: {type: box, size: [0.75, 0.125]}
      position: [0.375, 0.25]
      sampling: {ppc: 4, seed: 1}
      material: {type: elastic, E: 1.0e4, nu: 0.0, density: 1000}
      velocity: [0.05, 0.0]
sweep:
  - {alias: case, path: description, zip: case, values: [fixed_end_bar, dam_break]}
  - {alias: gravity, path: gravity, zip: case, values: [[0.0, 0.0], [0.0, -9.81]]}
  - alias: walls
    path: walls
    zip: case
    values: [{default: {type: separate}, left: {type: sticky}}, {default: {type: slip}}]
  - alias: time
    path: time
    zip: case
    values: [{duration: 1.45, fps: 100}, {duration: 0.4, fps: 100}]
  - alias: objects
    path: objects
    zip: case
    values:
      - {bar: {shape: {type: box, size: [0.75, 0.125]}, position: [0.375, 0.25], sampling: {ppc: 4, seed: 1},
               material: {type: elastic, E: 1.0e4, nu: 0.0, density: 1000}, velocity: [0.05, 0.0]}}
      - {water: {shape: {type: box, size: [0.2, 0.4]}, position: [0.1, 0.2], sampling: {ppc: 4, seed: 1},
                 hydrostatic: true, material: {type: water, bulk_modulus: 1.0e6, density: 1000, tension: false}}}
  - {alias: n_grid, path: domain.n_grid, values: [32, 64, 128]}
  - {alias: kernel, path: numerics.kernel, values: [quadratic, cubic]}
  - {alias: transfer, path: numerics.transfer, values: [apic, pic]}
  - {alias: cfl, path: time.cfl, values: [0.3, 0.6]}
metrics:
  - {name: case_error, as: error}
  - {name: max_cfl}
record: {fields: [position], every: 1000}
profiles:
  full: {}
  mpm128:
    sweep:
      time: {values: [{duration: 1.45, fps: 100, fixed_dt: 1.0e-4}, {duration: 0.4, fps: 100, fixed_dt: 1.0e-4}]}
      n_grid: {values: [128]}
      kernel: {values: [quadratic]}
      transfer: {values: [apic]}
      cfl: {values: [0.4]}
  quick:
    sweep:
      n_grid: {values: [16]}
      transfer: {values: [apic]}
      cfl: {values: [0.4]}
