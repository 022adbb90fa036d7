# Study 1 in 3D: a 0.2 m elastic cube dropped from 0.3 m onto a separating (bouncing) floor.
# Impact speed sqrt(2 g h) = 2.43 m/s; the contact lasts about 2 L / c with c = sqrt(E / rho) for a free
# cube (uniaxial: its sides are free), 4 ms at E = 1e7 Pa, so diagnostics are stored at 2000 fps.
name: block_drop_3d
description: "3D elastic cube dropped on a separate floor: E against bounce"
domain: {dim: 3, size: [0.6, 0.8, 0.6], n_grid: 48}     # dx 12.5 mm: the cube is 16 cells wide
gravity: [0, -9.81, 0]
walls: {default: {type: separate, friction: 0.0}}
time: {duration: 0.6, fps: 2000, cfl: 0.4}
numerics: {kernel: quadratic, transfer: apic, mass_model: consistent}
objects:
  block:
    shape: {type: box, size: [0.2, 0.2, 0.2]}
    position: [0.3, 0.4, 0.3]       # bottom 0.3 m above the floor
    sampling: {ppc: 4, method: jitter, seed: 0}
    material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}
    color: "#ff8800"
profiles:
  quick:
    domain: {n_grid: 24}            # dx 25 mm: the cube is 8 cells wide
