# The fountain in 3D: one water jet from a round nozzle on the floor rises, spreads and falls back into a
# pool. `sweep scene configs/scenes/fountain_3d.yaml --profile quick --surface` also writes the water's
# surface mesh per snapshot (surface/nozzle/*.ply) for Blender or ParaView.
name: fountain_3d
description: "3D fountain: one upward water jet from a disk nozzle into a pool"
domain: {dim: 3, size: [1.0, 1.0, 1.0], n_grid: 64}
gravity: [0, -9.81, 0]
walls: {default: {type: slip, friction: 0.0}, top: {type: separate}}
time: {duration: 1.5, fps: 30, cfl: 0.4}
numerics: {kernel: quadratic, transfer: apic, mass_model: consistent}
emitters:
  nozzle:
    position: [0.5, 0.04, 0.5]
    width: 0.06              # nozzle diameter
    direction: [0.0, 1.0, 0.0]
    speed: 3.5               # rises about v^2 / 2g = 0.62 m
    stop: 1.2
    ppc: 8
    material: {type: water, density: 1000, bulk_modulus: 2.0e5}
    color: "#3399ff"
profiles:
  quick:
    domain: {n_grid: 24}
    time: {duration: 0.6, fps: 20}
    emitters: {nozzle: {width: 0.1, ppc: 4}}
