# Tiny physical dig for the tests and a quick look: the bucket hangs on elastic, tension-only ropes
# (mechanism/physical.py), the drag winch hauls it into a few hundred discs, nothing holds its pitch.
# python -m coupling.run configs/smoke_physical.yaml --out runs/smoke_physical
run:
  duration_s: 1.5
  output_interval_s: 0.02
  seed: 1
mechanism:
  config: marion7620_physical.yaml   # a `physical` section: the physical front end
  overrides:
    physical.initial.com_m: [55.0, -6.0]   # hanging at rest below the tub, 22 m inside the boom point
    physical.dump_rope: null               # see docs/COUPLING.md, "Physical dig": the simplified dump link rides the
                                           # hoist line and would hold the lip off the bank while the hoist is slack
bucket:
  angle_offset_deg: 0.0              # the physical bucket frame has its floor along x
bed:
  disc_radius_m: 0.08
  radius_spread: 0.1
  length_m: 9.0
  depth_m: 1.2
  behind_teeth_m: 5.6
  surface_gap_m: 0.02
  headroom_m: 5.0
  settle_max_s: 2.0
dem:
  k_n_N_m: 5.0e7
  restitution: 0.3
  friction: 0.5
  rolling_friction: 0.05
coupling:
  overhead_probe_substeps: 50
output:
  plots: true
  gif_every_s: 0.02
  gif_width_px: 320
checkpoint:
  interval_s: 0.5
schedule:
  phases:
    - name: lower                    # the hoist pays out: the bucket lands on its heel and tips onto its floor
      start_time_s: 0.0
      ramp_s: 0.1
      hoist_command: -0.5
      drag_command: 0.1
    - name: dig                      # drag hauls in; the hoist pays out faster than the drag pulls it out
      start_time_s: 0.4
      ramp_s: 0.3
      drag_command: 0.9
      hoist_command: -0.7
