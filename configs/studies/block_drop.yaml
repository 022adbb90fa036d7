# Study 1: a 0.2 m square block dropped from 0.3 m onto a separating (bouncing) floor.
# Impact speed sqrt(2 g h) = 2.43 m/s. The contact lasts about 2 L / c with c = sqrt(E' / rho):
# 0.2 m / 100 m/s ~ 4 ms at E = 1e7 Pa, so diagnostics are stored at 4000 frames per second.
name: block_drop
description: "elastic block dropped on a separate floor (lab report 4.2.1): E against bounce"
domain: {dim: 2, size: [0.6, 0.8], n_grid: 120}
gravity: [0, -9.81]
walls: {default: {type: separate, friction: 0.0}}
time: {duration: 0.7, fps: 4000, cfl: 0.4}
numerics: {kernel: quadratic, transfer: apic, mass_model: consistent}
objects:
  block:
    shape: {type: box, size: [0.2, 0.2]}
    position: [0.3, 0.4]          # bottom 0.3 m above the floor
    sampling: {ppc: 4, method: jitter, seed: 0}
    material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}
    color: "#ff8800"
profiles:
  quick:
    domain: {n_grid: 48}
    time: {duration: 0.6, fps: 2000}
