# Blasted overburden (broken rock with fines): angular fragments as three-disc triangular clumps,
# with contact bonds for the fines' cementation.  As for common_earth_clumps, the bonds are made only
# in the beds that stand for the bank (bench bed, shear box, compression) once settled; a poured heap
# is the unbonded spoil (docs/CALIBRATION.md, "Bonded common earth and blasted overburden").
# Calibrated by python -m coupling.calibrate blasted_overburden_clumps --search --size quick (sixteenth
# session, k_n 4e6: the calibration boxes', not a bench-scale bucket's; friction on its lower bound;
# docs/CALIBRATION.md, "Bonded blasted overburden"). Eighteenth session: the density box now settles as
# the coupled bed does, so the solid density was reset to target / area fraction of that box (2699 ->
# 2467 kg/m^3) and cohesion_N scaled with it; re-verified as it stands on the same 4 beds (--verify):
# the intercept (9.3 kPa) and the bulk density (2009 kg/m^3) meet their targets; the repose (29.7 deg)
# misses its band by 3.3 deg, the peak and residual angles (33.2, 21.8 deg) by 4.8 and 13.2 deg.
name: blasted_overburden_clumps
description: well blasted overburden, broken rock and earth; angular fragments as three-disc clumps, bonded bank
contact:
  solid_density_kg_m3: 2466.5727998684492  # target bulk density / calibrated area fraction (rho_bulk = phi_2D rho_s; docs/CALIBRATION.md)
  k_n_N_m: 4.0e6                  # per metre of disc thickness; as the other clump materials
  k_t_ratio: 0.2857
  restitution: 0.2
  friction: 0.3  # calibrated (search.json)
  wall_friction: 0.5
  rolling_friction: 0.33032762114316955  # calibrated (search.json)
  cohesion_N: 24.386081143821276  # calibrated (search.json): the constant contact pull (N per m of depth) at the 10 mm radius; it acts in the heap too
  bond_strength_N: 983.2280216243984  # calibrated (search.json): tensile (and shear) strength of a contact bond (N per m of depth) at the 10 mm radius
bed:
  radius_m: 0.01
  radius_spread: 0.3
shape:
  kind: clump
  members: [[-0.4, -0.231, 0.6], [0.4, -0.231, 0.6], [0.0, 0.462, 0.6]]   # [dx, dy, r] in units of bed.radius_m: a triangle of 0.8 sides
targets:
  repose_deg: {value: 35.0, tolerance: 2.0, range: [25, 45], source: "Caterpillar Performance Handbook, angles of repose (as quoted in REFERENCES.md, Calibrating a DEM soil): moist common earth 25-45 deg (the handbook has no blasted-overburden entry; taken as moist earth with rock)"}
  friction_angle_deg: {value: 40.0, tolerance: 2.0, range: [35, 45], source: "standard range for rockfill and broken rock at low stress, about 35-45 deg (Barton and Kjaernsli 1981, ASCE J. Geotech. Eng. 107(GT7))"}
  residual_friction_angle_deg: {value: 37.0, tolerance: 2.0, range: [33, 41], source: "standard range for broken rock at large strain, about 33-41 deg (Barton and Kjaernsli 1981)"}
  cohesion_Pa: {value: 10000.0, tolerance: 10000.0, source: "apparent cohesion of blasted overburden from fines and interlock, 0-20 kPa (standard geotechnical range for earth-rock mixtures, e.g. NAVFAC DM-7.02)"}
  bulk_density_kg_m3: {value: 2000.0, tolerance: 60.0, range: [1720, 2280], source: "Caterpillar Performance Handbook (e.g. Edition 44, 2014), Tables: approximate weights of materials, loose to bank kg/m3: decomposed rock, 50 % rock 50 % earth, loose 1720 / bank 2280 (approximate)"}
  bulk_stiffness_Pa: {value: 1.35e8, tolerance: 6.6e7, source: "Bowles, Foundation Analysis and Design, 5th ed. (1996), Table 5-6 ranges of the static modulus E_s; constrained modulus M = 1.35 E_s (nu = 0.3): loose sand and gravel E_s 50-150 MPa (no rockfill entry)"}
calibrated:                       # the means of python -m coupling.calibrate blasted_overburden_clumps --verify (verify.json): the material as it stands
  repose_deg: 29.69864998239562   # mean of 4 beds
  friction_angle_deg: 33.188334521508494   # mean of 4 beds
  residual_friction_angle_deg: 21.802056641341725   # mean of 4 beds
  cohesion_Pa: 9304.897062841093   # mean of 4 beds
  bulk_density_kg_m3: 2008.6419975128722   # mean of 4 beds
  bulk_stiffness_Pa: 821315.7267576773   # mean of 4 beds
  measured_by: "python -m coupling.calibrate blasted_overburden_clumps --verify --seeds 1 2 3 4 (size quick): means over those beds (docs/img/calibration/blasted_overburden_clumps_verify.json; chosen by its search: blasted_overburden_clumps_search.json, solid density reset on the free-fall density box)"
search:                           # python -m coupling.calibrate blasted_overburden_clumps --search --size quick (docs/CALIBRATION.md)
  # cohesion_N: the constant contact pull, which also acts in the unbonded heap (see common_earth_clumps)
  parameters: {friction: [0.3, 1.0], rolling_friction: [0.05, 0.4], bond_strength_N: [0.0, 1200.0], cohesion_N: [0.0, 100.0]}
  trials: 16
  rounds: 2
  verify_seeds: [1, 2, 3, 4]
