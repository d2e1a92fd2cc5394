# Acceptance run: python -m coupling.run configs/bench.yaml --gif
# ~16k discs of r = 25 mm, 2.5 s of the drag: the teeth reach the bed about 0.1 s in and cut
# ~0.7 m deep by the end. Sized to finish in under 5 minutes on 2 CPU cores including JIT and
# the first bed generation (see BENCHMARKS.md for the measured figures).
run:
  duration_s: 2.5
  output_interval_s: 0.02
  seed: 7
mechanism:
  config: marion7620.yaml          # the front end, referenced (not copied); relative to this folder
  overrides:
    integration.method: projection # loop closed exactly at every substep (RK45 per substep is wasted work)
    prescribed.alpha5_rad_s2: 0.0  # hold the rigging attitude (Table 1's 0.05 rad/s^2 spins it ~10 rad in 20 s)
drive:
  drag_speed_m_s: 1.0              # haul-in at t = 0, then Table 1's acceleration
  hoist_speed_m_s: 0.6             # pay-out: the tooth tip sinks ~0.3 m/s into the bed at first
bucket:
  angle_offset_deg: 10.0           # lip pitched 10 deg down in the rigging frame: teeth lead, heel clears the cut
bed:
  disc_radius_m: 0.025
  radius_spread: 0.1
  solid_density_kg_m3: 2200.0      # 2-D packing ~0.84 -> bulk ~1.85 t/m^3 (overburden bank 1.6-2.0)
  length_m: 15.0
  depth_m: 2.5
  behind_teeth_m: 5.6              # bucket body behind the tooth tip plus a margin
  surface_gap_m: 0.03
  headroom_m: 6.0
dem:
  k_n_N_m: 5.0e7                   # overlaps ~0.6 % of r under the bed's weight (docs/COUPLING.md)
  restitution: 0.3
  friction: 0.5
  k_t_ratio: 0.2857142857142857
  rolling_friction: 0.05
  dt_fraction: 0.05                # 1/20 of the contact duration
coupling:
  exchange_every: 1
  overhead_probe_substeps: 200
output:
  plots: true
  vtk_interval_s: 1.0
  gif: false                       # --gif turns it on
  gif_fps: 12
  gif_every_s: 0.05
  gif_width_px: 640
  gif_colour: speed
checkpoint:
  interval_s: 1.0
