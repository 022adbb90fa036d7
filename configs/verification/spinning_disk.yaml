# Spinning elastic disk in free space (Jiang et al. 2015, 2017: APIC/MLS conserve angular momentum, PIC
# dissipates it). r = 0.2 m, omega = 2 rad/s (rim speed 0.4 m/s, c_p = 11.6 m/s), no gravity, 1 s.
name: verification-spinning_disk
description: "spinning disk: angular momentum drift, APIC against PIC (the control that fails)"
scene:
  name: spinning_disk
  domain: {dim: 2, size: [1.0, 1.0], n_grid: 32}
  gravity: [0.0, 0.0]
  walls: {default: {type: separate}}
  time: {duration: 1.0, fps: 20, cfl: 0.4}
  numerics: {transfer: apic}
  objects:
    disk:
      shape: {type: disk, radius: 0.2}
      position: [0.5, 0.5]
      sampling: {ppc: 4, seed: 1}
      material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}
      angular_velocity: 2.0
sweep:
  - {alias: transfer, path: numerics.transfer, values: [apic, pic]}
  - {alias: n_grid, path: domain.n_grid, values: [16, 32, 64, 128]}
metrics:
  - {name: spin_drift, as: spin}
  - {name: energy_drift, params: {absolute: true}}
record: {fields: [position], every: 1000}
profiles:
  full: {}
  quick:
    sweep:
      n_grid: {values: [16, 32]}
    scene_sets: {time.duration: 0.5}
