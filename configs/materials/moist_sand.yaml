# Moist sand of discs, the capillary cohesion as the constant contact pull. The parameters are the
# second search's choice (python -m coupling.calibrate moist_sand --search --size full;
# docs/CALIBRATION.md, docs/img/calibration/moist_sand_search.json), and they do NOT meet the targets:
# no disc parameters did. The peak friction angle stays at 22-33 deg (target 34), and before the
# hopper was tapped the heaps steep enough for the repose jammed in it on half the beds. The bulk
# density and the cohesion intercept pass. moist_sand_clumps (clumps and capillary bridges) meets the
# repose and misses the peak angle by 0.7 deg, at about three times a disc bed's cost. Eighteenth
# session: the density box now settles as the coupled bed does, so the solid density was reset to
# target / area fraction of that box (2312 -> 2224 kg/m^3) and cohesion_N scaled with it; re-verified
# as it stands on its 4 beds (--verify --size full): density (1793 kg/m^3) and intercept (1.0 kPa)
# pass; the peak and residual angles (29.1, 24.9 deg) miss. Nineteenth session: the hopper is tapped
# when it arches, so all 4 heaps drain (they jammed on 3 beds before): repose 29.7 deg (26.7-32.7 over
# the beds), below its 37.5 +- 2; the compression specimen is struck off flush, so all 4 beds load
# (0.45 MPa).
name: moist_sand
description: moist (damp) sand with apparent capillary cohesion
contact:
  solid_density_kg_m3: 2224.0807855527682  # target bulk density / calibrated area fraction (rho_bulk = phi_2D rho_s; docs/CALIBRATION.md)
  k_n_N_m: 1.0e6
  k_t_ratio: 0.2857
  restitution: 0.2
  friction: 0.7544646400947608  # the search's choice (search.json)
  wall_friction: 0.5
  rolling_friction: 0.28465984966002944  # the search's choice (search.json)
  cohesion_N: 67.1420614506496  # the search's choice (search.json), scaled with the solid density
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
calibrated:                       # the means of python -m coupling.calibrate moist_sand --verify (verify.json): the material as it stands
  repose_deg: 29.709352997032305   # mean of 4 beds
  friction_angle_deg: 29.128919891767808   # mean of 4 beds
  residual_friction_angle_deg: 24.904485954329388   # mean of 4 beds
  cohesion_Pa: 988.7801822231811   # mean of 4 beds
  bulk_density_kg_m3: 1792.7967699718124   # mean of 4 beds
  bulk_stiffness_Pa: 447279.6016596229   # mean of 4 beds
  measured_by: "python -m coupling.calibrate moist_sand --verify --seeds 1 2 3 4 (size full): means over those beds (docs/img/calibration/moist_sand_verify.json; chosen by its search: moist_sand_search.json, solid density reset on the free-fall density box)"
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
