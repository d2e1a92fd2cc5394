# A whole dragline cycle on the physical front end (issue 14): lower, dig, hoist out, carry, dump.
# The bucket hangs on elastic, tension-only ropes reeled by Ward-Leonard drives; nothing holds its
# pitch or path; every phase is a pair of winch commands (mechanism/motors.py, + hauls in), started
# by a trigger. Swing is 2-D-less: "carry" holds the loaded bucket in the air where a real machine
# would swing it, then "dump" pays the drag out so the bucket tips on its hoist chains.
#   python -m coupling.run configs/marion7620_cycle.yaml [--gif]        (~10 min on 2 cores)
run:
  duration_s: 14.0
  output_interval_s: 0.05
  seed: 11
mechanism:
  config: marion7620_physical.yaml
  overrides:
    physical.initial.com_m: [55.0, -6.0]   # [E] hanging at rest 6 m below the tub, 22 m inside the boom point
    physical.dump_rope: null               # docs/COUPLING.md, "Physical dig": the simplified dump link would hold
                                           # the lip off the bank while the hoist is slack
bucket:
  angle_offset_deg: 0.0
bed:
  disc_radius_m: 0.04
  radius_spread: 0.1
  solid_density_kg_m3: 2200.0
  length_m: 26.0                   # 5.6 m behind the tip, ~14 m of drag and room for the heap ahead of the bucket
  depth_m: 2.5
  behind_teeth_m: 5.6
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
    - name: hoist                  # break-out: the hoist hauls in, the drag eases to hold the attitude
      start_fill_factor: 0.5
      ramp_s: 0.5
      hoist_command: 0.9
      drag_command: 0.25
    - name: carry                  # hold the loaded bucket in the air (where a real machine swings it)
      start_after_s: 2.5
      ramp_s: 0.5
      hoist_command: 0.3
      drag_command: 0.12
    - name: dump                   # the drag pays out: the bucket tips on its hoist chains, the payload leaves
      start_after_s: 2.0
      ramp_s: 0.5
      hoist_command: 0.3
      drag_command: -0.4
