# The prescribed cut (the paper's mode): python -m coupling.run configs/bench_prescribed.yaml --gif
# ~16k discs of r = 30 mm, 2.5 s of the drag (prescribed rope speeds, the paper's mode): the teeth
# reach the bed ~0.4 s in and cut ~0.5 m deep by the end, the bank holding less than the bucket's
# weight (ropes stay taut). Sized to finish in under 5 minutes on 2 otherwise idle CPU cores,
# including JIT and the first bed generation (docs/COUPLING.md gives measured figures).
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
  drag_speed_m_s: 1.2              # haul-in at t = 0 (then Table 1's acceleration); cf. 1.32 m/s loaded (Wardeh 2018)
  hoist_speed_m_s: 0.6             # pay-out: the tooth tip sinks ~0.25 m/s at first, ~0.6 m in 2.5 s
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
  headroom_m: 6.0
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
