# P-wave front (references.md s. 6): a 0.9 m strip filling the height between slip walls (uniaxial strain)
# moves at v0 = 0.02 m/s away from the sticky wall x = 0, which is a velocity step -v0 at that end. The front
# travels at c_p = sqrt((lambda + 2 mu) / rho) = 3.669 m/s (E = 1e4 Pa, nu = 0.3, rho = 1000), not at the
# bar speed sqrt(E / rho) = 3.162 m/s.
name: verification-wave_front
description: "P-wave speed: front of a velocity step in a laterally confined strip"
scene:
  name: wave_front
  domain: {dim: 2, size: [1.0, 0.0625], n_grid: 64}
  gravity: [0.0, 0.0]
  walls: {default: {type: slip}, left: {type: sticky}, right: {type: separate}}
  time: {duration: 0.22, fps: 50, cfl: 0.4}
  objects:
    strip:
      shape: {type: box, size: [0.9, 0.0625]}
      position: [0.45, 0.03125]
      sampling: {ppc: 4, seed: 1}
      material: {type: elastic, E: 1.0e4, nu: 0.3, density: 1000}
      velocity: [0.02, 0.0]
sweep:
  - {alias: n_grid, path: domain.n_grid, values: [32, 64, 128, 256]}
metrics:
  - {name: wave_front, as: wave, params: {modulus: p_wave}}
record: {fields: [position, velocity], every: 1}
profiles:
  full: {}
  quick:
    sweep:
      n_grid: {values: [32, 64]}
