# Dig, lift and carry: the bench cut (configs/bench_prescribed.yaml, same bed, same drive) followed by the
# operating cycle's next step, for validation case coupled.carry_support (python -m coupling.validate).
# 3.2 s of drag, then the hoist hauls in at 1.2 m/s with the drag held while the rigging tilts the
# bucket back (lip up) by ~26 deg, so that the payload stays in as the bucket breaks out; from 4.5 s
# hoist and tilt ramp down and the bucket hangs at rest ~2 m above the bed, its payload on the ropes.
# python -m coupling.run configs/bench_carry.yaml
run: python -m coupling.run configs/bench.yaml --gif
# ~16k discs of r = 30 mm, 2.5 s of the drag (prescribed rope speeds, the paper's mode): the teeth
# reach the bed ~0.4 s in and cut ~0.5 m deep by the end, the bank holding less than the bucket's
# weight (ropes stay taut). Sized to finish in under 5 minutes on 2 otherwise idle CPU cores,
# including JIT and the first bed generation (docs/COUPLING.md gives measured figures).
run:
  duration_s: 6.0
  output_interval_s: 0.02
  seed: 7
mechanism:
  config: marion7620.yaml          # the front end, referenced (not copied); relative to this folder
  overrides:
    integration.method: projection # loop closed exactly at every substep (RK45 per substep is wasted work)
    prescribed.alpha5_rad_s2: 0.0  # hold the rigging attitude (Table 1's 0.05 rad/s^2 spins it ~10 rad in 20 s)
drive:
  drag_speed_m_s: 1.2              # haul-in at t = 0 (then Table 1's acceleration); cf. 1.32 m/s loaded (Wardeh 2018)
  hoist_speed_m_s: 0.6             # pay-out: the tooth tip sinks ~0.25 m/s at first, ~0.6 m in 2.5 s
schedule:
  phases:
    - name: lift                   # hoist in, drag held, bucket tilted back (lip up) as it breaks out
      start_time_s: 3.2
      ramp_s: 0.4
      hoist_speed_m_s: -1.2
      drag_speed_m_s: 0.0
      rigging_rate_rad_s: -0.35
    - name: carry                  # stop hoisting and tilting (~26 deg back): the bucket hangs at rest
      start_after_s: 1.3
      ramp_s: 0.5
      hoist_speed_m_s: 0.0
      rigging_rate_rad_s: 0.0
bucket:
  angle_offset_deg: 15.0           # lip pitched 15 deg down in the rigging frame: the path sinks at ~11 deg, so the heel clears the cut
bed:
  disc_radius_m: 0.03
  radius_spread: 0.1
  solid_density_kg_m3: 2200.0      # 2-D packing ~0.84 -> bulk ~1.85 t/m^3 (overburden bank 1.6-2.0)
  length_m: 17.0
  depth_m: 3.2
  behind_teeth_m: 5.6              # bucket body behind the tooth tip plus a margin
  surface_gap_m: 0.06             # the settled surface lands within a few cm of where it is aimed
  headroom_m: 6.0                  # domain top ~5.3 m; the carried payload stays below ~4.2 m
dem:
  k_n_N_m: 5.0e7                   # mean overlap ~0.8 % of r at the floor of the 3.2 m bed (docs/COUPLING.md)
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
