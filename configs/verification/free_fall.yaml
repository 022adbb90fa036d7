# Free fall of an elastic block (references.md s. 6): with a fixed dt the symplectic-Euler update gives
# y_n = y0 + v0 t + 1/2 g t (t + dt) exactly, so `ff.discrete` is float32 round-off; with the adaptive dt
# the error against the continuous 1/2 g t^2 is 1/2 g t dt_eff = O(dt) = O(dx) (first order).
name: verification-free_fall
description: "free fall: exact discrete solution (fixed dt) and first-order convergence (adaptive dt)"
scene:
  name: free_fall
  domain: {dim: 2, size: [1.0, 1.0], n_grid: 32}
  gravity: [0.0, -9.81]
  walls: {default: {type: separate}}
  time: {duration: 0.3, fps: 20, cfl: 0.4}
  objects:
    block:
      shape: {type: box, size: [0.2, 0.2]}
      position: [0.5, 0.8]
      sampling: {ppc: 4, seed: 1}
      material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}
      velocity: [0.0, 0.5]
sweep:
  - {alias: n_grid, path: domain.n_grid, values: [16, 32, 64, 128]}
  - {alias: fixed_dt, path: time.fixed_dt, values: [null, 2.5e-4]}
metrics:
  - {name: free_fall, as: ff}
  - {name: energy_drift, params: {absolute: true}}
record: {fields: [position], every: 1000}
profiles:
  full: {}
  quick:
    sweep:
      n_grid: {values: [16, 32]}
