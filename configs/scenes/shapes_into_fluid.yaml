# A disk, a rectangle (broad face first) and a triangle (point first, the "streamlined" one) of equal
# area and the same elastic material are shot down into a water pool. The broad rectangle is braked
# hardest; the report saw the triangle tilt and then meet more resistance than expected.
name: shapes_into_fluid
description: "disk, rectangle and triangle of elastic shot into a pool: drag vs contact area (section 4.3)"
domain: {dim: 2, size: [1.5, 1.0], n_grid: 192}
gravity: [0, -9.81]
# separating walls hold the pool; it starts at the hydrostatic pressure of its weight, so it stays at rest
# until the bodies arrive
walls: {default: {type: separate}}
time: {duration: 1.0, fps: 60}
objects:
  pool:
    shape: {type: box, size: [1.5, 0.4]}
    position: [0.75, 0.2]
    hydrostatic: true
    material: {type: water}
    color: "#3399ff"
  disk:
    shape: {type: disk, radius: 0.0564}         # area 0.0100 m^2
    position: [0.25, 0.62]
    material: &solid {type: elastic, E: 3.0e5, nu: 0.3, density: 1500}
    velocity: [0.0, -4.0]
    color: "#ff8800"
  rectangle:
    shape: {type: box, size: [0.16, 0.0625]}    # area 0.0100 m^2, broad face down
    position: [0.75, 0.62]
    material: *solid
    velocity: [0.0, -4.0]
    color: "#66cc33"
  triangle:
    shape: {type: triangle, vertices: [[-0.07, 0.0715], [0.07, 0.0715], [0.0, -0.0715]]}   # area 0.0100 m^2, tip down
    position: [1.25, 0.62]
    material: *solid
    velocity: [0.0, -4.0]
    color: "#ee3366"
profiles:
  quick:
    domain: {n_grid: 72}
    time: {duration: 0.4, fps: 30}
