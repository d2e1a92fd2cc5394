# The operating-envelope study (issue 16) on the physical dig of the whole-cycle machine
# (configs/marion7620_cycle.yaml: the chained rigging, the bucket on elastic ropes, Ward-Leonard
# winches, 7,968 discs of r = 60 mm, the cut ~15 diameters deep): 3 drag commands x 3 hoist commands
# of the dig phase, 3 replicates per cell. Every run follows the cycle's operator rule (dig until
# the fill factor reaches 0.85, then hoist out) for the first 14 s: the dig and the break-out, not
# the carry and dump (a dumped bucket has no energy per bank m3). The bench's apex rigging is not
# used: with its hoist slack the bucket pitches lip down and dives to the bed's floor within 7 s.
# 27 runs of about 2 min each on one core (measured: 80 min on 2 workers with another study beside
# it; docs/SWEEPS.md, "The envelope of the cycle's dig", has the result). In one bed of 3 the fastest
# cell (drag 0.9, hoist -0.8) pushes spoil off the bed's front end and stops (DEMError; reported and
# excluded by name). The small-budget default is configs/envelope_smoke.yaml.
#   python -m coupling.sweep configs/envelope.yaml [--scheduler tcp://host:8786]
base_config: marion7620_cycle.yaml    # relative to this file's folder
design:
  kind: factorial
  factors:                            # item 1 of schedule.phases is the `dig` phase (key paths into lists)
    schedule.phases.1.drag_command: [0.6, 0.75, 0.9]
    schedule.phases.1.hoist_command: [-0.8, -0.7, -0.6]
    # a third (scalar) factor gets one map panel per level; the drag hitch's position is an [x, y] list of the
    # mechanism config (physical.body.drag_hitch_local_m) and is not yet a design level (levels are scalars)
replicates: 3                         # each replicate on a bed of its own seed
responses:                            # sweep.csv's columns (the envelope reads summary.json itself)
  - fill_factor
  - fill_factor_at_2_bucket_lengths
  - fill_factor_at_3_bucket_lengths
  - specific_energy_kWh_per_bcm
  - fill_time_s
  - peaks.hoist_tension_N.value
  - peaks.drag_tension_N.value
  - peaks.F12x_N.value
  - peaks.F12y_N.value
set:
  run.duration_s: 14.0                # the dig (full at ~9 s at drag 0.9) and the break-out
  output.plots: false
  output.gif: false
  output.vtk_interval_s: null
  checkpoint.interval_s: 2.0          # a killed run resumes (the sweep's --resume of its checkpoint)
timeout_s: 7200
retries: 1
workers: 2
threads_key: run.cpu_threads
envelope:
  x: schedule.phases.1.drag_command
  y: schedule.phases.1.hoist_command
  fill_target: 0.8                    # bank m3 / rated capacity, judged at fill_at bucket lengths of drag: large
  fill_at: 3                          # draglines fill in 2-3 bucket lengths (REFERENCES.md); a run that did not drag
                                      # 3 bucket lengths counts with its final fill
  limits:                             # SI units: upper limits on the peaks over the run (dig and break-out)
    max_hoist_tension_N: 1.5e+6       # 3/4 of the hoist drive's stall pull (configs/marion7620_physical.yaml: 2.0 MN)
    max_drag_tension_N: 1.0e+6        # ~0.7 of the drag drive's stall pull (1.4 MN)
    max_boom_foot_force_N: 5.0e+6     # hypot of the boom-foot peaks F12x, F12y (an upper bound of |F12|)
  level: 0.95
  bootstrap_resamples: 5000
  bootstrap_seed: 0
