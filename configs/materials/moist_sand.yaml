# Moist sand of discs: initial micro-parameters (NOT calibrated). The capillary cohesion is the constant
# contact pull. Two searches (docs/CALIBRATION.md, docs/img/calibration/moist_sand_search*.json) found
# no disc parameters that meet the targets: the peak friction angle stays at 22-33 deg (target 34),
# and the heaps steep enough for the repose (35-37 deg) jam in the hopper on half the beds. Use
# moist_sand_clumps (clumps and capillary bridges) for the calibration tests; coupled beds are discs.
name: moist_sand
description: moist (damp) sand with apparent capillary cohesion
contact:
  solid_density_kg_m3: 2650.0
  k_n_N_m: 1.0e6
  k_t_ratio: 0.2857
  restitution: 0.2
  friction: 0.5
  wall_friction: 0.5
  rolling_friction: 0.15
  cohesion_N: 50.0                # about the apparent cohesion x a diameter (2.5 kPa x 0.02 m)
bed:
  radius_m: 0.01
  radius_spread: 0.2
shape:
  kind: disc
targets:
  repose_deg: {value: 37.5, tolerance: 2.0, range: [30, 45], source: "Caterpillar Performance Handbook, angles of repose (as quoted in REFERENCES.md, Calibrating a DEM soil): moist sand 30-45 deg"}
  friction_angle_deg: {value: 34.0, tolerance: 2.0, range: [28, 40], source: "Das, Principles of Geotechnical Engineering (7th ed., 2010), typical drained friction angles of sands: about 28-40 deg, loose to dense"}
  residual_friction_angle_deg: {value: 33.0, tolerance: 2.0, range: [30, 36], source: "Bolton (1986), The strength and dilatancy of sands, Geotechnique 36(1) 65-78: critical-state angle of quartz sand about 33 deg"}
  cohesion_Pa: {value: 2500.0, tolerance: 2500.0, source: "apparent (capillary) cohesion of moist sand, 0-5 kPa (Lu and Likos, Unsaturated Soil Mechanics, 2004)"}
  bulk_density_kg_m3: {value: 1795.0, tolerance: 53.9, range: [1690, 1900], source: "Caterpillar Performance Handbook (e.g. Edition 44, 2014), Tables: approximate weights of materials, loose to bank kg/m3: sand, damp, loose 1690 / bank 1900 (approximate)"}
  bulk_stiffness_Pa: {value: 2.4e7, tolerance: 1.0e7, source: "Bowles, Foundation Analysis and Design, 5th ed. (1996), Table 5-6 ranges of the static modulus E_s; constrained modulus M = 1.35 E_s (nu = 0.3): loose sand E_s 10-25 MPa"}
calibrated: {}
search:                           # python -m coupling.calibrate moist_sand --search
  # cohesion_N up to 80 N: the 2-D contact-stress estimate c ~ Z F phi_2D tan(phi) / (pi r) (Z ~ 4,
  # phi_2D ~ 0.82) puts 80 N at about 6 kPa, just above the target band's 5 kPa.  rolling_friction up
  # to 0.45: in the first search (docs/img/calibration/moist_sand_search_first.json) every heap with
  # rolling friction above 0.45 jammed in the 8 d hopper (one at a cohesion of 1.8 N), and so did the
  # verification at 0.41 with 80 N
  parameters: {friction: [0.3, 1.0], rolling_friction: [0.1, 0.45], cohesion_N: [0.0, 80.0]}
  trials: 16
  rounds: 2
  verify_seeds: [1, 2, 3, 4]
