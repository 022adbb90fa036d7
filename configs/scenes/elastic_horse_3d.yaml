# The elastic horse in 3D: the shipped outline (assets/horse.csv) extruded 0.16 m into a closed mesh
# (assets/horse_3d.stl, made by assets/make_horse_3d.py) falls onto the floor, bounces and wobbles.
name: elastic_horse_3d
description: "3D elastic horse: an extruded outline mesh falls and wobbles on its legs"
domain: {dim: 3, size: [1.0, 1.0, 0.5], n_grid: 64}
gravity: [0, -9.81, 0]
walls: {default: {type: separate}, bottom: {type: sticky}}
time: {duration: 1.2, fps: 30}
objects:
  horse:
    shape: {type: mesh, path: assets/horse_3d.stl}   # 0.52 m long, 0.56 m tall, 0.16 m thick
    position: [0.5, 0.32, 0.25]       # hooves 4 cm above the floor
    sampling: {ppc: 4, method: jitter, seed: 0}
    material: {type: elastic, E: 1.0e6, nu: 0.3, density: 1000}
    color: "#c8884a"
profiles:
  quick:
    domain: {n_grid: 32}
    time: {duration: 0.5, fps: 20}
    objects: {horse: {sampling: {ppc: 2}}}
