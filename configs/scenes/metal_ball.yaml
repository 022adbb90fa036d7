# A von Mises metal ball and an elastic ball of the same stiffness thrown at the floor side by side: the
# elastic one bounces off round, the metal one yields on impact, comes off flattened and stays flattened
# (its equivalent plastic strain eps_p is kept per particle; linear hardening H raises its yield stress).
name: metal_ball
description: "metal (J2, linear hardening) and elastic balls hit the floor: the metal one stays dented"
domain: {dim: 2, size: [1.0, 0.6], n_grid: 120}
gravity: [0, -9.81]
walls: {default: {type: separate}}
time: {duration: 0.6, fps: 60, cfl: 0.4}
objects:
  metal:
    shape: {type: disk, radius: 0.08}
    position: [0.3, 0.2]
    velocity: [0.0, -4.0]
    material: {type: von_mises, E: 1.0e6, nu: 0.3, density: 2700, yield_stress: 2.0e4, hardening: 1.0e5}
    color: "#9aa4b1"
  elastic:
    shape: {type: disk, radius: 0.08}
    position: [0.7, 0.2]
    velocity: [0.0, -4.0]
    material: {type: elastic, E: 1.0e6, nu: 0.3, density: 2700}
    color: "#ff8800"
profiles:
  quick:
    domain: {n_grid: 50}
    time: {duration: 0.4, fps: 30}
