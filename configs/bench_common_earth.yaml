# The bench dig on a calibrated soil: python -m coupling.run configs/bench_common_earth.yaml
# configs/bench.yaml's machine, drive, schedule and bed box, with the bed made of the library's
# common_earth_clumps (bed.material; configs/materials/common_earth_clumps.yaml): two-disc clumps
# whose contact law comes from the material, scaled to bed.disc_radius_m by its coarse-graining rule,
# and whose settled bank is cemented by contact bonds before the bucket arrives. Over 12 calibration
# beds this soil reposes at 32.7 deg, its shear box gives a 28.1 deg peak angle and a 6.3 kPa intercept,
# and its density box packs at 1706 kg/m^3, as this bed does (docs/CALIBRATION.md, "Bulk density");
# the bench's own soil reposes at 18.5 deg. The bed is filled by mass at that density and settles to
# its depth in one fill. The dig runs 1 s longer than the bench's: by 2.5 s this bank is cut 11.5 disc
# diameters deep, by 3.5 s 17.6-18.0, past the resolution rule's 15. Two beds (--replicates 2): mean
# cutting resistance 91 kN, peak drag 294 kN, payload 4.5 t.
# It is not the acceptance bench: the bench's convergence case (docs/VALIDATION.md) is measured on
# configs/bench.yaml. Measured cost and headline figures: docs/COUPLING.md, "A dig on a calibrated soil".
run:
  duration_s: 3.5                    # 1 s past the bench's 2.5: this bank bites shallower, and by 3.5 s the cut
                                     # is ~17 disc diameters deep, past the resolution rule's 15 (docs/RESOLUTION.md)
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
  material: common_earth_clumps      # contact law, solid density, size spread and particle shape
  disc_radius_m: 0.015              # the clumps' size (the material's radius_m scaled 1.5x); the cut ~17 sizes deep
  length_m: 11.0
  depth_m: 1.5
  behind_teeth_m: 5.6                # bucket body behind the tooth tip plus a margin
  surface_gap_m: 0.06                # the heel (lowest point of the hanging bucket) clears the settled bed
  headroom_m: 6.0
dem:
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
