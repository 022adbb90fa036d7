# Hard cases (project issue 7): every case runs with the adaptive dt (cfl 0.4) and must finish with a finite
# state and bounded energy: `energy_excess` = max (E_total - E_total(0)) / (|K0| + |G0| + |E0|) <= 0.05
# ("total energy rising above its start plus external work by more than a few percent", references.md
# s. 4; no emitters here, so the external work is zero and gravity is inside E_total). The two `forced_*`
# cases force a fixed dt far above the CFL limit and are declared as expected to diverge; the summary names
# the check that stopped them (diverged_check).
#
# One `case` axis zips a label (the scene description), the objects and the time settings (each case's
# duration differs, which also keeps the zipped values distinct as the sweep layer requires).
name: stability
description: "hard cases: stiffness over 6 decades, fast impacts, thin beam, water, hardening snow, walls, ppc"
scene:
  name: stability
  domain: {dim: 2, size: [1.0, 1.0], n_grid: 32}
  gravity: [0.0, -9.81]
  walls: {default: {type: separate}}
  time: {duration: 0.3, fps: 20, cfl: 0.4}
  objects:
    block:
      shape: {type: box, size: [0.2, 0.2]}
      position: [0.5, 0.12]
      material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}
sweep:
  - alias: case
    path: description
    zip: case
    values: [elastic_E1e4, elastic_E1e6, elastic_E1e8, elastic_E1e10, snow_E1.4e3, snow_E1.4e5, snow_E1.4e7,
             snow_E1.4e9, impact_0.3c, thin_beam, water_column, snow_hardening, against_walls, ppc_1, ppc_36,
             forced_dt_elastic, forced_dt_water]
  - alias: objects
    path: objects
    zip: case
    values:
      # E over 6 decades, elastic: a 0.2 m block dropped 2 cm onto the floor
      - &o_elastic_E1e4 {block: {shape: {type: box, size: [0.2, 0.2]}, position: [0.5, 0.12],
                 material: {type: elastic, E: 1.0e4, nu: 0.3, density: 1000}}}
      - &o_elastic_E1e6 {block: {shape: {type: box, size: [0.2, 0.2]}, position: [0.5, 0.12],
                 material: {type: elastic, E: 1.0e6, nu: 0.3, density: 1000}}}
      - &o_elastic_E1e8 {block: {shape: {type: box, size: [0.2, 0.2]}, position: [0.5, 0.12],
                 material: {type: elastic, E: 1.0e8, nu: 0.3, density: 1000}}}
      - &o_elastic_E1e10 {block: {shape: {type: box, size: [0.2, 0.2]}, position: [0.5, 0.12],
                 material: {type: elastic, E: 1.0e10, nu: 0.3, density: 1000}}}
      # E over 6 decades, snow (Stomakhin defaults otherwise): a 0.1 m ball dropped 5 cm
      - &o_snow_E1_4e3 {snowball: {shape: {type: disk, radius: 0.1}, position: [0.5, 0.15], material: {type: snow, E: 1.4e3}}}
      - &o_snow_E1_4e5 {snowball: {shape: {type: disk, radius: 0.1}, position: [0.5, 0.15], material: {type: snow, E: 1.4e5}}}
      - &o_snow_E1_4e7 {snowball: {shape: {type: disk, radius: 0.1}, position: [0.5, 0.15], material: {type: snow, E: 1.4e7}}}
      - &o_snow_E1_4e9 {snowball: {shape: {type: disk, radius: 0.1}, position: [0.5, 0.15], material: {type: snow, E: 1.4e9}}}
      # impact at 0.3 x the P-wave speed (c_p = 11.6 m/s): 3.5 m/s into the floor
      - &o_impact_0_3c {disk: {shape: {type: disk, radius: 0.1}, position: [0.5, 0.3], velocity: [0.0, -3.5],
                material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}}}
      # a beam one cell thick (dx = 1/32 m), tilted 10 degrees, falling onto the floor
      - &o_thin_beam {beam: {shape: {type: box, size: [0.6, 0.03125]}, position: [0.5, 0.25], rotation: 10.0,
                material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}}}
      # water column in the corner (touching the left wall and the floor) collapsing
      - &o_water_column {water: {shape: {type: box, size: [0.3, 0.6]}, position: [0.15, 0.3], material: {type: water}}}
      # snow slammed into the floor at 6 m/s: compaction, hardening up to h_max = 10
      - &o_snow_hardening {snowball: {shape: {type: disk, radius: 0.1}, position: [0.5, 0.3], velocity: [0.0, -6.0],
                    material: {type: snow, xi: 10.0, h_max: 10.0}}}
      # particles started against the walls: a block filling the lower-left corner, pushed into it at 1 m/s
      - &o_against_walls {block: {shape: {type: box, size: [0.25, 0.25]}, position: [0.125, 0.125], velocity: [-1.0, -1.0],
                 material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}}}
      # very low and very high particles per cell
      - &o_ppc_1 {block: {shape: {type: box, size: [0.2, 0.2]}, position: [0.5, 0.2], sampling: {ppc: 1},
                 material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}}}
      - &o_ppc_36 {block: {shape: {type: box, size: [0.2, 0.2]}, position: [0.5, 0.2], sampling: {ppc: 36},
                 material: {type: elastic, E: 1.0e5, nu: 0.3, density: 1000}}}
      # forced oversized dt: c dt / dx = 116 x 2e-3 x 32 = 7.4 (elastic E = 1e7) and 14.1 x 1e-2 x 32 = 4.5
      - &o_forced_dt_elastic {block: {shape: {type: box, size: [0.2, 0.2]}, position: [0.5, 0.2],
                 material: {type: elastic, E: 1.0e7, nu: 0.3, density: 1000}}}
      - &o_forced_dt_water {water: {shape: {type: box, size: [0.25, 0.5]}, position: [0.125, 0.25], material: {type: water}}}
  - alias: time
    path: time
    zip: case
    values:
      - &t_elastic_E1e4 {duration: 0.40, fps: 20}
      - &t_elastic_E1e6 {duration: 0.30, fps: 20}
      - &t_elastic_E1e8 {duration: 0.15, fps: 20}
      - &t_elastic_E1e10 {duration: 0.10, fps: 20}
      - &t_snow_E1_4e3 {duration: 0.45, fps: 20}
      - &t_snow_E1_4e5 {duration: 0.35, fps: 20}
      - &t_snow_E1_4e7 {duration: 0.20, fps: 20}
      - &t_snow_E1_4e9 {duration: 0.12, fps: 25}
      - &t_impact_0_3c {duration: 0.25, fps: 20}
      - &t_thin_beam {duration: 0.50, fps: 20}
      - &t_water_column {duration: 0.60, fps: 20}
      - &t_snow_hardening {duration: 0.26, fps: 50}
      - &t_against_walls {duration: 0.55, fps: 20}
      - &t_ppc_1 {duration: 0.65, fps: 20}
      - &t_ppc_36 {duration: 0.70, fps: 20}
      - &t_forced_dt_elastic {duration: 0.30, fps: 20, fixed_dt: 2.0e-3}
      - &t_forced_dt_water {duration: 0.50, fps: 20, fixed_dt: 1.0e-2}
expect_diverged:
  - {case: [forced_dt_elastic, forced_dt_water]}
metrics:
  - {name: energy_excess}
  - {name: energy_drift}
  - {name: max_cfl}
  - {name: substeps_total}
  - {name: finite_state}
record: {fields: [position, velocity], every: 1000}
profiles:
  full: {}
  quick:
    # tests/test_stability_quick.py: n_grid 16 and a subset of the cases (one per kind of difficulty)
    scene_sets: {domain.n_grid: 16}
    sweep:
      case: {values: [elastic_E1e4, elastic_E1e10, impact_0.3c, thin_beam, water_column, snow_hardening, against_walls, ppc_1, forced_dt_elastic, forced_dt_water]}
      objects: {values: [*o_elastic_E1e4, *o_elastic_E1e10, *o_impact_0_3c, *o_thin_beam, *o_water_column, *o_snow_hardening, *o_against_walls, *o_ppc_1, *o_forced_dt_elastic, *o_forced_dt_water]}
      time: {values: [*t_elastic_E1e4, *t_elastic_E1e10, *t_impact_0_3c, *t_thin_beam, *t_water_column, *t_snow_hardening, *t_against_walls, *t_ppc_1, *t_forced_dt_elastic, *t_forced_dt_water]}
