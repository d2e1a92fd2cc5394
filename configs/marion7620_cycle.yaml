# A whole dragline cycle on the physical front end (issue 14): lower, dig, hoist out, carry, dump.
# The bucket hangs on elastic, tension-only ropes reeled by Ward-Leonard drives; nothing holds its
# pitch or path; every phase is a pair of winch commands (mechanism/motors.py, + hauls in), started
# by a trigger. The rigging is the chained one (docs/MECHANISM.md, "Chains and rigging nodes"): hoist
# chains from a spreader to trunnions behind the centre of mass, drag chains from a junction to hitches
# low on the cheeks, and a dump rope from the junction over a block on the spreader to the arch. While
# the drag pulls, the dump rope holds the lip up; when the drag's pull falls, the bucket tips on its
# trunnions and empties. There is no swing in 2-D: in "dump" the drag pays out and the loaded bucket
# swings out on the hoist rope toward the boom point, and the drag's pull falls only as it nears it
# (a Ward-Leonard drive pays out at most at its no-load speed), so the bed reaches out under the boom
# point to catch the spoil.
#   python -m coupling.run configs/marion7620_cycle.yaml [--gif]        (~4 min on 2 cores)
run:
  duration_s: 38.0
  output_interval_s: 0.05
  seed: 11
mechanism:
  config: marion7620_physical.yaml
  overrides:
    physical.initial.com_m: [62.0, -6.0]   # [E] hanging at rest 6 m below the tub, 15 m inside the boom point
    # [E] the chained rigging (all engineering estimates for a 7620-class bucket, bucket frame, m):
    physical.body.hoist_hitch_local_m: [0.9, 0.3]      # trunnions 0.5 m behind and 0.3 m above the COM
    physical.body.drag_hitch_local_m: [-1.9, -0.6]     # drag hitches low on the cheek plates
    physical.drag_chain: {length_m: 4.0, EA_N: 2.0e+8, damping_time_s: 0.005, mass_kg: 1000.0}   # junction hardware
    physical.hoist_chain: {length_m: 4.5, EA_N: 2.0e+8, damping_time_s: 0.005, mass_kg: 1500.0}  # spreader + dump block
    physical.dump_rope: {EA_N: 2.0e+8, damping_time_s: 0.005, length_m: 13.4, lip_local_m: [-1.5, 0.6]}
                                                       # junction -> block -> arch. A rigger sets the dump rope's length
                                                       # for the carry attitude: 13.8 m carried 20 t at 13.6 deg, 13.4 m
                                                       # at 17.7 deg; the full 40 t bucket carries at 23 deg (15-25 is
                                                       # practice), so the carry angle is set here
bucket:
  angle_offset_deg: 0.0
bed:
  disc_radius_m: 0.06               # the cut reaches ~1.8 m, ~15 diameters (docs/RESOLUTION.md: 15 for ~10 %)
  radius_spread: 0.1
  solid_density_kg_m3: 2200.0
  length_m: 44.0                   # 20 m ahead of the tip (the bucket fills in ~3.2 bucket lengths, 15 m, and pushes spoil ahead), out under the boom point behind it
  depth_m: 2.5
  behind_teeth_m: 24.0             # the dump happens ~15-20 m out from where the dig starts
  surface_gap_m: 0.06
  headroom_m: 9.0                  # room to hoist the loaded bucket clear and tip it
dem:
  k_n_N_m: 5.0e7
  restitution: 0.3
  friction: 0.5
  k_t_ratio: 0.2857142857142857
  rolling_friction: 0.05
  dt_fraction: 0.04
coupling:
  exchange_every: 1
  overhead_probe_substeps: 200
output:
  plots: true
  vtk_interval_s: 2.0
  gif: false
  gif_fps: 12
  gif_every_s: 0.1
  gif_width_px: 720
  gif_colour: speed
checkpoint:
  interval_s: 2.0
schedule:
  phases:
    - name: lower                  # the hoist pays out: the bucket lands on its heel and tips onto its floor
      start_time_s: 0.0
      ramp_s: 0.1
      hoist_command: -0.5
      drag_command: 0.1
    - name: dig                    # drag hauls in; the hoist pays out faster than the drag pulls its rope out
      start_time_s: 0.4
      ramp_s: 0.3
      drag_command: 0.9
      hoist_command: -0.7
    - name: hoist                  # break-out once the bucket is full (as an operator does): the hoist takes up its
      start_fill_factor: 0.85      # slack and hauls in, the drag eases
      ramp_s: 0.5
      hoist_command: 1.0
      drag_command: 0.1
    - name: carry                  # lift the loaded bucket clear, the drag holding it in and its lip up on the dump rope
      start_bucket_y_above_m: -4.0
      ramp_s: 0.5
      hoist_command: 0.6
      drag_command: 0.15
    - name: dump                   # the drag pays out: the bucket swings out, the drag's pull falls, the dump rope
      start_after_s: 2.5           # slackens and the bucket tips on its trunnions
      ramp_s: 0.3
      hoist_command: 0.4
      drag_command: -1.0
