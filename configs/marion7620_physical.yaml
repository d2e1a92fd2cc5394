# MARION 7620 dragline front end, physical formulation (issue 14): `mechanism.load_physical_model`.
# World frame: x horizontal toward the bucket, y up, origin on the ground plane the machine stands on,
# directly below the boom-foot pin. SI units; keys ending in _deg are degrees (radians inside).
# The paper-model sections below are configs/marion7620.yaml's (geometry, boom and gravity are shared
# with the physical front end); the `physical` section at the end is the physical model.
# Sources: [P] the seed paper (Demirel and Frimpong), [R] /work/shared/REFERENCES.md,
# [E] engineering estimate for a machine of this class (no published figure at hand; change freely).
geometry:
  fairlead_m: [2.0, 2.5]        # [E] drag fairlead just ahead of and below the boom foot
  boom_foot_m: [0.0, 4.0]       # [E] boom-foot pin about 4 m above the tub ground plane
  boom_length_m: 91.4           # [P] MARION 7620 boom length
  boom_angle_deg: 32.0          # [P] MARION 7620 boom angle
  sheave_radius_m: 1.6          # [E] point-sheave pitch radius (about 3.2 m diameter)
  hoist_lead_m: [-6.0, 12.0]    # [E] hoist rope runs back from the point sheave to the house deflection sheave
  rigging_length_m: 6.0         # [E] drag hitch to hoist hitch (R5), bucket of 15-27 m^3
boom:
  mass_kg: 120000.0             # [E] lattice boom of ~91 m for a 15-27 m^3 machine
  com_fraction: 0.45            # [E] COM a little below mid-length (heavier foot section)
  pendant_boom_fraction: 0.97   # [E] suspension ropes attach near the boom point
  pendant_anchor_m: [-12.0, 38.0]  # [E] top of the gantry/mast the suspension ropes run to
ropes:
  hoist_mass_per_m_kg_m: 42.0   # [E] two ~70 mm hoist ropes, ~21 kg/m each
  drag_mass_per_m_kg_m: 48.0    # [E] two ~75 mm drag ropes, ~24 kg/m each
bucket:
  mass_kg: 24000.0              # [E] empty bucket + rigging, ~1.1 t per rated m^3 at ~22 m^3
  inertia_kg_m2: 110000.0       # [E] about the COM, radius of gyration ~2.1 m
  com_local_m: [1.5, -3.0]      # [E] in the R5 frame (origin drag hitch, u along R5, w normal): COM below the hitch line
  origin_local_m: [0.0, -2.0]   # [E] bucket-frame origin in the R5 frame (coupling places the bucket polygon here)
  angle_offset_deg: -45.0       # [E] bucket-frame x axis ~horizontal (toward the bucket) when theta5 = 45 deg
  rated_volume_m3: 22.0         # [P] inside the MARION 7620 range of 15-27 m^3
  inner_width_m: 3.4            # [E] inner width of a ~22 m^3 bucket
  teeth_local_m: [-2.2, -1.2]   # [E] tooth tips in the bucket frame (front, low)
initial:
  hoist_length_m: 48.0          # [E] bucket near the ground ~15 m inside the boom point
  drag_length_m: 58.0           # [E]
  theta5_deg: 45.0              # [E] rigging attitude at t = 0 (near the hanging equilibrium, ~44 deg)
  hoist_speed_m_s: 0.5          # [P] Table 1: hoist speed 0.5-0.7 m/s (0.5 + 0.01*20 = 0.7)
  drag_speed_m_s: -0.5          # [P] Table 1: drag speed -0.7 to -0.5 m/s (start of the range)
  omega5_rad_s: 0.0             # [P] not given; zero
  rest_equilibrium: false       # free theta5 only: start at the hanging equilibrium
# Paper reproduction by default. The physical mode (coupled runs):
#   mode: motors, rigging.theta5_mode: free, integration.method: projection, initial.rest_equilibrium: true
# or on the command line: --mode motors --theta5-mode free --method projection --load mckyes
mode: prescribed                # [P] prescribed rope lengths; `motors` = winch force-speed drives
prescribed:
  hoist_accel_m_s2: 0.01        # [P] Table 1
  drag_accel_m_s2: -0.03        # [P] Table 1
  alpha5_rad_s2: 0.05           # [P] Table 1 (turns the rigging ~10 rad in 20 s: non-physical, see docs/MECHANISM.md)
rigging:
  theta5_mode: prescribed       # [P] the paper prescribes theta5; `free` = hanging on the two ropes (physical)
  damping_Nm_s_rad: 0.0         # free mode only
motors:                         # used when mode: motors
  hoist:
    model: ward_leonard         # Ward-Leonard DC drive: speed = command*v0 - v0*pull/stall
    no_load_speed_m_s: 2.5      # [E] large-dragline hoist line speed
    stall_pull_N: 2.0e6         # [E] ~3x the full-bucket suspended weight (~0.6 MN)
    equivalent_mass_kg: 20000.0 # [E] drum + motor inertia referred to the rope
  drag:
    model: ward_leonard
    no_load_speed_m_s: 2.2      # [E]; [R] 1.32 m/s typical loaded drag speed
    stall_pull_N: 1.4e6         # [E]
    equivalent_mass_kg: 20000.0 # [E]
  setpoints:                    # operator commands in [-1, 1], + hauls rope in, piecewise linear
    t_s:   [0.0, 2.0, 10.0, 12.0, 20.0]     # [E] dig 0-10 s (hoist paying out), then lift out
    hoist: [-0.2, -0.2, -0.2, 0.6, 0.6]
    drag:  [0.2, 0.7, 0.7, 0.2, 0.2]
integration:
  method: rk45                  # [P] the paper's RK45 on the angular rates; `projection` solves positions exactly
  dt_s: 0.01
  rtol: 1.0e-10
  atol: 1.0e-12
  closure_tol_m: 1.0e-11
  linear_solver: block          # block elimination on the fixed pattern (`dense`: numpy LU, a cross-check; `splu`: old name of `block`)
load:
  model: none                   # paper mode: the Table 1 rigging spin (10 rad) would drive the teeth through the
                                # bank, so no soil load by default. With the physical mode use `--load mckyes`:
                                # McKyes fundamental earthmoving equation at the teeth + payload weight
  ground_y_m: -2.0              # [E] bank surface below the tub ground plane
  max_cut_depth_m: 0.8          # [E] deeper than this the bank bears the bucket (spring-dashpot at the teeth)
  bearing_stiffness_N_m: 2.0e6  # [E]
  bearing_damping_N_s_m: 4.0e5  # [E]
  soil_unit_weight_N_m3: 17000.0   # [E] ~1.73 t/m^3 bank
  cohesion_Pa: 5000.0           # [E]
  adhesion_Pa: 0.0
  surcharge_Pa: 0.0
  friction_angle_deg: 35.0      # [E]
  soil_tool_friction_deg: 20.0  # [E]
  rake_angle_deg: 45.0          # [E] bucket lip rake
  bank_density_kg_m3: 1620.0    # [R] ~1.62 t per rated m^3 (Bucyrus 8750 figure)
  fill_factor: 1.0
  payload_weight: true
run:
  duration_s: 20.0              # [P]
  output_every: 1
# ---------------------------------------------------------------------------------------------------
# Physical front end (mechanism/physical.py): the bucket + rigging as one rigid body (x, y, pitch)
# hanging on elastic, tension-only, damped ropes, reeled by winch drums; no holding torque.
# Bucket frame: x along the floor toward the heel (away from the machine), y up; the same points as
# the paper model's R5-frame figures above at theta5 = 45 deg (p_bucket = R(45 deg) (p_R5 + (0, 2))).
physical:
  dt_s: 1.0e-4                  # the DEM substep this model is checked for (stable bound 4.4e-4 s with the dump rope, the stiffest link; 2.9e-3 s without)
  stability_fraction: 0.2       # dt <= 0.2 x the symplectic-Euler limit (mechanism/ropes.py)
  body:
    mass_kg: 24000.0            # [E] empty bucket + rigging, as bucket.mass_kg above ([R] 24-44 t payload extra when full)
    inertia_kg_m2: 110000.0     # [E] as bucket.inertia_kg_m2 above (radius of gyration ~2.1 m)
    com_local_m: [0.4, 0.0]     # [E] empty bucket + chains: over the middle of the floor (floor at y = -0.94 m,
                                # tooth tip at bucket.teeth_local_m, heel at x = 2.3 m for coupling's default section)
    bounding_radius_m: 6.5      # [E] rigging + bucket lie within 6.5 m of the COM (hoist hitch at 5.4 m)
    hoist_hitch_local_m: [1.0, 5.5]       # [E] apex of the hoist chains / spreader, above and just behind the COM
                                          # (trunnions behind the COM: on the hoist alone the mouth tips down, to dump)
    drag_hitch_local_m: [-1.9, 0.9]       # [E] drag chains' hitch on the cheek plates ahead of the arch, 1.84 m above the floor:
                                          # the drag pull's moment about the tooth tip (~1.8 T m, nose down) against the weight's
                                          # (~2.6 W m, heel down) sets the attack; lower hitches skim (docs/COUPLING.md)
  hoist_rope:                   # two ~75 mm ropes ([R] two 70-90 mm ropes)
    EA_N: 5.1e+8                 # [R] k of order 1e6-1e7 N/m over 150-200 m: k = EA/L = 3.4e6 N/m at 150 m;
                                # [E] 2 ropes x 0.58 (fill) x pi/4 x (0.075 m)^2 x 100 GPa (wire-rope modulus)
    damping_time_s: 0.015       # [E] Kelvin-Voigt loss time: ~5 % of critical in the ~1 Hz bounce ([R])
    lead_length_m: 100.0        # [E] drum -> mast -> boom point, ~100 m ([R] 150-200 m in all)
    min_free_length_m: 105.0    # [E] at most ~5 m of hoist span left (the dt bound is checked there)
  drag_rope:                    # two ~80 mm ropes
    EA_N: 5.8e+8                 # [E] 2 x 0.58 x pi/4 x (0.080 m)^2 x 100 GPa
    damping_time_s: 0.015       # [E]
    lead_length_m: 15.0         # [E] fairlead -> drag drum inside the house
    min_free_length_m: 20.0     # [E] bucket pulled to ~5 m from the fairlead
  dump_rope:                    # optional; delete the section to run without it
    EA_N: 2.0e+8                 # [E] one ~64 mm rope
    damping_time_s: 0.015       # [E]
    length_m: 7.80              # [E] just slack hanging at initial.com_m (7.767 m apart there): taut once the lip drops a few deg
    hoist_offset_m: 2.5         # [E] dump block hung ~2.5 m above the hoist hitch
    lip_local_m: [-1.6, 0.8]    # [E] the arch over the mouth, front top of the bucket
  hoist_winch:
    model: ward_leonard         # as motors.hoist above
    no_load_speed_m_s: 2.5      # [E]
    stall_pull_N: 2.0e+6         # [E] ~3x the full-bucket suspended weight
    equivalent_mass_kg: 20000.0 # [E] drum + motor inertia referred to the rope
  drag_winch:
    model: ward_leonard
    no_load_speed_m_s: 2.2      # [E]; [R] 1.32 m/s typical loaded drag speed
    stall_pull_N: 1.4e+6         # [E]
    equivalent_mass_kg: 20000.0 # [E]
  initial:
    com_m: [45.0, -3.0]         # [E] hanging at rest 3 m below the tub, 32 m inside the boom point (lip 21.8 deg up)
