# A toothpaste fountain beside the water one: identical nozzles. Water rises v^2 / 2g = 0.46 m, spreads into
# an umbrella and splashes into a pool; the Herschel-Bulkley paste comes out as one ribbon that the nozzle
# keeps pushing up (a self-supporting column, higher than the water), until it buckles, folds over and
# piles up in coils that keep their shape (stresses below yield do not flow).
# Scale: gravity stresses grow as rho g L, so a paste that holds a 1 cm bead at ~200 Pa (real toothpaste)
# needs ~3 kPa to hold a 0.2 m ribbon; below ~300 Pa this jet spreads at the top like the water does.
# Sweep emitters.paste.material.yield_stress (configs/yield_stress_toothpaste.yaml).
name: toothpaste_fountain
description: "water and toothpaste (Herschel-Bulkley) fountains side by side"
domain: {dim: 2, size: [1.0, 1.0], n_grid: 128}
gravity: [0, -9.81]
walls: {default: {type: separate}, bottom: {type: sticky}}
time: {duration: 2.0, fps: 60, cfl: 0.4}
emitters:
  water:
    position: [0.3, 0.04]
    width: 0.03
    direction: [0.0, 1.0]
    speed: 3.0
    stop: 1.5
    material: {type: water, density: 1000, bulk_modulus: 2.0e5}
    color: "#3399ff"
  paste:
    position: [0.7, 0.04]
    width: 0.03
    direction: [0.0, 1.0]
    speed: 3.0
    stop: 1.5
    material: {type: herschel_bulkley, density: 1300, yield_stress: 3000.0, consistency: 30.0, flow_index: 0.5,
               shear_modulus: 5.0e4, bulk_modulus: 2.0e5}
    color: "#f4f7f2"
profiles:
  quick:
    domain: {n_grid: 48}
    time: {duration: 0.8, fps: 30}
    emitters: {water: {width: 0.05}, paste: {width: 0.05}}
