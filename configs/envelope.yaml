# The operating-envelope study (issue 16) on the physical bench dig (configs/bench.yaml: discs of
# r = 20 mm, the bucket on elastic ropes, Ward-Leonard winches): 3 drag commands x 3 hoist commands of
# the dig phase, 3 replicates per cell, each 10 s long (about 4 bucket lengths of haul at the dig's
# rates), on the bench's bed lengthened to 24 m (~29k discs) so that 3 bucket lengths of drag stay on
# it (the bench's own 12 m bed holds its 2.5 s). A LONG study: 27 runs of roughly 15-20 min each on
# 2 cores (hours; not yet run in full); run it on a cluster (docs/SWEEPS.md). The small-budget
# default is configs/envelope_smoke.yaml.
#   python -m coupling.sweep configs/envelope.yaml [--scheduler tcp://host:8786]
base_config: bench.yaml               # relative to this file's folder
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
  run.duration_s: 10.0
  bed.length_m: 24.0                  # 3 bucket lengths (13.5 m) of drag ahead of the teeth, and a margin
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
  fill_target: 0.5                    # bank m3 / rated capacity; judged at fill_at bucket lengths of drag
  fill_at: 2                          # a run that did not drag 2 bucket lengths counts with its final fill
  limits:                             # SI units: upper limits on the peaks over the dig
    max_hoist_tension_N: 1.5e+6       # 3/4 of the hoist drive's stall pull (configs/marion7620_physical.yaml: 2.0 MN)
    max_drag_tension_N: 1.0e+6        # ~0.7 of the drag drive's stall pull (1.4 MN)
    max_boom_foot_force_N: 5.0e+6     # hypot of the boom-foot peaks F12x, F12y (an upper bound of |F12|)
  level: 0.95
  bootstrap_resamples: 5000
  bootstrap_seed: 0
