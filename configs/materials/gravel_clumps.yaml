# Gravel of angular fragments: three-disc triangular clumps (blasted_overburden_clumps' shape) with
# gravel's targets. Clean gravel is cohesionless, so there is no pull and there are no bonds: its
# 30-50 deg repose and 35-45 deg friction angle must come from shape, friction and rolling
# resistance alone (round discs topped out near 23 deg, docs/CALIBRATION.md).
# The contact values below are the search's starting point (NOT calibrated): its first 6 design trials
# reposed at 22.7-24.3 deg over the whole box (docs/CALIBRATION.md, "Gravel of triangular clumps").
# Twenty-third session: with the triangle's lobes pulled apart (shape.spacing 1.45) three heaps stood at
# 27.4-30.1 deg (docs/img/calibration/gravel_clumps_lobed_heaps_s23.json), so the search now varies the spacing.
name: gravel_clumps
description: dry gravel, 6-50 mm; angular fragments as three-disc clumps
contact:
  solid_density_kg_m3: 2650.0
  k_n_N_m: 4.0e6                  # per metre of disc thickness; as the other clump materials
  k_t_ratio: 0.2857
  restitution: 0.3
  friction: 0.7
  wall_friction: 0.5
  rolling_friction: 0.25
  cohesion_N: 0.0
bed:
  radius_m: 0.01
  radius_spread: 0.3
shape:
  kind: clump
  members: [[-0.4, -0.231, 0.6], [0.4, -0.231, 0.6], [0.0, 0.462, 0.6]]   # [dx, dy, r] in units of bed.radius_m: a triangle of 0.8 sides
targets:
  repose_deg: {value: 40.0, tolerance: 2.0, range: [30, 50], source: "Caterpillar Performance Handbook, angles of repose (as quoted in REFERENCES.md, Calibrating a DEM soil): gravel 30-50 deg"}
  friction_angle_deg: {value: 40.0, tolerance: 2.0, range: [35, 45], source: "standard geotechnical range for sandy gravel, about 35-45 deg (e.g. Das 2010)"}
  residual_friction_angle_deg: {value: 36.0, tolerance: 2.0, range: [32, 40], source: "standard geotechnical range, critical-state angle of gravels about 32-40 deg (e.g. Bolton 1986 for the sand end)"}
  cohesion_Pa: {value: 0.0, tolerance: 1000.0, source: "clean gravel is cohesionless (c' = 0)"}
  bulk_density_kg_m3: {value: 1600.0, tolerance: 48.0, range: [1510, 1690], source: "Caterpillar Performance Handbook (e.g. Edition 44, 2014), Tables: approximate weights of materials, loose to bank kg/m3: gravel, dry, loose 1510 / bank 1690 (approximate)"}
  bulk_stiffness_Pa: {value: 1.35e8, tolerance: 6.6e7, source: "Bowles, Foundation Analysis and Design, 5th ed. (1996), Table 5-6 ranges of the static modulus E_s; constrained modulus M = 1.35 E_s (nu = 0.3): loose sand and gravel E_s 50-150 MPa"}
calibrated: {}
search:                           # python -m coupling.calibrate gravel_clumps --search --size quick (docs/CALIBRATION.md)
  parameters: {friction: [0.5, 1.0], rolling_friction: [0.05, 0.5], shape.spacing: [1.0, 1.45]}
  trials: 12
  rounds: 2
  verify_seeds: [1, 2, 3, 4]
