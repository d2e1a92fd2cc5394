# Moist sand of two-disc clumps held by capillary-style bridges: moist_sand's targets, with the
# particle shape that discs lack (the disc search's peak friction angle stays at 23-31 deg, against
# 34; docs/CALIBRATION.md) and the pendular water as bridges that pull across a gap after contact
# (contact.cohesion_range_m; taichi_dem.LinearSpringDashpot). A coupled bed (bed.material) of this
# material is made of its clumps. Calibrated by python -m coupling.calibrate
# moist_sand_clumps --search --size quick (docs/CALIBRATION.md) on 4 verification beds. Eighteenth
# session: the density box now settles as the coupled bed does, so the solid density was reset to
# target / area fraction of that box (2490 -> 2246 kg/m^3) and cohesion_N scaled with it; re-verified
# as it stands on 12 beds (--verify; 6 in the eighteenth session, 6 more in the nineteenth): the repose
# (36.3 deg, interval 32.6-40.1; the beds scatter by 5.9 deg), the residual angle (32.6), the cohesion
# intercept (1.1 kPa) and the bulk density (1802 kg/m^3) meet their targets; the peak friction angle
# (36.7 deg, interval 34.5-38.8) misses its 34 +- 2 by 0.7 deg; the stiffness (0.83 MPa on the struck-off
# specimen, twentieth session) is 29x short. Friction 0.40 and 0.50 moved no angle beyond the beds' scatter.
# Nor did rolling friction 0.22 with a 42 N pull (twenty-first session: peak 37.4 deg on the same 12 beds),
# nor a search with three beds a design point (twenty-third session: its choice, friction 0.36, rolling
# friction 0.15, pull 32 N, peaked at 37.0 deg on the 12 beds). Over the five sets the 60 beds peak at
# 37.2 [36.1, 38.3] deg (docs/CALIBRATION.md, "Twenty-third session"). The same file at --size full peaks at
# 30.7 [29.1, 32.2] deg on 4 beds, and the full box at two other shear speeds at 34.3 and 34.6: the peak
# moves by 2-4 deg with the box and the speed, more than its 2-degree tolerance.
name: moist_sand_clumps
description: moist (damp) sand, elongated grains as two-disc clumps, capillary bridges
contact:
  solid_density_kg_m3: 2245.750121201695  # target bulk density / calibrated area fraction (rho_bulk = phi_2D rho_s; docs/CALIBRATION.md)
  k_n_N_m: 4.0e6                  # per metre of disc thickness; as dry_sand_clumps (the 20 kPa box needs it)
  k_t_ratio: 0.2857
  restitution: 0.2
  friction: 0.45392637258020063  # calibrated (search.json)
  wall_friction: 0.5
  rolling_friction: 0.3  # calibrated (search.json; the searched range's upper bound)
  cohesion_N: 32.90318049309557  # calibrated (search.json): the bridge's pull-off force (N per m of depth) at the 10 mm radius
  # rupture gap 1 mm = 0.05 d: a liquid bridge ruptures at about (1 + theta / 2) V^(1/3) (Lian, Thornton &
  # Adams 1993, J. Colloid Interface Sci. 161, 138); V ~ 1e-4 d^3 per bridge, the pendular state of a
  # damp sand (a few per cent water); scaled with r by the coarse-graining rule (a length)
  cohesion_range_m: 0.001
bed:
  radius_m: 0.01
  radius_spread: 0.2
shape:
  kind: clump
  members: [[-0.4, 0.0, 0.75], [0.4, 0.0, 0.75]]   # [dx, dy, r] in units of bed.radius_m (dry_sand_clumps')
targets:
  repose_deg: {value: 37.5, tolerance: 2.0, range: [30, 45], source: "Caterpillar Performance Handbook, angles of repose (as quoted in REFERENCES.md, Calibrating a DEM soil): moist sand 30-45 deg"}
  friction_angle_deg: {value: 34.0, tolerance: 2.0, range: [28, 40], source: "Das, Principles of Geotechnical Engineering (7th ed., 2010), typical drained friction angles of sands: about 28-40 deg, loose to dense"}
  residual_friction_angle_deg: {value: 33.0, tolerance: 2.0, range: [30, 36], source: "Bolton (1986), The strength and dilatancy of sands, Geotechnique 36(1) 65-78: critical-state angle of quartz sand about 33 deg"}
  cohesion_Pa: {value: 2500.0, tolerance: 2500.0, source: "apparent (capillary) cohesion of moist sand, 0-5 kPa (Lu and Likos, Unsaturated Soil Mechanics, 2004)"}
  bulk_density_kg_m3: {value: 1795.0, tolerance: 53.9, range: [1690, 1900], source: "Caterpillar Performance Handbook (e.g. Edition 44, 2014), Tables: approximate weights of materials, loose to bank kg/m3: sand, damp, loose 1690 / bank 1900 (approximate)"}
  bulk_stiffness_Pa: {value: 2.4e7, tolerance: 1.0e7, source: "Bowles, Foundation Analysis and Design, 5th ed. (1996), Table 5-6 ranges of the static modulus E_s; constrained modulus M = 1.35 E_s (nu = 0.3): loose sand E_s 10-25 MPa"}
calibrated:                       # the means of python -m coupling.calibrate moist_sand_clumps --verify (verify.json): the material as it stands
  repose_deg: 36.344874373597364   # mean of 12 beds
  friction_angle_deg: 36.67309734233169   # mean of 12 beds
  friction_angle_origin_deg: 39.35721962810457   # mean of 12 beds (the peaks' line through the origin, c = 0)
  residual_friction_angle_deg: 32.614527761078016   # mean of 12 beds
  cohesion_Pa: 1136.3110056841651   # mean of 12 beds
  bulk_density_kg_m3: 1802.2729553404333   # mean of 12 beds
  bulk_stiffness_Pa: 830837.062687324   # mean of 12 beds
  measured_by: "python -m coupling.calibrate moist_sand_clumps --verify --seeds 1 2 3 4 5 6 7 8 9 10 11 12 (size quick): means over those beds (docs/img/calibration/moist_sand_clumps_verify.json; chosen by its search: moist_sand_clumps_search.json, solid density reset on the free-fall density box)"
search:                           # python -m coupling.calibrate moist_sand_clumps --search --size quick (docs/CALIBRATION.md)
  parameters: {friction: [0.3, 1.0], rolling_friction: [0.0, 0.3], cohesion_N: [0.0, 40.0]}
  trials: 12
  rounds: 2
  verify_seeds: [1, 2, 3, 4]
