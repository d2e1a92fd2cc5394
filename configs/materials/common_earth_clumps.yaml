# Common earth (silty/clayey soil): elongated grains as two-disc clumps (dry_sand_clumps' shape)
# with contact bonds.  A bank of common earth is cemented (c' 5-20 kPa) while the same earth
# dumped loose reposes at 20-45 deg: no single contact law gives both, so the bonds are made only
# in the beds that stand for the bank (bench bed, shear box, compression) once they have settled,
# and the poured heap is the unbonded spoil (docs/CALIBRATION.md, "Bonded common earth").
# The contact values below are the search's starting point until it has run (NOT calibrated).
name: common_earth_clumps
description: common earth, dry to moist, silty and clayey; elongated grains as two-disc clumps, bonded bank
contact:
  solid_density_kg_m3: 2300.0
  k_n_N_m: 4.0e6                  # per metre of disc thickness; as dry_sand_clumps (the 20 kPa box needs it)
  k_t_ratio: 0.2857
  restitution: 0.2
  friction: 0.5
  wall_friction: 0.5
  rolling_friction: 0.2
  cohesion_N: 0.0
  bond_strength_N: 250.0          # tensile strength of a contact bond (N per m of depth) at the 10 mm radius
bed:
  radius_m: 0.01
  radius_spread: 0.2
shape:
  kind: clump
  members: [[-0.4, 0.0, 0.75], [0.4, 0.0, 0.75]]   # [dx, dy, r] in units of bed.radius_m (dry_sand_clumps')
targets:
  repose_deg: {value: 32.5, tolerance: 2.0, range: [20, 45], source: "Caterpillar Performance Handbook, angles of repose (as quoted in REFERENCES.md, Calibrating a DEM soil): dry common earth 20-45 deg"}
  friction_angle_deg: {value: 30.0, tolerance: 2.0, range: [25, 35], source: "standard geotechnical range for silty and clayey earth, about 25-35 deg (e.g. Das 2010; NAVFAC DM-7.02 typical properties of compacted soils)"}
  residual_friction_angle_deg: {value: 25.0, tolerance: 2.0, range: [20, 30], source: "standard geotechnical range, large-strain angle of silty/clayey earth about 20-30 deg (e.g. Das 2010)"}
  cohesion_Pa: {value: 12500.0, tolerance: 7500.0, source: "standard geotechnical range of c' for compacted silty/clayey earth, about 5-20 kPa (e.g. NAVFAC DM-7.02)"}
  bulk_density_kg_m3: {value: 1705.0, tolerance: 51.1, range: [1510, 1900], source: "Caterpillar Performance Handbook (e.g. Edition 44, 2014), Tables: approximate weights of materials, loose to bank kg/m3: earth, dry packed, loose 1510 / bank 1900 (approximate)"}
  bulk_stiffness_Pa: {value: 4.4e7, tolerance: 2.4e7, source: "Bowles, Foundation Analysis and Design, 5th ed. (1996), Table 5-6 ranges of the static modulus E_s; constrained modulus M = 1.35 E_s (nu = 0.3): medium clay E_s 15-50 MPa"}
calibrated: {}
search:                           # python -m coupling.calibrate common_earth_clumps --search --size quick (docs/CALIBRATION.md)
  # cohesion_N: the constant contact pull, which also acts in the unbonded heap. Without it the
  # fourteenth session's 12 design trials reposed at 22-28 deg, short of the 32.5 deg target
  parameters: {friction: [0.2, 0.8], rolling_friction: [0.1, 0.45], bond_strength_N: [20.0, 800.0], cohesion_N: [0.0, 100.0]}
  trials: 16
  rounds: 2
  verify_seeds: [1, 2, 3, 4]
