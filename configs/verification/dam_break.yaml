# Dam break against Martin & Moyce 1952 (Phil. Trans. R. Soc. A 244:312, Fig. 3, n^2 = 2; data as
# digitised in pypr/pysph pysph/examples/db_exp_data.py, copied into experiments/metrics/verification.py).
# Water column a = 0.2 m wide and 2a tall against the wall x = 0 in a 1 m tank (Z <= 4.5 before the far
# wall). Bulk modulus 1e6 Pa: sound speed 31.6 m/s, >= 10 x the front speed (Mach < 0.1, references s. 1).
# The model is inviscid, so the tank's walls and floor are free-slip (no boundary layer to resolve); the
# column starts at the hydrostatic pressure of its weight, as behind the gate; water carries no tension.
name: verification-dam_break
description: "dam break: surge front Z(T) against Martin & Moyce 1952"
scene:
  name: dam_break
  domain: {dim: 2, size: [1.0, 0.5], n_grid: 64}
  gravity: [0.0, -9.81]
  walls: {default: {type: slip}}
  time: {duration: 0.4, fps: 100, cfl: 0.4}
  objects:
    water:
      shape: {type: box, size: [0.2, 0.4]}
      position: [0.1, 0.2]
      sampling: {ppc: 4, seed: 1}
      hydrostatic: true
      material: {type: water, bulk_modulus: 1.0e6, density: 1000, tension: false}
sweep:
  - {alias: n_grid, path: domain.n_grid, values: [32, 64, 128]}
  - {alias: ppc, path: objects.water.sampling.ppc, values: [4, 9]}
metrics:
  - {name: dam_break, as: dam}
  - {name: energy_drift}
record: {fields: [position], every: 1000}
profiles:
  full: {}
  quick:
    sweep:
      n_grid: {values: [32]}
      ppc: {values: [4]}
