# Common earth (silty/clayey soil): initial disc micro-parameters (NOT calibrated).
name: common_earth
description: common earth, dry to moist, silty and clayey
contact:
  solid_density_kg_m3: 2650.0
  k_n_N_m: 1.0e6
  k_t_ratio: 0.2857
  restitution: 0.2
  friction: 0.6
  wall_friction: 0.5
  rolling_friction: 0.15
  cohesion_N: 100.0
bed:
  radius_m: 0.01
  radius_spread: 0.2
shape:
  kind: disc
targets:
  repose_deg: {value: 32.5, tolerance: 2.0, range: [20, 45], source: "Caterpillar Performance Handbook, angles of repose (as quoted in REFERENCES.md, Calibrating a DEM soil): dry common earth 20-45 deg"}
  friction_angle_deg: {value: 30.0, tolerance: 2.0, range: [25, 35], source: "standard geotechnical range for silty and clayey earth, about 25-35 deg (e.g. Das 2010; NAVFAC DM-7.02 typical properties of compacted soils)"}
  residual_friction_angle_deg: {value: 25.0, tolerance: 2.0, range: [20, 30], source: "standard geotechnical range, large-strain angle of silty/clayey earth about 20-30 deg (e.g. Das 2010)"}
  cohesion_Pa: {value: 12500.0, tolerance: 7500.0, source: "standard geotechnical range of c' for compacted silty/clayey earth, about 5-20 kPa (e.g. NAVFAC DM-7.02)"}
  bulk_density_kg_m3: {value: 1705.0, tolerance: 51.1, range: [1510, 1900], source: "Caterpillar Performance Handbook (e.g. Edition 44, 2014), Tables: approximate weights of materials, loose to bank kg/m3: earth, dry packed, loose 1510 / bank 1900 (approximate)"}
  bulk_stiffness_Pa: {value: 4.4e7, tolerance: 2.4e7, source: "Bowles, Foundation Analysis and Design, 5th ed. (1996), Table 5-6 ranges of the static modulus E_s; constrained modulus M = 1.35 E_s (nu = 0.3): medium clay E_s 15-50 MPa"}
calibrated: {}
search:                           # python -m coupling.calibrate common_earth --search
  parameters: {friction: [0.4, 1.2], rolling_friction: [0.1, 0.6], cohesion_N: [0.0, 300.0]}
  trials: 16
  rounds: 3
  verify_seeds: [1, 2]
