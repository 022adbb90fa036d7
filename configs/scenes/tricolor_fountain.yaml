# Three water fountains, each its own colour, aimed so their sprays meet over the middle: the colours
# show how the liquids mix (they are one fluid; only the colour tells them apart).
name: tricolor_fountain
description: "three coloured water jets that meet and mix (lab report section 4.1)"
domain: {dim: 2, size: [1.0, 1.0], n_grid: 128}
gravity: [0, -9.81]
walls: {default: {type: separate}}
time: {duration: 2.5, fps: 60}
emitters:
  red:
    position: [0.2, 0.05]
    width: 0.025
    direction: [0.35, 1.0]
    speed: 3.4
    stop: 2.0
    material: {type: water}
    color: "#ff4040"
  green:
    position: [0.5, 0.05]
    width: 0.025
    direction: [0.0, 1.0]
    speed: 3.0
    stop: 2.0
    material: {type: water}
    color: "#40e060"
  blue:
    position: [0.8, 0.05]
    width: 0.025
    direction: [-0.35, 1.0]
    speed: 3.4
    stop: 2.0
    material: {type: water}
    color: "#4080ff"
profiles:
  quick:
    domain: {n_grid: 48}
    time: {duration: 0.8, fps: 30}
    emitters: {red: {width: 0.04}, green: {width: 0.04}, blue: {width: 0.04}}
