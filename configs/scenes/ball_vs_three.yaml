# The same elastic ball, at the same speed, hits three targets: an elastic block (it bounces off),
# a snow block (it digs a crater and stops) and a water column (it splashes in and sinks).
name: ball_vs_three
description: "one elastic ball hits water, elastic and snow: same impact, three responses (section 4.3)"
domain: {dim: 2, size: [1.5, 1.0], n_grid: 192}
gravity: [0, -9.81]
walls: {default: {type: separate}, bottom: {type: sticky}, right: {type: slip}}
time: {duration: 1.0, fps: 60}
objects:
  elastic_target:
    shape: {type: box, size: [0.3, 0.2]}
    position: [0.25, 0.1]
    material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}
    color: "#ff8800"
  snow_target:
    shape: {type: box, size: [0.3, 0.2]}
    position: [0.75, 0.1]
    material: {type: snow}
    color: "#eef2ff"
  water_target:
    shape: {type: box, size: [0.3, 0.2]}
    position: [1.35, 0.1]
    material: {type: water}
    color: "#3399ff"
  ball_on_elastic: &ball
    shape: {type: disk, radius: 0.05}
    position: [0.25, 0.42]
    material: {type: elastic, E: 4.0e5, nu: 0.3, density: 1000}
    velocity: [0.0, -4.0]
    color: "#ee3366"
  ball_on_snow:
    <<: *ball
    position: [0.75, 0.42]
  ball_on_water:
    <<: *ball
    position: [1.35, 0.42]
profiles:
  quick:
    domain: {n_grid: 72}
    time: {duration: 0.4, fps: 30}
