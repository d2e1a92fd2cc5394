# Dry sand of two-disc clumps (elongated grains, aspect 1.53): dry_sand's targets, with the particle shape
# that discs lack. Calibrated by python -m coupling.calibrate dry_sand_clumps --search --size quick
# (docs/CALIBRATION.md): on its 4 verification beds repose and bulk density met their targets and the
# peak friction angle missed by 0.2 deg (36.2 against 34 +- 2). Eighteenth session: the density box now
# settles as the coupled bed does, so the solid density was reset to target / area fraction of that box
# (1928 -> 1863 kg/m^3); re-verified as it stands on 6 beds (--verify): density (1524 kg/m^3) and
# intercept pass; repose 28.1 deg misses by 1.1, peak angle 37.7 [31.7, 43.8] deg by 1.7, residual
# 28.8 deg by 2.2 (the seventeenth session's 6 beds: 27.2, 41.8, 33.2; the shear box's servo changed
# after this calibration, docs/CALIBRATION.md, "Re-verifying"): the material needs a new search.
# Nineteenth session, 12 beds: repose 27.9 [26.8, 28.9] misses by 0.9, peak 36.6 [33.1, 40.2] by 0.6,
# residual 28.9 by 2.1, and the free fit's intercept (1.3 kPa, a cohesionless sand's) by 0.3 kPa. At
# --size full the search's parameters gave repose 28.7, peak 32.5 deg, density 1540 before the reset
# (docs/img/calibration/dry_sand_clumps_full_check.json): calibrate at the size you quote. A coupled
# bed (bed.material) of this material is made of its clumps.
# Twenty-first session: rolling friction 0.269 -> 0.20, the step the search's response surface gave for
# lowering the repose and the peak together (docs/CALIBRATION.md, "Twenty-first session"); verified on
# the same 12 beds: repose 26.2 [25.3, 27.2], peak 35.3 [32.7, 37.8], residual 31.7 deg, density 1521
# kg/m^3 all meet their targets; the free fit's intercept (1.16 kPa) misses its 1 kPa by 0.16 kPa.
name: dry_sand_clumps
description: dry, clean quartz sand (loose to medium dense), elongated grains as two-disc clumps
contact:
  solid_density_kg_m3: 1863.411523945661  # target bulk density / calibrated area fraction (rho_bulk = phi_2D rho_s; docs/CALIBRATION.md)
  k_n_N_m: 4.0e6                  # per metre of disc thickness; 4 x dry_sand's: at 1e6 the 20 kPa shear box presses member contacts past the 0.4 r overlap guard
  k_t_ratio: 0.2857
  restitution: 0.3
  friction: 0.6134543224683099  # calibrated (search.json)
  wall_friction: 0.5
  rolling_friction: 0.2  # the search's 0.269 lowered along its response surface (twenty-first session, docs/CALIBRATION.md)
  cohesion_N: 0.0
bed:
  radius_m: 0.01
  radius_spread: 0.2
shape:
  kind: clump
  members: [[-0.4, 0.0, 0.75], [0.4, 0.0, 0.75]]   # [dx, dy, r] in units of bed.radius_m
targets:
  repose_deg: {value: 25.0, tolerance: 2.0, range: [20, 30], source: "Caterpillar Performance Handbook, angles of repose (as quoted in REFERENCES.md, Calibrating a DEM soil): dry sand 20-30 deg"}
  friction_angle_deg: {value: 34.0, tolerance: 2.0, range: [28, 40], source: "Das, Principles of Geotechnical Engineering (7th ed., 2010), typical drained friction angles of sands: about 28-40 deg, loose to dense"}
  residual_friction_angle_deg: {value: 33.0, tolerance: 2.0, range: [30, 36], source: "Bolton (1986), The strength and dilatancy of sands, Geotechnique 36(1) 65-78: critical-state angle of quartz sand about 33 deg"}
  cohesion_Pa: {value: 0.0, tolerance: 1000.0, source: "dry clean sand is cohesionless (c' = 0; e.g. Das 2010)"}
  bulk_density_kg_m3: {value: 1510.0, tolerance: 45.3, range: [1420, 1600], source: "Caterpillar Performance Handbook (e.g. Edition 44, 2014), Tables: approximate weights of materials, loose to bank kg/m3: sand, dry, loose 1420 / bank 1600 (approximate)"}
  bulk_stiffness_Pa: {value: 2.4e7, tolerance: 1.0e7, source: "Bowles, Foundation Analysis and Design, 5th ed. (1996), Table 5-6 ranges of the static modulus E_s; constrained modulus M = 1.35 E_s (nu = 0.3): loose sand E_s 10-25 MPa"}
calibrated:                       # the means of python -m coupling.calibrate dry_sand_clumps --verify (verify.json): the material as it stands
  repose_deg: 26.22634570593029   # mean of 12 beds
  friction_angle_deg: 35.280971201468326   # mean of 12 beds
  friction_angle_origin_deg: 38.136192622558376   # mean of 12 beds (the peaks' line through the origin, c = 0)
  residual_friction_angle_deg: 31.685024123889747   # mean of 12 beds
  cohesion_Pa: 1162.569104271486   # mean of 12 beds
  bulk_density_kg_m3: 1520.8961047809053   # mean of 12 beds
  bulk_stiffness_Pa: 931158.8313537124   # mean of 12 beds
  measured_by: "python -m coupling.calibrate dry_sand_clumps --verify --seeds 1 2 3 4 5 6 7 8 9 10 11 12 (size quick): means over those beds (docs/img/calibration/dry_sand_clumps_verify.json; chosen by its search: dry_sand_clumps_search.json, solid density reset on the free-fall density box, rolling friction lowered along the search's surface)"
tests:
  normal_stresses_Pa: [5000.0, 10000.0, 20000.0]
  compression_stresses_Pa: [2000.0, 20000.0]
search:                           # python -m coupling.calibrate dry_sand_clumps --search --size quick (docs/CALIBRATION.md)
  parameters: {friction: [0.3, 1.0], rolling_friction: [0.0, 0.3]}
  trials: 10
  rounds: 2
  verify_seeds: [1, 2, 3, 4]
