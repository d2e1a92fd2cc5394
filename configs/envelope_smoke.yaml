# The operating-envelope study's small-budget default (issue 16): 2 drag commands x 2 hoist commands
# of the dig phase of the tiny physical dig (400 discs), 2 replicates per cell, 2.2 s each; under
# 5 minutes on 2 cores (tests/test_envelope.py runs it). The physical dig: winch commands, the bucket
# on elastic ropes (docs/COUPLING.md, "The physical dig"). docs/SWEEPS.md, "The operating-envelope study".
#   python -m coupling.sweep configs/envelope_smoke.yaml --workers 2
base_config: smoke_physical.yaml      # relative to this file's folder
design:
  kind: factorial
  factors:                            # item 1 of schedule.phases is the `dig` phase (key paths into lists)
    schedule.phases.1.drag_command: [0.7, 0.9]
    schedule.phases.1.hoist_command: [-0.7, -0.5]
replicates: 2                         # each replicate on a bed of its own seed
responses:                            # sweep.csv's columns (the envelope reads summary.json itself)
  - fill_factor
  - specific_energy_kWh_per_bcm
  - fill_time_s
  - peaks.hoist_tension_N.value
  - peaks.drag_tension_N.value
  - peaks.F12x_N.value
  - peaks.F12y_N.value
set:                                  # the same for every run: long enough to win a payload, no files beyond the summary
  run.duration_s: 2.2                 # (at drag 0.9, some beds' runs stop at 2.5-2.9 s: a disc overlaps the bucket > 25 % of r)
  output.plots: false
  output.gif: false
  checkpoint.interval_s: null
timeout_s: 600
retries: 1
workers: 2
threads_key: run.cpu_threads
envelope:
  x: schedule.phases.1.drag_command
  y: schedule.phases.1.hoist_command
  fill_target: 0.01                   # the tiny bed: a few hundred kg to a few tonnes in a 24 m3 bucket
  fill_at: 2                          # bucket lengths of drag; the smoke drags < 1, so its final fill counts
  limits:                             # SI units (newtons), upper limits on the peaks
    max_hoist_tension_N: 1.0e6
    max_drag_tension_N: 1.0e6
    max_boom_foot_force_N: 5.0e6
  level: 0.95
  bootstrap_resamples: 2000
  bootstrap_seed: 0
