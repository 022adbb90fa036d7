# One water jet shooting up from a nozzle on the floor: it rises, spreads at the top and falls back
# into a pool. The nozzle is a parameter: emitters.nozzle.position / width / speed.
name: fountain
description: "classic fountain: one upward water jet (lab report section 4.1)"
domain: {dim: 2, size: [1.0, 1.0], n_grid: 128}
gravity: [0, -9.81]
# separating walls: the pool that forms rests on the floor and the spray may leave the side walls (water
# carries no tension, so nothing pulls it back onto them)
walls: {default: {type: separate, friction: 0.0}}
time: {duration: 2.0, fps: 60, cfl: 0.4}
numerics: {kernel: quadratic, transfer: apic, mass_model: consistent}
emitters:
  nozzle:
    position: [0.5, 0.04]
    width: 0.025
    direction: [0.0, 1.0]
    speed: 3.5               # rises about v^2 / 2g = 0.62 m
    stop: 1.6
    ppc: 4
    material: {type: water, density: 1000, bulk_modulus: 2.0e5}   # sound speed 14 m/s, Mach 0.25
    color: "#3399ff"
profiles:
  quick:
    domain: {n_grid: 48}
    time: {duration: 0.8, fps: 30}
    emitters: {nozzle: {width: 0.04}}
