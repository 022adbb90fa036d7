particle_count-quick:
  metrics:
    ball_energy_absorbed:
      abs: 0.224
      rel: 1.0e-06
    ball_rebound_speed:
      abs: 2.03
      rel: 1.0e-06
    mass_factor:
      abs: 0.131
      rel: 1.0e-06
    penetration_depth:
      abs: 0.0234
      rel: 1.0e-06
    penetration_time:
      abs: 0.099
      rel: 1.0e-06
    target_intact:
      abs: 0.0
      rel: 1.0e-06
  source: 4 x the seed-to-seed standard deviation over 2 sampling seeds, per point
    in particle_count-quick-tolerance.csv (here the largest over the points), measured
    2026-12-12
youngs_modulus-quick:
  metrics:
    bounce_height:
      abs: 0.0485
      rel: 1.0e-06
    contact_duration:
      abs: 0.00565
      rel: 1.0e-06
    contact_start:
      abs: 8.82e-05
      rel: 1.0e-06
    energy_drift:
      abs: 0.0
      rel: 1.0e-06
    max_cfl:
      abs: 0.00415
      rel: 1.0e-06
    max_compression:
      abs: 0.00892
      rel: 1.0e-06
    recovered:
      abs: 0.697
      rel: 1.0e-06
    restitution:
      abs: 0.0262
      rel: 1.0e-06
    shape_error:
      abs: 0.00731
      rel: 1.0e-06
  source: 4 x the seed-to-seed standard deviation over 3 sampling seeds, per point
    in youngs_modulus-quick-tolerance.csv (here the largest over the points), measured
    2026-12-12
youngs_modulus_snow-quick:
  metrics:
    bounced:
      abs: 0.0
      rel: 1.0e-06
    exploded:
      abs: 0.0
      rel: 1.0e-06
    fragments.count:
      abs: 6.11
      rel: 1.0e-06
    fragments.largest:
      abs: 0.149
      rel: 1.0e-06
    fragments.spread:
      abs: 1.13
      rel: 1.0e-06
    max_cfl:
      abs: 6.05e-05
      rel: 1.0e-06
    max_compression:
      abs: 0.272
      rel: 1.0e-06
    max_speed:
      abs: 0.681
      rel: 1.0e-06
  source: 4 x the seed-to-seed standard deviation over 3 sampling seeds, per point
    in youngs_modulus_snow-quick-tolerance.csv (here the largest over the points),
    measured 2026-12-12
