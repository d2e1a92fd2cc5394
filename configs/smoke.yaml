# Tiny coupled run for the tests and a quick look: a few hundred discs, 0.3 s.
# python -m coupling.run configs/smoke.yaml --out runs/smoke
run:
  duration_s: 0.3
  output_interval_s: 0.01
  seed: 1
mechanism:
  config: marion7620.yaml          # the front end, referenced (not copied); relative to this folder
  overrides:
    integration.method: projection # exact closure per step; RK45 per DEM substep is wasted work
    prescribed.alpha5_rad_s2: 0.0  # hold the rigging attitude (Table 1's 0.05 rad/s^2 spins it)
drive:
  drag_speed_m_s: 1.0              # haul-in, m/s
  hoist_speed_m_s: 0.9             # pay-out, m/s: the tooth tip sinks ~0.6 m/s, into the bed within ~0.15 s
bed:
  disc_radius_m: 0.08
  radius_spread: 0.1
  length_m: 7.0
  depth_m: 1.0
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
  vtk_interval_s: 0.1
  gif: false
  gif_every_s: 0.02
  gif_width_px: 320
checkpoint:
  interval_s: 0.1
