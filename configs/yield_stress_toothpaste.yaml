# The toothpaste fountain's paste against its yield stress: a runny paste (30 Pa) spreads at the top like
# the water jet, a stiff one (3 kPa and up) stands up as a ribbon and buckles (see snapshots.png). The
# quick profile's final centre of mass is about the same for both (0.72, 0.23 m): both have come down by
# 0.8 s; compare the snapshots, or a full run's pile.
#   sweep run configs/yield_stress_toothpaste.yaml --profile quick
name: yield_stress_toothpaste
description: "toothpaste fountain: Herschel-Bulkley yield stress against how the paste piles up"
scene: scenes/toothpaste_fountain.yaml
sweep:
  - alias: yield_stress
    path: emitters.paste.material.yield_stress
    values: [30.0, 300.0, 1000.0, 3000.0, 1.0e4]
    units: Pa
metrics:
  - {name: final_com, params: {object: paste}}
  - {name: max_speed}
  - {name: max_cfl}
record: {fields: [position, velocity], every: 10}
profiles:
  quick:
    scene_profile: quick
    sweep:
      yield_stress: {values: [30.0, 3000.0]}
    record: {every: 6}
