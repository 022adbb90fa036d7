# Balls of four materials collide in pairs: elastic against snow low down, water against sand above.
# Elastic bounces, snow dents and crumbles, water splashes, sand scatters and piles up.
name: material_balls
description: "balls of water, elastic, snow and sand collide (lab report section 4.3)"
domain: {dim: 2, size: [1.0, 1.0], n_grid: 128}
gravity: [0, -9.81]
walls: {default: {type: separate}}
time: {duration: 1.2, fps: 60}
objects:
  elastic:
    shape: {type: disk, radius: 0.1}
    position: [0.25, 0.3]
    material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}
    velocity: [1.5, 0.5]
    color: "#ff8800"
  snow:
    shape: {type: disk, radius: 0.1}
    position: [0.75, 0.3]
    material: {type: snow}
    velocity: [-1.5, 0.5]
    color: "#eef2ff"
  water:
    shape: {type: disk, radius: 0.1}
    position: [0.25, 0.72]
    material: {type: water}
    velocity: [1.5, 0.0]
    color: "#3399ff"
  sand:
    shape: {type: disk, radius: 0.1}
    position: [0.75, 0.72]
    material: {type: sand}
    velocity: [-1.5, 0.0]
    color: "#d9b26f"
profiles:
  quick:
    domain: {n_grid: 48}
    time: {duration: 0.5, fps: 30}
