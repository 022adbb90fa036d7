# Four water jets hit a square elastic block from four sides. Gravity is off so the block stays in the
# middle: it is squeezed, wobbles, and the water sprays off its corners (fluid-solid interaction).
# Set gravity: [0, -9.81] to drop the block while it is hit.
name: four_jets
description: "four water jets hit an elastic block from four sides (lab report section 4.3)"
domain: {dim: 2, size: [1.0, 1.0], n_grid: 128}
gravity: [0, 0]
walls: {default: {type: separate}}
time: {duration: 1.0, fps: 60}
objects:
  block:
    shape: {type: box, size: [0.2, 0.2]}
    position: [0.5, 0.5]
    material: {type: elastic, E: 2.0e5, nu: 0.3, density: 1000}
    color: "#ff8800"
emitters:
  from_left:   {position: [0.04, 0.5], width: 0.04, direction: [1, 0], speed: 3.5, stop: 0.5, material: {type: water}, color: "#3399ff"}
  from_right:  {position: [0.96, 0.5], width: 0.04, direction: [-1, 0], speed: 3.5, stop: 0.5, material: {type: water}, color: "#33bbee"}
  from_bottom: {position: [0.5, 0.04], width: 0.04, direction: [0, 1], speed: 3.5, stop: 0.5, material: {type: water}, color: "#5577ff"}
  from_top:    {position: [0.5, 0.96], width: 0.04, direction: [0, -1], speed: 3.5, stop: 0.5, material: {type: water}, color: "#77ccff"}
profiles:
  quick:
    domain: {n_grid: 48}
    time: {duration: 0.5, fps: 30}
    emitters:
      from_left: {width: 0.06}
      from_right: {width: 0.06}
      from_bottom: {width: 0.06}
      from_top: {width: 0.06}
