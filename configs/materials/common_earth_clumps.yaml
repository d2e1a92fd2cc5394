# Common earth (silty/clayey soil): elongated grains as two-disc clumps (dry_sand_clumps' shape)
# with contact bonds.  A bank of common earth is cemented (c' 5-20 kPa) while the same earth
# dumped loose reposes at 20-45 deg: no single contact law gives both, so the bonds are made only
# in the beds that stand for the bank (bench bed, shear box, compression) once they have settled,
# and the poured heap is the unbonded spoil (docs/CALIBRATION.md, "Bonded common earth").  A constant
# contact pull (cohesion_N) acts in every bed, the heap's included.  Calibrated at the bench's contact
# stiffness (k_n below) by python -m coupling.calibrate common_earth_clumps --search --size quick
# (seventeenth session: 16 design trials, linear surfaces by leave-one-out, 2 rounds of 8 beds; rolling
# friction ends on its 0.4 bound).  Eighteenth session: the density box now settles as the coupled bed
# does, so the solid density was reset to target / area fraction of that box (2244 -> 2048 kg/m^3)
# and cohesion_N scaled with it; re-verified on 12 beds (--verify; 8 in the eighteenth session, 4
# more in the nineteenth): the means of the repose (32.7 deg, interval 31.2-34.2), the peak and
# residual friction angles (28.1 and 23.0 deg), the cohesion intercept (6.3 kPa) and the bulk density
# (1706 kg/m^3) meet their targets, the peak angle by 0.1 deg with a 95 % interval of [24.2, 32.0]
# deg over the beds; the stiffness is 20x short (docs/CALIBRATION.md, "Nineteenth session").
name: common_earth_clumps
description: common earth, dry to moist, silty and clayey; elongated grains as two-disc clumps, bonded bank
contact:
  solid_density_kg_m3: 2048.253078386225  # target bulk density / calibrated area fraction (rho_bulk = phi_2D rho_s; docs/CALIBRATION.md)
  k_n_N_m: 1.6e7                  # per metre of disc thickness; 4x dry_sand_clumps' so that the bench's bucket (5.4e7 N/m
                                  # over its 3.4 m width, as configs/bench.yaml's 5e7) keeps its overlaps under 25 % of r
  k_t_ratio: 0.2857
  restitution: 0.2
  friction: 0.09792004838641534  # calibrated (search.json)
  wall_friction: 0.5
  rolling_friction: 0.4  # calibrated (search.json)
  cohesion_N: 57.80728868566515  # calibrated (search.json): the constant contact pull (N per m of depth) at the 10 mm radius; it acts in the heap too
  bond_strength_N: 728.0774532168322  # calibrated (search.json): tensile (and shear) strength of a contact bond (N per m of depth) at the 10 mm radius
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
calibrated:                       # the means of python -m coupling.calibrate common_earth_clumps --verify (verify.json): the material as it stands
  repose_deg: 32.65515517311416   # mean of 12 beds
  friction_angle_deg: 28.126571996254082   # mean of 12 beds
  residual_friction_angle_deg: 23.022098354387882   # mean of 12 beds
  cohesion_Pa: 6290.170833911663   # mean of 12 beds
  bulk_density_kg_m3: 1705.7158217789568   # mean of 12 beds
  bulk_stiffness_Pa: 1137312.2870042238   # mean of 12 beds
  measured_by: "python -m coupling.calibrate common_earth_clumps --verify --seeds 1 2 3 4 5 6 7 8 9 10 11 12 (size quick): means over those beds (docs/img/calibration/common_earth_clumps_verify.json; chosen by its search: common_earth_clumps_search.json, solid density reset on the free-fall density box)"
search:                           # python -m coupling.calibrate common_earth_clumps --search --size quick (docs/CALIBRATION.md)
  # cohesion_N: the constant contact pull, which also acts in the unbonded heap. Without it the
  # fourteenth session's 12 design trials reposed at 22-28 deg, short of the 32.5 deg target
  parameters: {friction: [0.05, 0.3], rolling_friction: [0.1, 0.4], bond_strength_N: [400.0, 1600.0], cohesion_N: [30.0, 100.0]}
  trials: 16
  rounds: 2
  verify_seeds: [1, 2, 3, 4, 5, 6, 7, 8]
