# Common earth (silty/clayey soil): elongated grains as two-disc clumps (dry_sand_clumps' shape)
# with contact bonds.  A bank of common earth is cemented (c' 5-20 kPa) while the same earth
# dumped loose reposes at 20-45 deg: no single contact law gives both, so the bonds are made only
# in the beds that stand for the bank (bench bed, shear box, compression) once they have settled,
# and the poured heap is the unbonded spoil (docs/CALIBRATION.md, "Bonded common earth").  A constant
# contact pull (cohesion_N) acts in every bed, the heap's included.  Calibrated by python -m
# coupling.calibrate common_earth_clumps --search --size quick: over 4 verification beds the repose,
# peak and residual friction angles and the bulk density meet their targets; the cohesion intercept
# (4.99 kPa) is 7 Pa under the cited 5-20 kPa; the stiffness is 130x short (docs/CALIBRATION.md).
name: common_earth_clumps
description: common earth, dry to moist, silty and clayey; elongated grains as two-disc clumps, bonded bank
contact:
  solid_density_kg_m3: 2228.879463263786  # target bulk density / calibrated area fraction (rho_bulk = phi_2D rho_s; docs/CALIBRATION.md)
  k_n_N_m: 4.0e6                  # per metre of disc thickness; as dry_sand_clumps (the 20 kPa box needs it)
  k_t_ratio: 0.2857
  restitution: 0.2
  friction: 0.24942163785559449  # calibrated (search.json)
  wall_friction: 0.5
  rolling_friction: 0.3076148511647598  # calibrated (search.json)
  cohesion_N: 28.86886344413718  # calibrated (search.json): the constant contact pull (N per m of depth) at the 10 mm radius; it acts in the heap too
  bond_strength_N: 529.6676395795417  # calibrated (search.json): tensile (and shear) strength of a contact bond (N per m of depth) at the 10 mm radius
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
calibrated:                       # the verified means of python -m coupling.calibrate common_earth_clumps --search --size quick (search.json)
  repose_deg: 33.58308617050467   # mean of 4 beds
  friction_angle_deg: 31.825616481881276   # mean of 4 beds
  residual_friction_angle_deg: 26.36515414213266   # mean of 4 beds
  cohesion_Pa: 4993.45400373969   # mean of 4 beds
  bulk_density_kg_m3: 1680.3905362203432   # mean of 4 beds
  bulk_stiffness_Pa: 346477.61782395694   # mean of 4 beds
  measured_by: "python -m coupling.calibrate common_earth_clumps --search --size quick, round 1 of 2: means over its verification beds (docs/img/calibration/common_earth_clumps_search.json)"
search:                           # python -m coupling.calibrate common_earth_clumps --search --size quick (docs/CALIBRATION.md)
  # cohesion_N: the constant contact pull, which also acts in the unbonded heap. Without it the
  # fourteenth session's 12 design trials reposed at 22-28 deg, short of the 32.5 deg target
  parameters: {friction: [0.2, 0.8], rolling_friction: [0.1, 0.45], bond_strength_N: [20.0, 800.0], cohesion_N: [0.0, 100.0]}
  trials: 16
  rounds: 2
  verify_seeds: [1, 2, 3, 4]
