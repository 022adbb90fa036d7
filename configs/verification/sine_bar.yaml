# Sine-mode vibrating bar (Steffen, Kirby, Berzins 2008; the standard MPM convergence case): a bar of length
# L = 0.75 m glued to the sticky wall x = 0 and free at x = L, started unstrained in its first mode
# v = v0 sin(pi x / 2L) (a `velocity_field` of type sine, wavelength 4 L). With nu = 0 plane strain has
# lambda = 0 and the corotated bar is exactly the linear 1D wave problem, c = sqrt(E / rho) = 3.162 m/s:
# u(X, t) = (v0 / w) sin(pi X / 2L) sin(w t), w = pi c / 2L, period 4 L / c = 0.9487 s,
# v_com = (2 v0 / pi) cos(w t). v0 = 0.01 m/s: strain amplitude v0 / c = 0.3 %, displacement amplitude
# v0 / w = 1.5 mm (0.19 cells at n_grid 128). Particles on a regular lattice (`sampling.method: lattice`),
# so that the particles fill the bar exactly; the refinement raises ppc with resolution (4, 9, 16, 36).
# `numerics.boundary: image` makes the sticky wall a mirror image, so that u = 0 holds at the face (on the
# wall nodes alone it holds ~0.19 dx behind it: first order, profile `nodes`); f64, because in f32 the
# round-off of 1e-6 strain increments per step floors the displacement error near 4e-3 (docs/verification.md).
name: verification-sine_bar
description: "sine-mode bar: period, centre-of-mass velocity and displacement against the first-mode solution"
scene:
  name: sine_bar
  domain: {dim: 2, size: [1.0, 0.5], n_grid: 32}
  gravity: [0.0, 0.0]
  walls: {default: {type: separate}, left: {type: sticky}}
  time: {duration: 1.45, fps: 100, cfl: 0.4}
  numerics: {boundary: image, precision: f64}
  objects:
    bar:
      shape: {type: box, size: [0.75, 0.125]}
      position: [0.375, 0.25]
      sampling: {ppc: 4, method: lattice}
      material: {type: elastic, E: 1.0e4, nu: 0.0, density: 1000}
      velocity_field: {type: sine, amplitude: [0.01, 0.0], wavelength: 3.0, axis: x, origin: 0.0}
sweep:
  - {alias: n_grid, path: domain.n_grid, values: [16, 32, 64, 128], zip: refine}
  - {alias: ppc, path: objects.bar.sampling.ppc, values: [4, 9, 16, 36], zip: refine}
metrics:
  - {name: sine_bar, as: sine, params: {modulus: bar}}
  - {name: max_cfl}
record: {fields: [position], every: 5}
profiles:
  full: {}
  nodes:  # the wall on its nodes only (the engine default): the fixed end sits ~0.19 dx behind the face
    scene: {numerics: {boundary: nodes}}
  quick:
    sweep:
      n_grid: {values: [16, 32]}
      ppc: {values: [4, 9]}
  # the same mode in a free-free bar of length 2 L centred at x = 1 (the halves `left` and `bar`, one body):
  # by symmetry its centre is a displacement node, so `bar` is the fixed-free bar above with no wall at all
  # (the same dx as the full profile: n_grid doubles with the domain)
  free_free: &free_free
    scene:
      domain: {size: [2.0, 0.5]}
      walls: {left: {type: separate}}
      objects:
        bar:
          position: [1.375, 0.25]
          velocity_field: {origin: 1.0}
        left:
          shape: {type: box, size: [0.75, 0.125]}
          position: [0.625, 0.25]
          sampling: {ppc: 4, method: lattice}
          material: {type: elastic, E: 1.0e4, nu: 0.0, density: 1000}
          velocity_field: {type: sine, amplitude: [0.01, 0.0], wavelength: 3.0, axis: x, origin: 1.0}
    sweep:
      n_grid: {values: [32, 64, 128, 256]}
      ppc_left: {path: objects.left.sampling.ppc, values: [4, 9, 16, 36], zip: refine}
  quick_free_free:  # the coarse quick point (dx = 1/16, 4 ppc) without the wall
    <<: *free_free
    sweep:
      n_grid: {values: [32]}
      ppc: {values: [4]}
      ppc_left: {path: objects.left.sampling.ppc, values: [4], zip: refine}
