# A pool at rest must stay at rest (issue 12 item 3): a 1.0 x 0.4 m pool of water (K = 1e6 Pa, no tension)
# fills a 1 m tank wall to wall; after 1 s the largest particle speed should stay below 1e-3 sqrt(g H)
# (sqrt(g H) = 1.98 m/s, the speed of its shallow-water waves). Four things must all be right
# (docs/verification.md, "A pool at rest"): the walls are mirror images (`numerics.boundary: image`; on their
# nodes the B-spline of the first interior node reaches past the face and the wall reaction is short),
# the particles lie on a lattice (jitter is a quadrature error: an uneven surface and pressure field),
# the pool starts at its hydrostatic pressure (`hydrostatic: true`), and for lattice particles that
# pressure vanishes at the top of the highest row's cells (H = 0.4 m is not a whole number of spacings
# at any n_grid here, so the lattice fills past the box by a partial row). The full profile sweeps each
# of the first three against the engine default; `sweep run ... --profile full --jobs 1` (about 5 min).
name: verification-pool_at_rest
description: "pool at rest: largest speed after 1 s over sqrt(g H), walls x sampling x hydrostatic start"
scene:
  name: pool_at_rest
  domain: {dim: 2, size: [1.0, 0.5], n_grid: 32}
  gravity: [0.0, -9.81]
  walls: {default: {type: slip}}
  time: {duration: 1.0, fps: 10, cfl: 0.4}
  numerics: {boundary: image}
  objects:
    pool:
      shape: {type: box, size: [1.0, 0.4]}
      position: [0.5, 0.2]
      sampling: {ppc: 4, method: lattice, seed: 1}
      hydrostatic: true
      material: {type: water, bulk_modulus: 1.0e6, density: 1000, tension: false}
sweep:
  - {alias: n_grid, path: domain.n_grid, values: [16, 32, 64]}
  - {alias: boundary, path: numerics.boundary, values: [image, nodes]}
  - {alias: sampling, path: objects.pool.sampling.method, values: [lattice, jitter]}
  - {alias: hydrostatic, path: objects.pool.hydrostatic, values: [true, false]}
metrics:
  - {name: pool_rest, as: rest}
record: {fields: [position], every: 10}
profiles:
  full: {}
  quick:
    sweep:
      n_grid: {values: [16]}
      boundary: {values: [image]}
      sampling: {values: [lattice]}
      hydrostatic: {values: [true]}
