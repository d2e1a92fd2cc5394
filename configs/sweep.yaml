# Factorial sweep of the bench cut over the operating and geometric parameters of the seed
# paper's Section 7 recommendations: drag and hoist speeds, cutting depth, bucket attitude.
#   python -m coupling.sweep configs/sweep.yaml                       # local cluster, 2 workers
#   python -m coupling.sweep configs/sweep.yaml --scheduler tcp://host:8786   # a running cluster
# Every design point is one `python -m coupling.run bench_prescribed.yaml --set key=level ...` in
# runs/sweep/runs/<run_id>/; results in runs/sweep/sweep.csv and sweep.png. See docs/SWEEPS.md.
base_config: bench_prescribed.yaml  # relative to this file's folder: the prescribed cut (configs/bench.yaml is the physical dig)
design:
  kind: factorial                   # 2^4 = 16 runs
  factors:                          # key paths of the coupled run's config (configs/bench_prescribed.yaml)
    drive.drag_speed_m_s: [0.6, 1.0]                 # drag haul-in speed at t = 0 [m/s]
    drive.hoist_speed_m_s: [0.2, 0.5]                # hoist pay-out speed at t = 0 [m/s]
    bed.surface_gap_m: [-0.2, 0.05]                  # < 0: teeth start this far below the surface [m]
    mechanism.overrides.initial.theta5_deg: [75.0, 85.0]   # rigging attitude = bucket pitch [deg]
# The same factors as a Latin hypercube (McKay et al. 1979) of 24 runs instead:
# design:
#   kind: latin_hypercube
#   count: 24
#   seed: 7
#   ranges:
#     drive.drag_speed_m_s: [0.5, 1.3]
#     drive.hoist_speed_m_s: [0.1, 0.7]
#     bed.surface_gap_m: [-0.4, 0.1]
#     mechanism.overrides.initial.theta5_deg: [72.0, 88.0]
responses:                          # dotted key paths into each run's summary.json
  - fill_time_s
  - final_payload_kg
  - specific_energy_kWh_per_bcm
  - peaks.drag_tension_N.value
  - peaks.hoist_tension_N.value
  - peaks.F12x_N.value              # boom-foot force components
  - peaks.F12y_N.value
set:                                # the same for every run
  output.vtk_interval_s: null
timeout_s: 1800                     # a run still going after this is killed and recorded as timeout
retries: 1                          # a failed run is run once more, then recorded
workers: 2                          # local cluster worker processes (--workers overrides)
threads_key: run.cpu_threads        # each run's Taichi CPU threads = cores // runs at once
# Replicates: every design point run on beds from independent seeds (16 x 2 = 32 runs); sweep.csv
# then has each response's mean, std, 95 % interval and n, sweep_significance.csv Welch's t-test of
# every neighbouring difference (docs/SWEEPS.md, "Replicates").
# replicates: 2
# significance_level: 0.05          # level of those tests
