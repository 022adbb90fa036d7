# Study 1 of the lab report in 3D: Young's modulus against bounce for an elastic cube.
#   sweep run configs/youngs_modulus_3d.yaml                 # 5 values of E, 3e4 .. 3e6 Pa, dx 12.5 mm
#   sweep run configs/youngs_modulus_3d.yaml --profile quick # 3 values on a 25 mm grid (a few minutes)
# Physics as in 2D: contact time ~ 2 L / c, c = sqrt(E / rho), so contact_duration ~ E^-1/2 while the cube
# is stiff enough not to flatten and soft enough that the contact lasts many dx / v (the grid resolves the
# contact layer to about one cell: at dx = 12.5 mm and v = 2.4 m/s a floor of ~5 ms), hence the E range.
name: youngs_modulus_3d
description: "3D elastic cube drop: E against contact time, bounce and compression"
scene: studies/block_drop_3d.yaml
sweep:
  - alias: E
    path: objects.block.material.E
    logspace: {start: 3.0e4, stop: 3.0e6, num: 5}
metrics:
  - {name: contact_start, params: {object: block}}
  - {name: contact_duration, params: {object: block}}
  - {name: bounce_height, params: {object: block}}
  - {name: restitution, params: {object: block}}
  - {name: max_compression, params: {object: block}}
  - {name: max_cfl}
  - {name: energy_drift}
record: {fields: [position, velocity], every: 100}
profiles:
  quick:
    scene_profile: quick
    sweep:
      E: {values: [3.0e4, 3.0e5, 3.0e6]}
