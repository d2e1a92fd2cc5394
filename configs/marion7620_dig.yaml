# A full 20 s dig of the MARION 7620 through a DEM bed: python -m coupling.run configs/marion7620_dig.yaml --gif
# The prescribed rope speeds (Table 1 accelerations, drag 0.8 -> 1.4 m/s haul-in, hoist 0.4 -> 0.6 m/s
# pay-out) take the tooth tip ~22 m toward the machine: down ~1.1 m into the bank over the first
# 10 s, then back up to the surface by 20 s. ~14k discs of r = 40 mm; ~15 minutes on 2 shared cores.
run:
  duration_s: 20.0
  output_interval_s: 0.05
  seed: 11
mechanism:
  config: marion7620.yaml
  overrides:
    integration.method: projection
    prescribed.alpha5_rad_s2: 0.0  # Table 1's 0.05 rad/s^2 would turn the rigging ~10 rad in 20 s
drive:
  drag_speed_m_s: 0.8
  hoist_speed_m_s: 0.4
bucket:
  angle_offset_deg: 15.0           # lip pitched down: the heel clears the cut while the path sinks
bed:
  disc_radius_m: 0.04
  radius_spread: 0.1
  solid_density_kg_m3: 2200.0
  length_m: 34.0                   # 5.6 m behind the tip, 22 m of drag and ~6 m for the heap ahead of the bucket
  depth_m: 2.5
  behind_teeth_m: 5.6
  surface_gap_m: 0.06
  headroom_m: 8.0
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
  gif_every_s: 0.2
  gif_width_px: 720
  gif_colour: speed
checkpoint:
  interval_s: 2.0
