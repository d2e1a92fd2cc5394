# Acceptance run: python -m coupling.run configs/bench.yaml --gif
# The physical dig (issue 14): the bucket hangs on elastic, tension-only hoist and drag ropes reeled by
# Ward-Leonard winch drives (mechanism/physical.py); nothing holds its pitch or its path. The hoist pays
# out, the bucket lands on its heel and tips onto its floor; the drag hauls it into ~20k discs of
# r = 15 mm, the hoist paying out faster than the drag pulls its rope out so that the bucket's weight
# rests on the bank. Penetration, pitch, fill, rope tensions and any stall are predictions.
# Sized by the resolution rule of docs/RESOLUTION.md (issue 18): the cut reaches ~0.5 m, about 17
# disc diameters (the rule asks 15). The bed is 11 m x 1.5 m (about 2 cut depths below the cut,
# 2 m ahead of the teeth's final position), so that the finer discs fit the 5-minute budget.
# The prescribed cut of the first version is configs/bench_prescribed.yaml.
# Sized to finish in under 5 minutes on 2 otherwise idle CPU cores, including JIT and the first bed
# generation (docs/COUPLING.md gives measured figures).
run:
  duration_s: 2.5
  output_interval_s: 0.02
  seed: 7
mechanism:
  config: marion7620_physical.yaml   # a `physical` section: the physical front end (relative to this folder)
  overrides:
    physical.initial.com_m: [55.0, -6.0]   # [E] hanging at rest 6 m below the tub, 22 m inside the boom point
    physical.dump_rope: null               # the simplified dump link rides the hoist line and would hold the lip off
                                           # the bank while the hoist is slack (docs/COUPLING.md, "Physical dig")
bucket:
  angle_offset_deg: 0.0              # the physical bucket frame has its floor along x
bed:
  disc_radius_m: 0.015              # the cut ~17 diameters deep (docs/RESOLUTION.md: 15 for ~10 %)
  radius_spread: 0.1
  solid_density_kg_m3: 2200.0        # 2-D packing ~0.84 -> bulk ~1.85 t/m^3 (overburden bank 1.6-2.0)
  length_m: 11.0
  depth_m: 1.5
  behind_teeth_m: 5.6                # bucket body behind the tooth tip plus a margin
  surface_gap_m: 0.06                # the heel (lowest point of the hanging bucket) clears the settled bed
  headroom_m: 6.0
dem:
  k_n_N_m: 5.0e7                     # mean overlap ~0.4 % of r at the floor of the 1.5 m bed (docs/COUPLING.md)
  restitution: 0.3
  friction: 0.5
  k_t_ratio: 0.2857142857142857
  rolling_friction: 0.05
  dt_fraction: 0.05                  # 1/20 of the contact duration
coupling:
  exchange_every: 1
  overhead_probe_substeps: 200
output:
  plots: true
  vtk_interval_s: 1.0
  gif: false                         # --gif turns it on
  gif_fps: 12
  gif_every_s: 0.05
  gif_width_px: 640
  gif_colour: speed
checkpoint:
  interval_s: 1.0
schedule:
  phases:                            # winch commands in [-1, 1], + hauls in (mechanism/motors.py: Ward-Leonard)
    - name: lower                    # hoist pays out (1.25 m/s at no pull): the bucket lands on its heel, tips onto its floor
      start_time_s: 0.0
      ramp_s: 0.1
      hoist_command: -0.5
      drag_command: 0.1
    - name: dig                      # drag hauls in (1.98 m/s at no pull); the hoist pays out faster than the drag pulls it
      start_time_s: 0.4
      ramp_s: 0.3
      drag_command: 0.9
      hoist_command: -0.7
