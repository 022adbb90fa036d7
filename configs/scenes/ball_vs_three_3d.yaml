# ball_vs_three in 3D: the same elastic ball, at the same speed, hits an elastic block (it bounces off),
# a snow block (it digs a crater and stops) and a water pool (it splashes in and sinks).
name: ball_vs_three_3d
description: "3D: one elastic ball hits elastic, snow and water targets (section 4.3)"
domain: {dim: 3, size: [1.5, 0.75, 0.375], n_grid: 96}
gravity: [0, -9.81, 0]
walls: {default: {type: separate}, bottom: {type: sticky}, right: {type: slip}, back: {type: slip},
        front: {type: slip}}
time: {duration: 0.8, fps: 40}
objects:
  elastic_target:
    shape: {type: box, size: [0.3, 0.2, 0.3]}
    position: [0.25, 0.1, 0.1875]
    material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}
    color: "#ff8800"
  snow_target:
    shape: {type: box, size: [0.3, 0.2, 0.3]}
    position: [0.75, 0.1, 0.1875]
    material: {type: snow}
    color: "#eef2ff"
  water_target:
    shape: {type: box, size: [0.3, 0.2, 0.375]}
    position: [1.35, 0.1, 0.1875]
    material: {type: water}
    color: "#3399ff"
  ball_on_elastic: &ball
    shape: {type: sphere, radius: 0.06}
    position: [0.25, 0.42, 0.1875]
    material: {type: elastic, E: 4.0e5, nu: 0.3, density: 1000}
    velocity: [0.0, -4.0, 0.0]
    color: "#ee3366"
  ball_on_snow:
    <<: *ball
    position: [0.75, 0.42, 0.1875]
  ball_on_water:
    <<: *ball
    position: [1.35, 0.42, 0.1875]
profiles:
  quick:
    domain: {n_grid: 36}
    time: {duration: 0.3, fps: 20}
