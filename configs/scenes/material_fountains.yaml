# Three fountains of different materials from identical nozzles: water splashes, a soft elastic jet
# stays in one piece and coils like a rope, snow piles up plastically like toothpaste.
name: material_fountains
description: "fountains of water, elastic and snow: water, rope and toothpaste (lab report section 4.1)"
domain: {dim: 2, size: [1.2, 1.0], n_grid: 144}
gravity: [0, -9.81]
walls: {default: {type: separate}, bottom: {type: sticky}}
time: {duration: 2.0, fps: 60}
emitters:
  water:
    position: [0.2, 0.05]
    width: 0.03
    direction: [0.0, 1.0]
    speed: 3.0
    stop: 1.5
    material: {type: water}
    color: "#3399ff"
  rope:
    position: [0.6, 0.05]
    width: 0.03
    direction: [0.0, 1.0]
    speed: 3.0
    stop: 1.5
    material: {type: elastic, E: 2.0e4, nu: 0.3, density: 1000}
    color: "#ff8800"
  toothpaste:
    position: [1.0, 0.05]
    width: 0.03
    direction: [0.0, 1.0]
    speed: 3.0
    stop: 1.5
    material: {type: snow, E: 1.0e5, nu: 0.2, density: 400}
    color: "#eef2ff"
profiles:
  quick:
    domain: {n_grid: 54}
    time: {duration: 0.8, fps: 30}
    emitters: {water: {width: 0.05}, rope: {width: 0.05}, toothpaste: {width: 0.05}}
