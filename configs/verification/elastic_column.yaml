# Elastic column under its own weight (cb-geo mpm-benchmarks "hydrostatic_column"; references.md s. 6):
# H = 0.5 m between slip side walls on a slip floor (uniaxial strain), gravity switched on at t = 0.
# Static answer: top settlement rho g H^2 / (2 M) = 9.11 mm with M = lambda + 2 mu = 1.346e5 Pa, and
# sigma_yy = -rho g (H - y). The undamped column oscillates about it with period 4 H / c_p = 0.172 s;
# the metric averages over whole periods: eight (1.38 s; with two, 0.345 s, the higher modes, whose
# discrete periods are not whole fractions of the fundamental, left a 0.1 % floor: docs/verification.md).
# The particles sit on a regular lattice and the slip walls act as mirror images
# (`numerics.boundary: image`): with jittered particles and walls on their nodes only, the floor sits
# ~0.2 dx below y = 0 and the settlement converged at order 0.3-0.7 (profile `nodes`; docs/verification.md).
# Profile `static` starts the column in its static state instead (`self_weight: confined`: the shape is the
# settled column and each particle gets the exact static F of the corotated law in uniaxial strain), so it
# does not ring and the metric averages over the whole run (docs/verification.md).
name: verification-elastic_column
description: "elastic column: self-weight settlement and stress profile against uniaxial-strain statics"
scene:
  name: elastic_column
  domain: {dim: 2, size: [0.25, 0.75], n_grid: 16}
  gravity: [0.0, -9.81]
  walls: {default: {type: slip}, top: {type: separate}}
  time: {duration: 1.44, fps: 400, cfl: 0.4}
  numerics: {boundary: image}
  objects:
    column:
      shape: {type: box, size: [0.25, 0.5]}
      position: [0.125, 0.25]
      sampling: {ppc: 4, method: lattice}
      material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}
sweep:
  - {alias: n_grid, path: domain.n_grid, values: [8, 16, 32, 64]}
  - {alias: ppc, path: objects.column.sampling.ppc, values: [4, 9]}
metrics:
  - {name: elastic_column, as: col}
record: {fields: [position], every: 1}
profiles:
  full: {}
  nodes:  # the set-up before: jittered particles, walls on their nodes only
    scene:
      numerics: {boundary: nodes}
      objects: {column: {sampling: {method: jitter, seed: 1}}}
  static:  # started settled under its weight (`self_weight: confined`, the exact static F): nothing to ring;
    # in f64 (in f32 the positions' round-off floors the settlement error at 1e-5..1e-4: docs/verification.md)
    scene: {numerics: {precision: f64}, objects: {column: {self_weight: confined}}}
  quick:  # two periods: the coarse grids' own error (0.1-0.2 %) is above the short window's (docs/verification.md)
    scene: {time: {duration: 0.36}}
    sweep:
      n_grid: {values: [8, 16]}
      ppc: {values: [4]}
