# An elastic horse (the project's own hand-traced polygon, assets/horse.csv) falls onto the floor,
# bounces and wobbles on its legs: arbitrary shapes from a polygon (or a PNG: shape type image).
name: elastic_horse
description: "an elastic horse silhouette falls and wobbles (lab report section 4.1)"
domain: {dim: 2, size: [1.0, 1.0], n_grid: 128}
gravity: [0, -9.81]
walls: {default: {type: separate}, bottom: {type: sticky}}
time: {duration: 1.5, fps: 60}
objects:
  horse:
    shape: {type: polygon, path: assets/horse.csv, scale: 0.0055}   # about 0.51 m long, 0.54 m tall
    position: [0.5, 0.31]         # hooves 4 cm above the floor
    rotation: 0
    sampling: {ppc: 4, method: jitter, seed: 0}
    material: {type: elastic, E: 1.0e6, nu: 0.3, density: 1000}
    velocity: [0.0, 0.0]
    color: "#c8884a"
profiles:
  quick:
    domain: {n_grid: 64}
    time: {duration: 0.6, fps: 30}
