# Gravel: initial disc micro-parameters (NOT calibrated); angular gravel wants clumps (shape.kind: clump).
name: gravel
description: dry gravel, 6-50 mm
contact:
  solid_density_kg_m3: 2650.0
  k_n_N_m: 1.0e6
  k_t_ratio: 0.2857
  restitution: 0.3
  friction: 0.6
  wall_friction: 0.5
  rolling_friction: 0.2
  cohesion_N: 0.0
bed:
  radius_m: 0.01
  radius_spread: 0.25
shape:
  kind: disc
targets:
  repose_deg: {value: 40.0, tolerance: 2.0, range: [30, 50], source: "Caterpillar Performance Handbook, angles of repose (as quoted in REFERENCES.md, Calibrating a DEM soil): gravel 30-50 deg"}
  friction_angle_deg: {value: 40.0, tolerance: 2.0, range: [35, 45], source: "standard geotechnical range for sandy gravel, about 35-45 deg (e.g. Das 2010)"}
  residual_friction_angle_deg: {value: 36.0, tolerance: 2.0, range: [32, 40], source: "standard geotechnical range, critical-state angle of gravels about 32-40 deg (e.g. Bolton 1986 for the sand end)"}
  cohesion_Pa: {value: 0.0, tolerance: 1000.0, source: "clean gravel is cohesionless (c' = 0)"}
  bulk_density_kg_m3: {value: 1600.0, tolerance: 48.0, range: [1510, 1690], source: "Caterpillar Performance Handbook (e.g. Edition 44, 2014), Tables: approximate weights of materials, loose to bank kg/m3: gravel, dry, loose 1510 / bank 1690 (approximate)"}
  bulk_stiffness_Pa: {value: 1.35e8, tolerance: 6.6e7, source: "Bowles, Foundation Analysis and Design, 5th ed. (1996), Table 5-6 ranges of the static modulus E_s; constrained modulus M = 1.35 E_s (nu = 0.3): loose sand and gravel E_s 50-150 MPa"}
calibrated: {}
search:                           # python -m coupling.calibrate gravel --search (discs; clumps for angular gravel)
  parameters: {friction: [0.4, 1.2], rolling_friction: [0.1, 0.6]}
  trials: 12
  rounds: 3
  verify_seeds: [1, 2]
