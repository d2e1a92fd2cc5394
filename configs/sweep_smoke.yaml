# 2x2 factorial sweep of the smoke config: the test of `python -m coupling.sweep`
# (tests/test_sweep.py), a few seconds per run.
#   python -m coupling.sweep configs/sweep_smoke.yaml --workers 2
base_config: smoke.yaml             # relative to this file's folder
design:
  kind: factorial
  factors:                          # key paths of the coupled run's config, levels in SI
    drive.drag_speed_m_s: [0.6, 1.0]
    drive.hoist_speed_m_s: [0.2, 0.4]
responses:                          # dotted key paths into each run's summary.json
  - drag_energy_J
  - final_payload_kg
  - peaks.drag_tension_N.value
  - peaks.hoist_tension_N.value
  - peaks.F12x_N.value              # boom-foot force, horizontal component
set:                                # the same for every run: a third of the smoke window,
  run.duration_s: 0.1               # no VTK, plots or checkpoints (tiny and quick)
  output.vtk_interval_s: null
  output.plots: false
  checkpoint.interval_s: null
timeout_s: 600
retries: 1
workers: 2
threads_key: run.cpu_threads        # each run's Taichi CPU threads = cores // runs at once
