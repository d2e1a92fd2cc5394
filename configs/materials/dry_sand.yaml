# Dry sand: disc micro-parameters calibrated by python -m coupling.calibrate dry_sand --search --size full
# (docs/CALIBRATION.md): its repose angle and bulk density meet their targets; its friction angles do not (discs reach ~29 deg).
# Eighteenth session: the density box now settles as the coupled bed does, so the solid density was reset
# to target / area fraction of that box (1884 -> 1852 kg/m^3); re-verified as it stands on its 4 beds
# (--verify --size full): repose 24.5 deg, intercept 0.7 kPa and density 1506 kg/m^3 pass; the peak and
# residual angles (26.7, 25.5 deg) miss by 5.3 and 5.5 deg.
name: dry_sand
description: dry, clean quartz sand (loose to medium dense)
contact:
  solid_density_kg_m3: 1852.419800036803  # target bulk density / calibrated area fraction (rho_bulk = phi_2D rho_s; docs/CALIBRATION.md)
  k_n_N_m: 1.0e6                  # per metre of disc thickness
  k_t_ratio: 0.2857
  restitution: 0.3
  friction: 0.8511825823181509  # calibrated (search.json)
  wall_friction: 0.5
  rolling_friction: 0.24676706040349522  # calibrated (search.json)
  cohesion_N: 0.0
bed:
  radius_m: 0.01
  radius_spread: 0.2
shape:
  kind: disc
targets:
  repose_deg: {value: 25.0, tolerance: 2.0, range: [20, 30], source: "Caterpillar Performance Handbook, angles of repose (as quoted in REFERENCES.md, Calibrating a DEM soil): dry sand 20-30 deg"}
  friction_angle_deg: {value: 34.0, tolerance: 2.0, range: [28, 40], source: "Das, Principles of Geotechnical Engineering (7th ed., 2010), typical drained friction angles of sands: about 28-40 deg, loose to dense"}
  residual_friction_angle_deg: {value: 33.0, tolerance: 2.0, range: [30, 36], source: "Bolton (1986), The strength and dilatancy of sands, Geotechnique 36(1) 65-78: critical-state angle of quartz sand about 33 deg"}
  cohesion_Pa: {value: 0.0, tolerance: 1000.0, source: "dry clean sand is cohesionless (c' = 0; e.g. Das 2010)"}
  bulk_density_kg_m3: {value: 1510.0, tolerance: 45.3, range: [1420, 1600], source: "Caterpillar Performance Handbook (e.g. Edition 44, 2014), Tables: approximate weights of materials, loose to bank kg/m3: sand, dry, loose 1420 / bank 1600 (approximate)"}
  bulk_stiffness_Pa: {value: 2.4e7, tolerance: 1.0e7, source: "Bowles, Foundation Analysis and Design, 5th ed. (1996), Table 5-6 ranges of the static modulus E_s; constrained modulus M = 1.35 E_s (nu = 0.3): loose sand E_s 10-25 MPa"}
calibrated:                       # the means of python -m coupling.calibrate dry_sand --verify (verify.json): the material as it stands
  repose_deg: 24.499164998751404   # mean of 4 beds
  friction_angle_deg: 26.665955233516808   # mean of 4 beds
  friction_angle_origin_deg: 28.81934548555708   # mean of 4 beds (the peaks' line through the origin, c = 0)
  residual_friction_angle_deg: 25.529937709793042   # mean of 4 beds
  cohesion_Pa: 721.4041779740401   # mean of 4 beds
  bulk_density_kg_m3: 1505.8609995092927   # mean of 4 beds
  bulk_stiffness_Pa: 507023.94936538464   # mean of 4 beds (the compression specimen struck off flush: all 4 load)
  measured_by: "python -m coupling.calibrate dry_sand --verify --seeds 1 2 3 4 (size full): means over those beds (docs/img/calibration/dry_sand_verify.json; chosen by its search: dry_sand_search.json, solid density reset on the free-fall density box)"
tests:
  normal_stresses_Pa: [5000.0, 10000.0, 20000.0]
  compression_stresses_Pa: [2000.0, 20000.0]
search:                           # python -m coupling.calibrate dry_sand --search (docs/CALIBRATION.md)
  parameters: {friction: [0.3, 1.0], rolling_friction: [0.05, 0.5]}
  trials: 12
  rounds: 3
  verify_seeds: [1, 2, 3, 4]
