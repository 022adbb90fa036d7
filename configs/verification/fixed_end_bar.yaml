# Fixed-end bar (Sulsky/Bardenhagen family; references.md s. 6): a bar of length L = 0.75 m glued to the
# sticky wall x = 0 moves at a uniform v0 = 0.05 m/s (strain v0 / c = 1.6 %). With nu = 0 plane strain has
# lambda = 0, so the 1D wave speed is exactly c = sqrt(E / rho) = 3.162 m/s; the centre-of-mass velocity is a
# triangle wave v0 -> -v0 -> v0 of period 4 L / c = 0.9487 s. (The sine-mode axial vibration,
# v = v0 sin(pi x / 2L), needs a non-uniform initial velocity, which the scene layer cannot give yet.)
name: verification-fixed_end_bar
description: "fixed-end bar: period 4L/c and centre-of-mass velocity against the 1D wave solution"
scene:
  name: fixed_end_bar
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
  - {alias: n_grid, path: domain.n_grid, values: [16, 32, 64, 128]}
  - {alias: ppc, path: objects.bar.sampling.ppc, values: [4, 9]}
metrics:
  - {name: fixed_end_bar, as: bar, params: {modulus: bar}}
  - {name: max_cfl}
record: {fields: [position], every: 1000}
profiles:
  full: {}
  quick:
    sweep:
      n_grid: {values: [16, 32]}
      ppc: {values: [4]}
