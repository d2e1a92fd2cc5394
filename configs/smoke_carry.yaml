# Dig, lift and carry on the smoke bed (a few hundred discs): the --quick variant of validation
# case coupled.carry_support (python -m coupling.validate --quick) and a test of the schedule.
# python -m coupling.run configs/smoke_carry.yaml --out runs/smoke_carry
run:
  duration_s: 4.8
  output_interval_s: 0.02
  seed: 1
mechanism:
  config: marion7620.yaml
  overrides:
    integration.method: projection
    prescribed.alpha5_rad_s2: 0.0  # hold the rigging attitude while digging
drive:
  drag_speed_m_s: 1.2              # haul-in, m/s (as configs/bench_prescribed.yaml)
  hoist_speed_m_s: 0.9             # pay-out, m/s: the tooth tip sinks ~0.5 m/s (coarse discs fill only a deep cut)
schedule:
  phases:
    - name: lift                   # hoist in, drag held, bucket tilted back (lip up) as it breaks out
      start_time_s: 2.0
      ramp_s: 0.4
      hoist_speed_m_s: -1.2
      drag_speed_m_s: 0.0
      rigging_rate_rad_s: -0.35
    - name: carry                  # stop hoisting and tilting (~26 deg back): the bucket hangs at rest
      start_after_s: 1.3
      ramp_s: 0.5
      hoist_speed_m_s: 0.0
      rigging_rate_rad_s: 0.0
bed:
  disc_radius_m: 0.06
  radius_spread: 0.1
  length_m: 13.0
  depth_m: 1.6
  behind_teeth_m: 5.6
  surface_gap_m: 0.0
  headroom_m: 5.0
  settle_max_s: 2.0
  cache_dir: .cache/beds
dem:
  k_n_N_m: 5.0e7
  restitution: 0.3
  friction: 0.5
  rolling_friction: 0.05
coupling:
  exchange_every: 1
  overhead_probe_substeps: 50
output:
  plots: true
  vtk_interval_s: null
  gif: false
  gif_every_s: 0.04
  gif_width_px: 320
checkpoint:
  interval_s: null
