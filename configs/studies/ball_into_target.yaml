# Study 2: an elastic ball shot down at 6 m/s into a large target lying on the floor.
# The target's particle count is swept (objects.target.sampling.count) with both mass models.
name: ball_into_target
description: "elastic ball shot into an elastic, snow or water target (lab report 4.2.3): particle count"
domain: {dim: 2, size: [1.0, 0.625], n_grid: 128}
gravity: [0, -9.81]
walls: {default: {type: separate}, bottom: {type: sticky}}
time: {duration: 0.4, fps: 500}
numerics: {mass_model: consistent}
objects:
  target:
    shape: {type: box, size: [1.0, 0.25]}
    position: [0.5, 0.125]
    sampling: {count: 5000, method: jitter, seed: 0}
    material: {type: elastic, E: 2.0e5, nu: 0.3, density: 1000}
    color: "#3399ff"
  ball:
    shape: {type: disk, radius: 0.06}
    position: [0.5, 0.33]         # 0.02 m above the target
    sampling: {ppc: 4, method: jitter, seed: 1}
    material: {type: elastic, E: 1.0e6, nu: 0.3, density: 1000}
    velocity: [0.0, -6.0]
    color: "#ee3366"
profiles:
  quick:
    domain: {n_grid: 64}
    time: {duration: 0.35, fps: 400}
